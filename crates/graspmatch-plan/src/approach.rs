//! The gripper poses tried around one observed surface point: approaches along and tilted
//! from the surface normal, straight down from above the table, several closing axes, and
//! depths that stop the fingertips a clearance above the support plane (so that objects
//! lower than the fingers are long, flat cutlery, a die, are grasped across their narrow
//! width rather than never proposed).

use glam::{Quat, Vec3};
use graspmatch_geometry::Pose;
use graspmatch_geometry::sampling::gripper_pose;
use serde::{Deserialize, Serialize};

use crate::scene::Plane;

/// Which poses are tried around each sampled surface point.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SearchParams {
    /// Depths of the closing region's centre past the sampled surface point, metres; the
    /// deepest depth the table allows is tried as well.
    pub depths_m: Vec<f32>,
    /// Closing-axis rotations tried about each normal approach (evenly over 180°).
    pub rotations: usize,
    /// Tilts of the approach from the inward normal about the closing axis, radians.
    pub tilts_rad: Vec<f32>,
    /// Closing axes tried (evenly over 180° about the vertical) for the approach straight
    /// down onto the table, at every sampled point; 0 = none.
    pub top_down_rotations: usize,
    /// Least height of every gripper corner above the support plane, metres: the
    /// fingertips of a grasp near the table stop here ([`DEFAULT_TABLE_CLEARANCE_M`]).
    pub table_clearance_m: f32,
}

/// How far above the support plane the fingertips of a grasp near the table stop by
/// default, metres. A robot's pose error of 3 mm and 3° (the physics trial's perturbations)
/// puts a fingertip this close through the table in about a quarter of the perturbed
/// trials of such grasps. 6 mm (measured in stop 37, not kept) fixed that but lowered the
/// first grasp's success at the nominal pose by 2-3 of 195 planning scenes and the
/// best-scored candidate's by 3 of 65 new-object scenes on each of two seeds (the matching
/// score's by 5-8: the database's near-table examples stop at 3 mm; docs/planning.md,
/// "Table clearance").
pub const DEFAULT_TABLE_CLEARANCE_M: f32 = 0.003;

impl Default for SearchParams {
    fn default() -> Self {
        Self {
            depths_m: vec![-0.005, 0.005, 0.015],
            rotations: 2,
            tilts_rad: vec![0.0, -0.5, 0.5],
            top_down_rotations: 4,
            table_clearance_m: DEFAULT_TABLE_CLEARANCE_M,
        }
    }
}

impl SearchParams {
    /// A finer search for objects the default one found no grasp on: more closing axes,
    /// more tilts and depths.
    pub fn finer(&self) -> Self {
        let mut depths = self.depths_m.clone();
        for d in [-0.015, -0.01, 0.0, 0.01, 0.02] {
            if !depths.iter().any(|&e| (e - d).abs() < 1e-4) {
                depths.push(d);
            }
        }
        let mut tilts = self.tilts_rad.clone();
        for t in [-1.0f32, -0.25, 0.25, 1.0] {
            if !tilts.iter().any(|&e| (e - t).abs() < 1e-4) {
                tilts.push(t);
            }
        }
        Self {
            depths_m: depths,
            rotations: (self.rotations * 3).max(6),
            tilts_rad: tilts,
            top_down_rotations: (self.top_down_rotations * 2).max(8),
            table_clearance_m: self.table_clearance_m,
        }
    }
}

pub use graspmatch_geometry::sampling::body_corners;

/// The deepest depth past `point` along approach `x` (closing axis `y`) at which every
/// corner of `corners` stays `clearance_m` above `plane`, metres; infinite when the
/// approach does not go towards the plane.
pub fn deepest_depth(
    point: Vec3,
    x: Vec3,
    y: Vec3,
    plane: &Plane,
    corners: &[Vec3],
    clearance_m: f32,
) -> f32 {
    graspmatch_geometry::sampling::deepest_depth(
        plane.distance(point),
        x,
        y,
        plane.normal,
        corners,
        clearance_m,
    )
}

/// Everything [`poses_at`] needs besides the point.
#[derive(Debug, Clone, Copy)]
pub struct Context<'a> {
    /// The support plane, if one was found.
    pub plane: Option<&'a Plane>,
    /// The gripper's solid corners ([`body_corners`]).
    pub corners: &'a [Vec3],
    /// Half the length of the closing region along the approach, metres: a centre deeper
    /// than this above the point leaves the point outside the closing region.
    pub half_length_m: f32,
}

