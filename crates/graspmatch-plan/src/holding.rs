//! What a view says about holding a grasp beyond the gripper's grid: where the grasped
//! object's weight is.
//!
//! The grid is a 12 cm cube around the grasp: it sees the surfaces the fingers close on,
//! not where the object's mass lies. A grasp that pinches the end of a bottle, a bowl's
//! rim or a mug's handle holds the object's weight at a lever about the closing axis,
//! which only the pads' torsional friction resists, and that is the commonest way a
//! closed grasp slips in a lift-and-shake trial. Neighbours in the database carry their
//! own objects' levers in their labels, which says nothing about the new object's.
//! [`HoldingScene`] estimates each observed object's centre of mass (the middle of its
//! footprint on the support plane, half its height above it) and [`HoldingScene::holding`]
//! measures a grasp's lever against it.

use glam::Vec3;
use graspmatch_core::Gripper;
use graspmatch_geometry::Pose;
use serde::{Deserialize, Serialize};

use crate::index::PointIndex;
use crate::scene::{Plane, Segmentation, footprint_axis};

/// An observed object's size and estimated centre of mass.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObservedMass {
    /// Estimated centre of mass, world frame, metres.
    pub centre_of_mass: Vec3,
    /// Height of its highest observed point above the support plane, metres.
    pub height_m: f32,
    /// The longer and shorter side of its footprint on the plane, metres.
    pub footprint_m: [f32; 2],
}

impl ObservedMass {
    /// Measures the object of points `pts` standing on `plane` (without a plane, the
    /// centre is the points' bounding-box centre and the footprint is taken across `up`).
    pub fn measure(pts: &[Vec3], plane: Option<&Plane>, up: Vec3) -> Option<Self> {
        if pts.is_empty() {
            return None;
        }
        let (offset, heights): (f32, Vec<f32>) = match plane {
            Some(pl) => (pl.offset, pts.iter().map(|&p| pl.distance(p)).collect()),
            None => {
                let h: Vec<f32> = pts.iter().map(|&p| p.dot(up)).collect();
                let low = h.iter().copied().fold(f32::INFINITY, f32::min);
                (low, h.iter().map(|&x| x - low).collect())
            }
        };
        let height_m = heights.iter().copied().fold(0.0f32, f32::max);
        let flat = Plane { normal: up, offset };
        let a = footprint_axis(pts, &flat);
        let b = up.cross(a).normalize_or_zero();
        let (mut lo, mut hi) = ([f32::INFINITY; 2], [f32::NEG_INFINITY; 2]);
        for p in pts {
            for (k, axis) in [a, b].into_iter().enumerate() {
                let e = p.dot(axis);
                lo[k] = lo[k].min(e);
                hi[k] = hi[k].max(e);
            }
        }
        let mid = [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1])];
        // A resting object's mass centre is about half way up (exact for prisms).
        let centre_of_mass = a * mid[0] + b * mid[1] + up * (offset + 0.5 * height_m);
        let sides = [hi[0] - lo[0], hi[1] - lo[1]];
        Some(Self {
            centre_of_mass,
            height_m,
            footprint_m: [sides[0].max(sides[1]), sides[0].min(sides[1])],
        })
    }
}

/// What [`HoldingScene::holding`] measures of one grasp.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Holding {
    /// The horizontal distance from the grasped object's estimated centre of mass to the
    /// closing axis, across that axis, metres: the lever of the object's weight about the
    /// closing axis (0 when the axis is vertical, or no object is grasped).
    pub lever_arm_m: f32,
    /// The grasped object's height above the support plane, metres (0 without one).
    pub object_height_m: f32,
    /// The grasped object's observed footprint, longer side, metres (0 without one).
    pub object_length_m: f32,
    /// How vertical the closing axis is: |closing axis · up|, in [0, 1] (1: one finger
    /// above the other, which must then reach under what it holds).
    #[serde(default)]
    pub closing_up: f32,
}

