//! What a view says about holding a grasp beyond the gripper's grid: where the grasped
//! object's weight is, and how the pads meet its surface.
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
//!
//! The grid's 3 mm cells also blur what decides a pinch: the slope of the surface under each
//! pad (a pad on a surface tilted past the friction cone squeezes the object out) and how
//! much of the opening the object fills (a pinch at the opening's limit has no travel left
//! to squeeze). [`HoldingScene::holding`] reads both from the view's points:
//! [`Holding::contact_alignment`] from the observed surface, [`Holding::observed_width`]
//! from it and, with [`HoldingScene::with_unseen`], the planner's shape prior for the side
//! the view missed (without it a grasp whose far side is unseen would look narrower, and
//! a ranking by it would prefer the unseen side).

use glam::Vec3;
use graspmatch_core::Gripper;
use graspmatch_geometry::Pose;
use graspmatch_sensor::Observations;
use serde::{Deserialize, Serialize};

use crate::index::PointIndex;
use crate::planner::{mirrored, unseen};
use crate::scene::{Plane, Segmentation, footprint_axis, pca};

/// Points within this distance of a side's outermost point across the closing axis are
/// where its pad first touches, metres (the quality metric's flat-contact tolerance).
const CONTACT_BAND_M: f32 = 0.003;

/// Contact points of a side whose normals are estimated (evenly spaced among them): enough
/// for a mean, few enough for 500 candidates.
const CONTACT_SAMPLES: usize = 12;

/// Radius of the neighbourhood a contact point's normal is fitted to, metres (a few of a
/// noisy view's point spacings; the planner's normals use 1.2 cm).
const NORMAL_RADIUS_M: f32 = 0.01;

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
    /// How squarely the grasped object's observed surface faces the pads where they first
    /// touch it, in [0, 1]: for each side, the mean `|normal · closing axis|` over the
    /// observed points within 3 mm of that side's outermost point in the closing region;
    /// the better side's (one view often sees a side only at its silhouette, whose normals
    /// are across the axis); 0 when neither side has enough points.
    #[serde(default)]
    pub contact_alignment: f32,
    /// The grasped object's extent across the closing axis inside the closing region, as
    /// a share of the opening, in [0, 1]: of its observed points and, where the scene has
    /// it ([`HoldingScene::with_unseen`]), its shape prior's for the unseen side (0 when
    /// nothing is there).
    #[serde(default)]
    pub observed_width: f32,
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
            contact_alignment: f64::from(self.contact_alignment),
            observed_width: f64::from(self.observed_width),
        }
    }
}