/// Appends to `out` the poses tried at surface point `point` with outward normal `normal`
/// on an object whose long axis is `axis` and whose footprint on the table is longest
/// along `footprint` (the straight-down approaches close across it); returns how many poses were not tried because
/// the gripper would come too close to the table at them.
pub fn poses_at(
    point: Vec3,
    normal: Vec3,
    axis: Vec3,
    footprint: Vec3,
    ctx: &Context<'_>,
    search: &SearchParams,
    out: &mut Vec<Pose>,
) -> usize {
    let mut clipped = 0;
    let x0 = -normal;
    let up = ctx.plane.map(|p| p.normal);
    // Approaches from below the table are never tried.
    let allowed = |x: Vec3| up.is_none_or(|u| x.dot(u) < 0.2);
    let mut across = x0.cross(axis).normalize_or_zero();
    if across == Vec3::ZERO {
        across = x0.any_orthonormal_vector();
    }
    let z0 = x0.cross(across);
    for &tilt in &search.tilts_rad {
        // About the closing axis: the fingers still close across the object; the palm
        // comes from further along it. (Tilting about the pads' height axis, as GPD's
        // hand search does, turned the closing axis up into edge pinches that held in
        // under half the physics trials.)
        let (s, c) = tilt.sin_cos();
        let x = (x0 * c + z0 * s).normalize();
        let y_base = across;
        if !allowed(x) {
            continue;
        }
        // Closing-axis rotations only about the untilted approach: tilted ones keep the
        // closing axis across the object.
        let rotations = if tilt == 0.0 {
            search.rotations.max(1)
        } else {
            1
        };
        for r in 0..rotations {
            let a = std::f32::consts::PI * r as f32 / rotations as f32;
            let y = Quat::from_axis_angle(x, a) * y_base;
            clipped += push_depths(point, x, y, ctx, search, out);
        }
    }
    // Straight down onto the table, closing across the object's long axis and turned from
    // it: how a flat or small object is picked up. Skipped where the normal approach
    // already comes from nearly straight above.
    if let (Some(u), true) = (up, search.top_down_rotations > 0) {
        let x = -u;
        if x0.dot(x) < 0.95 {
            let mut y0 = (footprint - u * footprint.dot(u)).normalize_or_zero();
            if y0 == Vec3::ZERO {
                y0 = x.any_orthonormal_vector();
            }
            // Across the axis first.
            let y0 = x.cross(y0).normalize();
            for r in 0..search.top_down_rotations {
                let a = std::f32::consts::PI * r as f32 / search.top_down_rotations as f32;
                let y = Quat::from_axis_angle(x, a) * y0;
                clipped += push_depths(point, x, y, ctx, search, out);
            }
        }
    }
    clipped
}

/// The poses at `point` with approach `x` and closing axis `y` for each configured depth
/// the table allows, and the deepest one it allows; returns the depths it did not allow.
fn push_depths(
    point: Vec3,
    x: Vec3,
    y: Vec3,
    ctx: &Context<'_>,
    search: &SearchParams,
    out: &mut Vec<Pose>,
) -> usize {
    let deepest = ctx.plane.map_or(f32::INFINITY, |pl| {
        deepest_depth(point, x, y, pl, ctx.corners, search.table_clearance_m)
    });
    let shallowest = -ctx.half_length_m + 0.002;
    let mut clipped = 0;
    for &d in &search.depths_m {
        if d <= deepest {
            out.push(gripper_pose(point + x * d, x, y));
        } else {
            clipped += 1;
        }
    }
    if clipped > 0 && deepest >= shallowest {
        out.push(gripper_pose(point + x * deepest, x, y));
        clipped -= 1;
    }
    clipped
}

#[cfg(test)]
mod tests {
    use super::*;
    use graspmatch_core::Gripper;

    fn table() -> Plane {
        Plane {
            normal: Vec3::Z,
            offset: 0.0,
        }
    }

    #[test]
    fn the_deepest_depth_puts_the_lowest_corner_at_the_clearance() {
        let g = Gripper::pr2();
        let corners = body_corners(&g);
        let pl = table();
        for (x, y) in [
            (-Vec3::Z, Vec3::X),
            (Vec3::new(0.3, 0.0, -1.0).normalize(), Vec3::Y),
        ] {
            let p = Vec3::new(0.1, 0.0, 0.012);
            let d = deepest_depth(p, x, y, &pl, &corners, 0.003);
            let pose = gripper_pose(p + x * d, x, y);
            let lowest = corners
                .iter()
                .map(|&c| pose.transform_point(c).z)
                .fold(f32::INFINITY, f32::min);
            assert!((lowest - 0.003).abs() < 1e-5, "{lowest}");
        }
        assert!(deepest_depth(Vec3::ZERO, Vec3::Z, Vec3::X, &pl, &corners, 0.003).is_infinite());
    }

    #[test]
    fn a_flat_object_gets_top_down_poses_whose_fingertips_clear_the_table() {
        let g = Gripper::pr2();
        let corners = body_corners(&g);
        let pl = table();
        let ctx = Context {
            plane: Some(&pl),
            corners: &corners,
            half_length_m: 0.021,
        };
        let mut out = Vec::new();
        // The top of a 1.5 cm-thick bar lying along x.
        poses_at(
            Vec3::new(0.0, 0.0, 0.015),
            Vec3::Z,
            Vec3::X,
            Vec3::X,
            &ctx,
            &SearchParams::default(),
            &mut out,
        );
        assert!(!out.is_empty());
        for pose in &out {
            let lowest = corners
                .iter()
                .map(|&c| pose.transform_point(c).z)
                .fold(f32::INFINITY, f32::min);
            assert!(lowest >= 0.003 - 1e-5, "a corner at {lowest}");
        }
        // One of them comes straight down and closes across the bar.
        assert!(out.iter().any(|p| {
            p.transform_vector(Vec3::X).dot(-Vec3::Z) > 0.999
                && p.transform_vector(Vec3::Y).dot(Vec3::Y).abs() > 0.999
        }));
    }
}
