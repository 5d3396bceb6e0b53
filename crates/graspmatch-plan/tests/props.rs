//! Property tests of the planner's geometric kernels against plain definitions.

use glam::{Quat, Vec3};
use graspmatch_core::Gripper;
use graspmatch_geometry::sampling::gripper_pose;
use graspmatch_plan::PointTest;
use graspmatch_plan::approach::{body_corners, deepest_depth};
use graspmatch_plan::index::PointIndex;
use graspmatch_plan::planner::{Reject, rejected};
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

    /// The point test of a pose, which skips the index's buckets that cannot reach a
    /// gripper box, judges every pose as the plain definition does over every point: a
    /// point more than 2 mm inside a finger or the palm, or in the closing region within the
    /// pad margin of a pad, rejects it; else too few points in the closing region do.
    #[test]
    fn the_point_test_equals_its_definition_over_every_point(
        cloud in prop::collection::vec(prop::array::uniform3(-0.1f32..0.1), 0..400),
        yaw in 0.0f32..std::f32::consts::TAU,
        tilt in 0.0f32..3.0,
        roll in 0.0f32..std::f32::consts::TAU,
        centre in prop::array::uniform3(-0.03f32..0.03),
        min_closing in 0usize..12,
        pad_margin_m in 0.0f32..0.006,
        cell in prop_oneof![Just(0.02f32), 0.005f32..0.05],
    ) {
        let gripper = Gripper::pr2();
        let points: Vec<Vec3> = cloud.iter().map(|&p| Vec3::from(p)).collect();
        let index = PointIndex::new(&points, cell);
        let corners = body_corners(&gripper);
        let test = PointTest {
            points: &points,
            index: &index,
            plane: None,
            gripper: &gripper,
            corners: &corners,
            min_closing,
            clearance_m: 0.0,
            pad_margin_m,
        };
        let x = (Quat::from_rotation_z(yaw) * Quat::from_rotation_y(tilt) * -Vec3::Z).normalize();
        let y = Quat::from_axis_angle(x, roll) * x.any_orthonormal_vector();
        let pose = gripper_pose(Vec3::from(centre), x, y);
        // The definition, point by point.
        let boxes = gripper.boxes();
        let within = |b: &graspmatch_core::Aabb, p: Vec3| {
            (0..3).all(|a| p[a] > b.min[a] + 0.002 && p[a] < b.max[a] - 0.002)
        };
        let mut hit = false;
        let mut inside = 0;
        for &w in &points {
            let p = pose.inverse_transform_point(w);
            if within(&boxes.fingers[0], p) || within(&boxes.fingers[1], p) || within(&boxes.palm, p) {
                hit = true;
            } else if boxes.closing_region.contains(p.to_array()) {
                hit |= p.y.abs() > boxes.closing_region.max[1] - pad_margin_m;
                inside += 1;
            }
        }
        let want = if hit {
            Some(Reject::HitsPoints)
        } else if inside < min_closing {
            Some(Reject::Empty)
        } else {
            None
        };
        prop_assert_eq!(rejected(&test, &pose), want);
    }
}
