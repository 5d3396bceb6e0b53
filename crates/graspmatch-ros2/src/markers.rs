//! The planned grasps for RViz: each open gripper's fingers and palm as a wireframe,
//! coloured from red (score 0) to green (score 1).

use glam::Vec3;
use graspmatch_core::{Aabb, Gripper};
use graspmatch_geometry::Pose;

use crate::msgs::{ColorRgba, Header, Marker, MarkerArray, Point, Vector3};

/// Marker namespace.
pub const NAMESPACE: &str = "graspmatch";

/// The 12 edges of `b`, as point pairs in its frame.
fn edges(b: &Aabb) -> Vec<[Vec3; 2]> {
    let c = |i: usize| {
        Vec3::new(
            if i & 1 == 0 { b.min[0] } else { b.max[0] },
            if i & 2 == 0 { b.min[1] } else { b.max[1] },
            if i & 4 == 0 { b.min[2] } else { b.max[2] },
        )
    };
    let mut out = Vec::with_capacity(12);
    for i in 0..8usize {
        for bit in [1, 2, 4] {
            if i & bit == 0 {
                out.push([c(i), c(i | bit)]);
            }
        }
    }
    out
}

/// Score `s` in [0, 1] as a colour from red to green.
pub fn score_colour(s: f64) -> ColorRgba {
    let s = s.clamp(0.0, 1.0) as f32;
    ColorRgba {
        r: 1.0 - s,
        g: s,
        b: 0.0,
        a: 1.0,
    }
}

/// A marker array that clears the earlier grasps, then draws `gripper` at each of `grasps`
/// (pose in `header`'s frame, score).
pub fn grasp_markers(header: &Header, gripper: &Gripper, grasps: &[(Pose, f64)]) -> MarkerArray {
    let boxes = gripper.boxes();
    let parts = [boxes.fingers[0], boxes.fingers[1], boxes.palm];
    let mut markers = vec![Marker {
        header: header.clone(),
        ns: NAMESPACE.into(),
        action: Marker::DELETE_ALL,
        ..Marker::default()
    }];
    for (i, (pose, score)) in grasps.iter().enumerate() {
        let points = parts
            .iter()
            .flat_map(edges)
            .flatten()
            .map(|p| {
                let w = pose.transform_point(p);
                Point {
                    x: w.x as f64,
                    y: w.y as f64,
                    z: w.z as f64,
                }
            })
            .collect();
        markers.push(Marker {
            header: header.clone(),
            ns: NAMESPACE.into(),
            id: i as i32,
            r#type: Marker::LINE_LIST,
            action: Marker::ADD,
            scale: Vector3 {
                x: 0.002,
                y: 0.0,
                z: 0.0,
            },
            color: score_colour(*score),
            points,
            ..Marker::default()
        });
    }
    MarkerArray { markers }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_grasp_is_three_boxes_of_twelve_edges_at_its_pose() {
        let g = Gripper::pr2();
        let pose = Pose::from_translation(Vec3::new(0.1, 0.2, 0.3));
        let m = grasp_markers(
            &Header::default(),
            &g,
            &[(pose, 0.75), (Pose::IDENTITY, 0.0)],
        );
        assert_eq!(m.markers.len(), 3);
        assert_eq!(m.markers[0].action, Marker::DELETE_ALL);
        let first = &m.markers[1];
        assert_eq!(first.points.len(), 3 * 12 * 2);
        assert_eq!(first.color, score_colour(0.75));
        // Every point is a box corner moved by the pose.
        let b = g.boxes().palm;
        let corner = Vec3::from(b.min) + Vec3::new(0.1, 0.2, 0.3);
        assert!(
            first.points.iter().any(|p| {
                (Vec3::new(p.x as f32, p.y as f32, p.z as f32) - corner).length() < 1e-6
            })
        );
        for pair in first.points.chunks(2) {
            let d = Vec3::new(
                (pair[0].x - pair[1].x) as f32,
                (pair[0].y - pair[1].y) as f32,
                (pair[0].z - pair[1].z) as f32,
            );
            // An edge runs along one axis.
            assert_eq!(d.to_array().iter().filter(|c| c.abs() > 1e-7).count(), 1);
        }
        assert_eq!(score_colour(2.0).g, 1.0);
    }
}
