//! Why the planner found no grasp on an object: what was tried, what stopped each try, and
//! the one reason to tell a user (too wide for the opening, too low above the table, every
//! pose collides).

use glam::Vec3;
use graspmatch_core::Gripper;
use serde::Serialize;

use crate::scene::{Plane, pca};

/// What stopped the poses tried on one object.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct Tally {
    /// Poses tried.
    pub tried: usize,
    /// A finger or the palm would come closer to the table than the clearance.
    pub below_table: usize,
    /// The open gripper's fingers or palm hold observed points.
    pub hits_points: usize,
    /// The closing region holds too few observed points (it would grasp air).
    pub empty: usize,
    /// The open gripper reaches into unseen space next to an observed surface, or its grid
    /// shows an occupied cell in a finger or the palm.
    pub unseen: usize,
    /// Poses whose level closing line leaves the object's outline on the table at a slant
    /// past the friction cone ([`crate::PlanParams::max_exit_angle_rad`], when set).
    pub slanted: usize,
    /// Poses that passed every test.
    pub kept: usize,
}

impl Tally {
    /// Adds `other`'s counts to these.
    pub fn add(&mut self, other: &Tally) {
        self.tried += other.tried;
        self.below_table += other.below_table;
        self.hits_points += other.hits_points;
        self.empty += other.empty;
        self.unseen += other.unseen;
        self.slanted += other.slanted;
        self.kept += other.kept;
    }
}

/// The reason given for an object without a grasp.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "reason", rename_all = "snake_case")]
pub enum Reason {
    /// Wider than the gripper opens across every side it can be reached from.
    TooWide {
        /// Its narrowest width seen across the table, metres.
        width_m: f32,
        /// Its height above the table, metres.
        height_m: f32,
        /// The gripper's opening, metres.
        opening_m: f32,
        /// Added to the opening for the test, metres ([`crate::PlanParams::too_wide_margin_m`]:
        /// negative keeps room for the edges one view misses).
        margin_m: f32,
    },
    /// Its top is lower above the table than the fingertips may come.
    TooFlat {
        /// Its height above the table, metres.
        height_m: f32,
        /// How far above the table the fingertips stop, metres.
        clearance_m: f32,
    },
    /// Every pose tried collides or grasps air.
    EveryPoseFails,
    /// Candidates were found, but none scored the planner's least score.
    LowScore {
        /// The best score among them.
        best: f64,
        /// The least score a returned grasp must have.
        least: f64,
    },
}

/// One object the planner found no grasp on.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Refusal {
    /// Its cluster (0 = the largest).
    pub cluster: usize,
    /// Its observed points.
    pub points: usize,
    /// Its centre (the centroid of its observed points), world frame, metres.
    pub centre: [f32; 3],
    /// Why.
    #[serde(flatten)]
    pub reason: Reason,
    /// What stopped the poses tried.
    pub tally: Tally,
}

impl std::fmt::Display for Refusal {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let [x, y, z] = self.centre;
        write!(
            f,
            "object {} ({} points at {x:.3},{y:.3},{z:.3}): ",
            self.cluster, self.points
        )?;
        let t = &self.tally;
        match self.reason {
            Reason::TooWide {
                width_m,
                height_m,
                opening_m,
                margin_m,
            } => {
                write!(
                    f,
                    "too wide for the gripper: {:.1} cm across at its narrowest and {:.1} cm \
                     high, the fingers open {:.1} cm",
                    width_m * 100.0,
                    height_m * 100.0,
                    opening_m * 100.0
                )?;
                if margin_m < 0.0 {
                    write!(
                        f,
                        " (less {:.1} cm kept for the edges one view misses)",
                        -margin_m * 100.0
                    )?;
                }
                Ok(())
            }
            Reason::TooFlat {
                height_m,
                clearance_m,
            } => write!(
                f,
                "too flat: its top is {:.1} mm above the table, the fingertips stop {:.1} mm \
                 above it",
                height_m * 1e3,
                clearance_m * 1e3
            ),
            Reason::LowScore { best, least } => write!(
                f,
                "no candidate is likely to hold: the best of {} scored {best:.2}, below the \
                 least score {least:.2}",
                t.kept
            ),
            Reason::EveryPoseFails => {
                write!(
                    f,
                    "every one of {} poses tried fails: {} reach below the table, {} hit \
                     observed points, {} hold too few points, {} reach into unseen space next \
                     to a surface",
                    t.tried, t.below_table, t.hits_points, t.empty, t.unseen
                )?;
                if t.slanted > 0 {
                    write!(
                        f,
                        ", {} close across its outline at a slant that squeezes it out",
                        t.slanted
                    )?;
                }
                Ok(())
            }
        }
    }
}

