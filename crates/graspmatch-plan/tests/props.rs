//! Property tests of the planner's geometric kernels against plain definitions.

use glam::{Quat, Vec3};
use graspmatch_core::Gripper;
use graspmatch_geometry::sampling::gripper_pose;
use graspmatch_plan::approach::{body_corners, deepest_depth};
use graspmatch_plan::scene::{Plane, footprint_axis};
use proptest::prelude::*;

proptest! {
    /// At the deepest depth the lowest corner sits exactly at the clearance: checked by
    /// placing the gripper and measuring every corner.
    #[test]
    fn deepest_depth_puts_the_lowest_corner_at_the_clearance(
        yaw in 0.0f32..std::f32::consts::TAU,
        tilt in 0.0f32..1.2,
        roll in 0.0f32..std::f32::consts::TAU,
        height in 0.0f32..0.1,
        clearance in 0.0f32..0.01,
    ) {
        let plane = Plane { normal: Vec3::Z, offset: 0.0 };
        let x = (Quat::from_rotation_z(yaw) * Quat::from_rotation_y(tilt) * -Vec3::Z).normalize();
        let y = Quat::from_axis_angle(x, roll) * x.any_orthonormal_vector();
        let corners = body_corners(&Gripper::pr2());
        let p = Vec3::new(0.02, -0.01, height);
        let d = deepest_depth(p, x, y, &plane, &corners, clearance);
        let pose = gripper_pose(p + x * d, x, y);
        let lowest = corners.iter().map(|&c| pose.transform_point(c).z).fold(f32::INFINITY, f32::min);
        prop_assert!((lowest - clearance).abs() < 1e-4, "lowest {lowest}");
    }

    /// The footprint axis of a rotated rectangle of points is its long side, to the
    /// search's 3° step.
    #[test]
    fn the_footprint_axis_is_a_rectangles_long_side(
        angle in 0.0f32..std::f32::consts::PI,
        long in 0.04f32..0.2,
        ratio in 0.2f32..0.8,
    ) {
        let plane = Plane { normal: Vec3::Z, offset: 0.0 };
        let short = long * ratio;
        let (s, c) = angle.sin_cos();
        let mut pts = Vec::new();
        for i in 0..=20 {
            for j in 0..=10 {
                let (u, v) = (long * (i as f32 / 20.0 - 0.5), short * (j as f32 / 10.0 - 0.5));
                pts.push(Vec3::new(c * u - s * v, s * u + c * v, 0.02));
            }
        }
        let a = footprint_axis(&pts, &plane);
        let truth = Vec3::new(c, s, 0.0);
        prop_assert!(a.dot(truth).abs() > 2.5f32.to_radians().cos(), "{a:?} vs {truth:?}");
    }
}