/// The observed objects of a scene, ready to say which one a grasp holds and where its
/// weight is.
#[derive(Debug, Clone)]
pub struct HoldingScene {
    up: Vec3,
    plane: Option<Plane>,
    masses: Vec<Option<ObservedMass>>,
    points: Vec<Vec3>,
    owner: Vec<u32>,
    index: PointIndex,
    /// Whether [`Self::holding`] measures the pads' features.
    pads: bool,
    /// The shape prior for the unseen side, its owners and index (empty without one).
    prior: Vec<Vec3>,
    prior_owner: Vec<u32>,
    prior_index: PointIndex,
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
            plane: seg.plane,
            masses,
            points,
            owner,
            index,
            pads: true,
            prior: Vec::new(),
            prior_owner: Vec::new(),
            prior_index: PointIndex::new(&[], 0.02),
        }
    }

    /// The scene without the pads' features ([`Holding::contact_alignment`] and
    /// [`Holding::observed_width`] are then 0): for a caller whose model does not read them,
    /// since fitting the contacts' normals is most of the cost of [`Self::holding`].
    pub fn without_pads(mut self) -> Self {
        self.pads = false;
        self
    }

    /// The scene with the pads' features measured (the default; undoes
    /// [`Self::without_pads`]).
    pub fn with_pads(mut self) -> Self {
        self.pads = true;
        self
    }

    /// The scene with the planner's shape prior for the side `obs` (the view the scene was
    /// segmented from) missed: each object reflected through the vertical axis of its top
    /// ([`mirrored`]), where no view saw through it. Without a support plane, unchanged.
    pub fn with_unseen(mut self, obs: &Observations) -> Self {
        // Only the observed width reads it.
        let Some(plane) = self.plane.filter(|_| self.pads) else {
            return self;
        };
        let (mut prior, mut prior_owner) = (Vec::new(), Vec::new());
        for c in 0..self.masses.len() {
            let pts: Vec<Vec3> = (0..self.points.len())
                .filter(|&i| self.owner[i] as usize == c)
                .map(|i| self.points[i])
                .collect();
            let side = unseen(obs, mirrored(&pts, &plane).into_iter());
            prior_owner.extend(std::iter::repeat_n(c as u32, side.len()));
            prior.extend(side);
        }
        self.prior_index = PointIndex::new(&prior, 0.02);
        self.prior = prior;
        self.prior_owner = prior_owner;
        self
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
        let grasped = self.grasped(pose, gripper);
        let Some((c, m)) = grasped.and_then(|c| Some((c, self.object(c)?))) else {
            return Holding {
                closing_up,
                ..Holding::default()
            };
        };
        // The weight's torque about the closing axis is up · ((com − centre) × closing)
        // times the weight: the lever is the offset along closing × up.
        let across = closing.cross(self.up);
        let lever = (m.centre_of_mass - pose.translation).dot(across).abs();
        let (contact_alignment, observed_width) = if self.pads {
            self.contacts(pose, gripper, c)
        } else {
            (0.0, 0.0)
        };
        Holding {
            lever_arm_m: if lever.is_finite() { lever } else { 0.0 },
            object_height_m: m.height_m,
            object_length_m: m.footprint_m[0],
            closing_up,
            contact_alignment,
            observed_width,
        }
    }

    /// Object `c`'s contact alignment and observed width for a grasp at `pose`
    /// ([`Holding::contact_alignment`], [`Holding::observed_width`]).
    fn contacts(&self, pose: &Pose, gripper: &Gripper, c: usize) -> (f32, f32) {
        let region = gripper.boxes().closing_region;
        // The region's corners are within this of its centre.
        let reach = 0.5 * Vec3::from(region.max).distance(Vec3::from(region.min));
        let mut inside: Vec<(u32, f32)> = Vec::new();
        self.index.near(pose.translation, reach, |i| {
            if self.owner[i as usize] as usize == c {
                let q = pose.inverse_transform_point(self.points[i as usize]);
                if region.contains(q.to_array()) {
                    inside.push((i, q.y));
                }
            }
        });
        let (lo, hi) = inside
            .iter()
            .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &(_, y)| {
                (lo.min(y), hi.max(y))
            });
        if inside.is_empty() || !(hi - lo).is_finite() {
            return (0.0, 0.0);
        }
        let (mut wide_lo, mut wide_hi) = (lo, hi);
        self.prior_index.near(pose.translation, reach, |i| {
            if self.prior_owner[i as usize] as usize == c {
                let q = pose.inverse_transform_point(self.prior[i as usize]);
                if region.contains(q.to_array()) {
                    wide_lo = wide_lo.min(q.y);
                    wide_hi = wide_hi.max(q.y);
                }
            }
        });
        let closing = pose.rotation * Vec3::Y;
        let alignment = [lo, hi]
            .into_iter()
            .filter_map(|outer| {
                let touching: Vec<u32> = inside
                    .iter()
                    .filter(|&&(_, y)| (y - outer).abs() <= CONTACT_BAND_M)
                    .map(|&(i, _)| i)
                    .collect();
                self.side_alignment(&touching, c, closing)
            })
            .fold(0.0f32, f32::max);
        let width = ((wide_hi - wide_lo) / gripper.max_opening_m).clamp(0.0, 1.0);
        (alignment, width)
    }

    /// The mean `|normal · closing|` over (up to [`CONTACT_SAMPLES`] of) the contact points
    /// `touching` of object `c`; `None` for fewer than three points or no normal.
    fn side_alignment(&self, touching: &[u32], c: usize, closing: Vec3) -> Option<f32> {
        if touching.len() < 3 {
            return None;
        }
        let stride = touching.len().div_ceil(CONTACT_SAMPLES);
        let r2 = NORMAL_RADIUS_M * NORMAL_RADIUS_M;
        let (mut sum, mut n) = (0.0f32, 0usize);
        let mut nb = Vec::new();
        for &i in touching.iter().step_by(stride) {
            let p = self.points[i as usize];
            nb.clear();
            self.index.near(p, NORMAL_RADIUS_M, |j| {
                let q = self.points[j as usize];
                if self.owner[j as usize] as usize == c && q.distance_squared(p) <= r2 {
                    nb.push(q);
                }
            });
            // Fewer points than this fit no plane on a noisy view.
            if nb.len() >= 6 {
                let (_, axes, _) = pca(&nb);
                let a = axes.z_axis.dot(closing).abs();
                if a.is_finite() {
                    sum += a.min(1.0);
                    n += 1;
                }
            }
        }
        (n > 0).then(|| sum / n as f32)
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
    fn pads_on_a_box_side_are_aligned_and_pads_on_a_roof_meet_it_at_its_slope() {
        let g = Gripper::pr2();
        // Top-down, closing along world y, the pads' height along world x.
        let down = Quat::from_rotation_y(std::f32::consts::FRAC_PI_2);
        let grasp = Pose::from_parts(Vec3::new(0.0, 0.0, 0.05), down);
        // A 4 cm wide box (its -y side seen), grasped below its top's edge (the region
        // spans 2.1 cm either side of the centre): one pad meets a face square on.
        let low = Pose::from_parts(Vec3::new(0.0, 0.0, 0.03), down);
        let boxed = scene(box_points([0.0, 0.0], [0.1, 0.04, 0.06]));
        let square = boxed.holding(&low, &g);
        assert!(square.contact_alignment > 0.95, "{square:?}");
        // Only the seen side is there; across the top, the box's whole width.
        assert!(square.observed_width < 0.01, "{square:?}");
        let top = boxed.holding(&grasp, &g);
        assert!(
            (top.observed_width - 0.04 / g.max_opening_m).abs() < 0.02,
            "{top:?}"
        );
        // Without the pads' features the rest is the same.
        let bare = boxed.without_pads().holding(&grasp, &g);
        assert_eq!(
            bare,
            Holding {
                contact_alignment: 0.0,
                observed_width: 0.0,
                ..top
            }
        );
        // A roof ridge along x, 45° slopes from z = 6 cm down to 3 cm: both pads meet a
        // slope, |n · y| = cos 45°.
        let mut roof = Vec::new();
        for i in 0..=25 {
            for j in 0..=30 {
                let y = -0.03 + j as f32 * 0.002;
                roof.push(Vec3::new(-0.05 + i as f32 * 0.004, y, 0.06 - y.abs()));
            }
        }
        let slope = scene(roof).holding(&grasp, &g);
        assert!(
            (slope.contact_alignment - std::f32::consts::FRAC_1_SQRT_2).abs() < 0.05,
            "{slope:?}"
        );
        assert!(
            (slope.observed_width - 0.06 / g.max_opening_m).abs() < 0.02,
            "{slope:?}"
        );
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