/// What the planner knows of an object's size from its observed points.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ObjectShape {
    /// Observed points.
    pub points: usize,
    /// Their centroid, world frame, metres.
    pub centre: [f32; 3],
    /// Its narrowest width across the table (the smaller extent along the principal axes
    /// of its points projected on the plane), metres; `None` without a plane.
    pub width_m: Option<f32>,
    /// Its height above the table, metres; `None` without a plane.
    pub height_m: Option<f32>,
}

impl ObjectShape {
    /// Measures the object of points `pts` standing on `plane`.
    pub fn measure(pts: &[Vec3], plane: Option<&Plane>) -> Self {
        let (centre, _, _) = pca(pts);
        let (width_m, height_m) = match plane {
            Some(pl) => {
                let height = pts.iter().map(|&p| pl.distance(p)).fold(0.0f32, f32::max);
                let flat: Vec<Vec3> = pts
                    .iter()
                    .map(|&p| p - pl.normal * pl.distance(p))
                    .collect();
                let (c, axes, _) = pca(&flat);
                let extent = |a: Vec3| {
                    let (lo, hi) =
                        flat.iter()
                            .fold((f32::INFINITY, f32::NEG_INFINITY), |acc, &p| {
                                let t = (p - c).dot(a);
                                (acc.0.min(t), acc.1.max(t))
                            });
                    hi - lo
                };
                (
                    Some(extent(axes.x_axis).min(extent(axes.y_axis))),
                    Some(height),
                )
            }
            None => (None, None),
        };
        Self {
            points: pts.len(),
            centre: centre.to_array(),
            width_m,
            height_m,
        }
    }
}

impl ObjectShape {
    /// Whether it is wider across the table and taller than `opening_m` (no side of it
    /// fits between the fingers); false without a plane.
    pub fn too_wide(&self, opening_m: f32) -> bool {
        matches!((self.width_m, self.height_m), (Some(w), Some(h)) if w > opening_m && h > opening_m)
    }
}