impl Holding {
    /// A calibration's features of a grasp: its `matching` and `baseline` scores, the
    /// `known_fraction` of its grid, and these measurements of it (the nearby score is
    /// 0: [`crate::nearby::nearby_matching`] measures it where a model reads it).
    pub fn features(
        &self,
        matching: f64,
        baseline: f64,
        known_fraction: f64,
    ) -> graspmatch_core::Features {
        graspmatch_core::Features {
            matching,
            baseline,
            known_fraction,
            lever_arm_m: f64::from(self.lever_arm_m),
            object_height_m: f64::from(self.object_height_m),
            closing_up: f64::from(self.closing_up),
            nearby_matching: 0.0,
        }
    }
}

/// The observed objects of a scene, ready to say which one a grasp holds and where its
/// weight is.
#[derive(Debug, Clone)]
pub struct HoldingScene {
    up: Vec3,
    masses: Vec<Option<ObservedMass>>,
    points: Vec<Vec3>,
    owner: Vec<u32>,
    index: PointIndex,
}

impl HoldingScene {
    /// The objects of `seg`; up is the support plane's normal (world +z without a plane).
    pub fn new(seg: &Segmentation) -> Self {
        let up = seg.plane.map_or(Vec3::Z, |pl| pl.normal);
        let mut points = Vec::new();
        let mut owner = Vec::new();
        let masses = seg
            .objects
            .iter()
            .enumerate()
            .map(|(c, ids)| {
                let pts: Vec<Vec3> = ids.iter().map(|&i| seg.points[i as usize]).collect();
                points.extend_from_slice(&pts);
                owner.extend(std::iter::repeat_n(c as u32, pts.len()));
                ObservedMass::measure(&pts, seg.plane.as_ref(), up)
            })
            .collect();
        let index = PointIndex::new(&points, 0.02);
        Self {
            up,
            masses,
            points,
            owner,
            index,
        }
    }

    /// Object `c`'s size and centre of mass.
    pub fn object(&self, c: usize) -> Option<&ObservedMass> {
        self.masses.get(c).and_then(Option::as_ref)
    }

    /// The object a grasp at `pose` holds: the one with the most observed points in the
    /// closing region of `gripper`, else the one with a point nearest the grasp centre
    /// within the gripper's reach; `None` when no object is that near.
    pub fn grasped(&self, pose: &Pose, gripper: &Gripper) -> Option<usize> {
        let region = gripper.boxes().closing_region;
        let reach = 0.5 * (gripper.finger_length_m + gripper.max_opening_m);
        let mut counts = vec![0usize; self.masses.len()];
        let mut nearest: Option<(f32, u32)> = None;
        self.index.near(pose.translation, reach, |i| {
            let p = self.points[i as usize];
            let o = self.owner[i as usize];
            if region.contains(pose.inverse_transform_point(p).to_array()) {
                counts[o as usize] += 1;
            }
            let d = p.distance_squared(pose.translation);
            if d <= reach * reach && nearest.is_none_or(|(best, _)| d < best) {
                nearest = Some((d, o));
            }
        });
        let (best, most) = counts
            .iter()
            .enumerate()
            .max_by_key(|&(c, &n)| (n, std::cmp::Reverse(c)))
            .map_or((0, 0), |(c, &n)| (c, n));
        if most > 0 {
            Some(best)
        } else {
            nearest.map(|(_, o)| o as usize)
        }
    }