/// The refusal of cluster `cluster` of shape `shape` after `tally`; `best_score` is the
/// best score of its candidates when it had some, all below the planner's least score;
/// `too_wide_margin_m` is the planner's [`crate::PlanParams::too_wide_margin_m`]: an object
/// wider and taller than the opening plus it (plus nothing when it is positive) is refused
/// as too wide.
pub fn refuse(
    cluster: usize,
    shape: &ObjectShape,
    gripper: &Gripper,
    too_wide_margin_m: f32,
    clearance_m: f32,
    tally: Tally,
    best_score: Option<(f64, f64)>,
) -> Refusal {
    let opening = gripper.max_opening_m;
    // Wider than the opening and given no grasp: too wide, whether refused before the
    // search (by more than a positive margin) or after it found no pinch that clears it.
    let margin_m = too_wide_margin_m.min(0.0);
    let reason = match (shape.width_m, shape.height_m, best_score) {
        (Some(w), Some(h), _) if shape.too_wide(opening + margin_m) => Reason::TooWide {
            width_m: w,
            height_m: h,
            opening_m: opening,
            margin_m,
        },
        (_, Some(h), _) if h < clearance_m + 0.002 => Reason::TooFlat {
            height_m: h,
            clearance_m,
        },
        (_, _, Some((best, least))) => Reason::LowScore { best, least },
        _ => Reason::EveryPoseFails,
    };
    Refusal {
        cluster,
        points: shape.points,
        centre: shape.centre,
        reason,
        tally,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shape(width: f32, height: f32) -> ObjectShape {
        ObjectShape {
            points: 100,
            centre: [0.0; 3],
            width_m: Some(width),
            height_m: Some(height),
        }
    }

    #[test]
    fn the_reason_follows_the_size_then_the_scores() {
        let g = Gripper::pr2();
        let t = Tally::default();
        let r = |s: ObjectShape, best| refuse(0, &s, &g, 0.0, 0.003, t, best).reason;
        assert!(matches!(r(shape(0.12, 0.12), None), Reason::TooWide { .. }));
        // Within a negative margin of the opening (8.3 cm): refused as too wide, not
        // without one; the reason says what was kept.
        let near = shape(0.081, 0.09);
        let refused = refuse(0, &near, &g, -0.003, 0.003, t, None);
        assert!(matches!(refused.reason, Reason::TooWide { .. }));
        assert!(refused.to_string().contains("less 0.3 cm"), "{refused}");
        assert!(matches!(r(near, None), Reason::EveryPoseFails));
        assert!(matches!(
            refuse(0, &shape(0.078, 0.09), &g, -0.003, 0.003, t, None).reason,
            Reason::EveryPoseFails
        ));
        // A positive margin (the default: wider objects are searched for a part to pinch)
        // still calls an object wider than the opening that got no grasp too wide, and
        // says nothing of a margin.
        let margin = crate::PlanParams::default().too_wide_margin_m;
        assert!(margin > 0.0);
        let wide = refuse(0, &shape(0.09, 0.09), &g, margin, 0.003, t, None);
        assert!(matches!(wide.reason, Reason::TooWide { .. }), "{wide}");
        assert!(!wide.to_string().contains("less"), "{wide}");
        assert!(matches!(
            refuse(0, &shape(0.08, 0.09), &g, margin, 0.003, t, None).reason,
            Reason::EveryPoseFails
        ));
        // Wide but low (a plate) or narrow but tall (a bottle) is not too wide.
        assert!(matches!(r(shape(0.2, 0.02), None), Reason::EveryPoseFails));
        assert!(matches!(r(shape(0.05, 0.2), None), Reason::EveryPoseFails));
        assert!(matches!(
            r(shape(0.05, 0.004), None),
            Reason::TooFlat { .. }
        ));
        assert!(matches!(
            r(shape(0.05, 0.05), Some((0.1, 0.2))),
            Reason::LowScore { .. }
        ));
        let text = refuse(2, &shape(0.05, 0.004), &g, 0.0, 0.003, t, None).to_string();
        assert!(
            text.starts_with("object 2 (100 points") && text.contains("too flat"),
            "{text}"
        );
    }

    #[test]
    fn every_pose_failing_names_the_slanted_ones_only_when_there_are_some() {
        let g = Gripper::pr2();
        let mut t = Tally {
            tried: 10,
            hits_points: 7,
            ..Tally::default()
        };
        let text = |t: Tally| refuse(0, &shape(0.05, 0.05), &g, 0.0, 0.003, t, None).to_string();
        assert!(!text(t).contains("slant"), "{}", text(t));
        t.slanted = 3;
        assert!(
            text(t).contains("3 close across its outline at a slant"),
            "{}",
            text(t)
        );
        let mut sum = Tally::default();
        sum.add(&t);
        sum.add(&t);
        assert_eq!(sum.slanted, 6);
    }

    #[test]
    fn a_measured_shape_has_the_narrow_width_and_the_height() {
        let plane = Plane {
            normal: Vec3::Z,
            offset: 0.0,
        };
        // A 10 × 4 cm footprint turned 30°, 3 cm high.
        let (s, c) = 30f32.to_radians().sin_cos();
        let mut pts = Vec::new();
        for i in 0..=20 {
            for j in 0..=8 {
                let (u, v) = (-0.05 + 0.005 * i as f32, -0.02 + 0.005 * j as f32);
                pts.push(Vec3::new(c * u - s * v, s * u + c * v, 0.03));
            }
        }
        let m = ObjectShape::measure(&pts, Some(&plane));
        assert!((m.width_m.expect("width") - 0.04).abs() < 1e-3, "{m:?}");
        assert!((m.height_m.expect("height") - 0.03).abs() < 1e-6);
    }
}