    /// What holding a grasp at `pose` with `gripper` asks of it beyond its grid.
    pub fn holding(&self, pose: &Pose, gripper: &Gripper) -> Holding {
        let closing = pose.rotation * Vec3::Y;
        let closing_up = closing.dot(self.up).abs().min(1.0);
        let Some(m) = self.grasped(pose, gripper).and_then(|c| self.object(c)) else {
            return Holding {
                closing_up,
                ..Holding::default()
            };
        };
        // The weight's torque about the closing axis is up · ((com − centre) × closing)
        // times the weight: the lever is the offset along closing × up.
        let across = closing.cross(self.up);
        let lever = (m.centre_of_mass - pose.translation).dot(across).abs();
        Holding {
            lever_arm_m: if lever.is_finite() { lever } else { 0.0 },
            object_height_m: m.height_m,
            object_length_m: m.footprint_m[0],
            closing_up,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Quat;

    /// Points on the top face and the sides of a box `lx × ly × lz` standing on z = 0,
    /// centred at `(cx, cy)`, 4 mm apart.
    fn box_points(c: [f32; 2], l: [f32; 3]) -> Vec<Vec3> {
        let mut pts = Vec::new();
        let step = 0.004;
        let n = |x: f32| (x / step).round() as i32;
        for i in 0..=n(l[0]) {
            for j in 0..=n(l[1]) {
                let x = c[0] - 0.5 * l[0] + i as f32 * step;
                let y = c[1] - 0.5 * l[1] + j as f32 * step;
                pts.push(Vec3::new(x, y, l[2]));
            }
            for k in 0..=n(l[2]) {
                let x = c[0] - 0.5 * l[0] + i as f32 * step;
                pts.push(Vec3::new(x, c[1] - 0.5 * l[1], k as f32 * step));
            }
        }
        pts
    }

    fn scene(pts: Vec<Vec3>) -> HoldingScene {
        let ids = (0..pts.len() as u32).collect();
        HoldingScene::new(&Segmentation {
            points: pts,
            sensor: Vec3::new(0.0, -1.0, 1.0),
            plane: Some(Plane {
                normal: Vec3::Z,
                offset: 0.0,
            }),
            band_m: 0.003,
            objects: vec![ids],
        })
    }

    #[test]
    fn the_centre_of_a_box_is_the_middle_of_its_footprint_half_way_up() {
        let pts = box_points([0.1, -0.05], [0.2, 0.04, 0.06]);
        let s = scene(pts);
        let m = s.object(0).expect("one object");
        assert!((m.centre_of_mass - Vec3::new(0.1, -0.05, 0.03)).length() < 0.003);
        assert!((m.height_m - 0.06).abs() < 1e-4);
        assert!(
            (m.footprint_m[0] - 0.2).abs() < 0.005,
            "{:?}",
            m.footprint_m
        );
        assert!(
            (m.footprint_m[1] - 0.04).abs() < 0.005,
            "{:?}",
            m.footprint_m
        );
    }

    #[test]
    fn the_lever_grows_with_the_distance_from_the_middle_along_the_object() {
        // A 20 cm bar along x, 4 cm wide and 6 cm high: top-down grasps closing across it
        // (closing axis y) at x = 0.1 (its middle) and x = 0.18 (near its end).
        let pts = box_points([0.1, 0.0], [0.2, 0.04, 0.06]);
        let s = scene(pts);
        let g = Gripper::pr2();
        // Approach (+x of the gripper) straight down, closing along world y.
        let down = Quat::from_rotation_y(std::f32::consts::FRAC_PI_2);
        let at = |x: f32| Pose::from_parts(Vec3::new(x, 0.0, 0.05), down);
        let middle = s.holding(&at(0.1), &g);
        let end = s.holding(&at(0.18), &g);
        assert!(middle.lever_arm_m < 0.005, "{middle:?}");
        assert!((end.lever_arm_m - 0.08).abs() < 0.006, "{end:?}");
        assert!((end.object_height_m - 0.06).abs() < 1e-3);
        // Closing along the bar instead (axis x): the weight hangs in line with the axis
        // only when the grasp is over the centre's line: at y = 0 the lever is ~0.
        let along = Quat::from_rotation_y(std::f32::consts::FRAC_PI_2)
            * Quat::from_rotation_x(std::f32::consts::FRAC_PI_2);
        let a = s.holding(&Pose::from_parts(Vec3::new(0.18, 0.0, 0.05), along), &g);
        assert!(a.lever_arm_m < 0.005, "{a:?}");
    }

    #[test]
    fn a_vertical_closing_axis_has_no_lever_and_nothing_near_has_none() {
        let pts = box_points([0.0, 0.0], [0.1, 0.04, 0.06]);
        let s = scene(pts);
        let g = Gripper::pr2();
        // Side approach along +x, closing along world z.
        let vertical = Quat::from_rotation_x(std::f32::consts::FRAC_PI_2);
        let h = s.holding(&Pose::from_parts(Vec3::new(0.04, 0.0, 0.03), vertical), &g);
        assert!(h.lever_arm_m < 1e-3, "{h:?}");
        let far = s.holding(
            &Pose::from_parts(Vec3::new(1.0, 1.0, 0.03), Quat::IDENTITY),
            &g,
        );
        assert_eq!(far, Holding::default());
    }
}
