//! Static transforms between frames (`/tf_static` and the node's parameters), and the
//! planning frame's pose of any frame they connect to it.

use std::collections::HashMap;

use graspmatch_geometry::Pose;

use crate::convert::{ConvertError, pose_from_transform};
use crate::msgs::TfMessage;

/// Longest chain of parents followed (a cycle in the transforms stops there).
const MAX_DEPTH: usize = 64;

/// Fixed transforms: each child frame's pose in its parent.
#[derive(Debug, Clone, Default)]
pub struct Frames {
    parent_from_child: HashMap<String, (String, Pose)>,
}

impl Frames {
    /// `child`'s pose in `parent` (replacing an earlier one for `child`).
    pub fn insert(&mut self, parent: &str, child: &str, parent_from_child: Pose) {
        self.parent_from_child.insert(
            strip(child).to_string(),
            (strip(parent).to_string(), parent_from_child),
        );
    }

    /// Adds every transform of a `/tf_static` message; returns how many were taken (a
    /// transform with a bad rotation is left out, and said why).
    pub fn add_tf(&mut self, msg: &TfMessage) -> (usize, Vec<ConvertError>) {
        let mut taken = 0;
        let mut errors = Vec::new();
        for t in &msg.transforms {
            match pose_from_transform(&t.transform) {
                Ok(p) => {
                    self.insert(&t.header.frame_id, &t.child_frame_id, p);
                    taken += 1;
                }
                Err(e) => errors.push(ConvertError(format!(
                    "/tf_static {} -> {}: {e}",
                    t.header.frame_id, t.child_frame_id
                ))),
            }
        }
        (taken, errors)
    }

    /// The root of `frame`'s tree and `frame`'s pose in it.
    fn root_from(&self, frame: &str) -> Result<(String, Pose), ConvertError> {
        let mut pose = Pose::IDENTITY;
        let mut at = strip(frame).to_string();
        for _ in 0..MAX_DEPTH {
            match self.parent_from_child.get(&at) {
                Some((parent, p)) => {
                    pose = *p * pose;
                    at = parent.clone();
                }
                None => return Ok((at, pose)),
            }
        }
        Err(ConvertError(format!(
            "the transforms above frame '{frame}' form a cycle"
        )))
    }

    /// `frame`'s pose in `planning` (`planning_from_frame`), if the transforms connect them.
    pub fn lookup(&self, planning: &str, frame: &str) -> Result<Pose, ConvertError> {
        let (root_a, root_from_planning) = self.root_from(planning)?;
        let (root_b, root_from_frame) = self.root_from(frame)?;
        if root_a != root_b {
            return Err(ConvertError(format!(
                "no transform from frame '{}' to the planning frame '{}' (give it on /tf_static or as the sensor_pose parameter)",
                strip(frame),
                strip(planning)
            )));
        }
        Ok(root_from_planning.inverse() * root_from_frame)
    }
}

/// A frame name without tf's old leading slash.
fn strip(frame: &str) -> &str {
    frame.strip_prefix('/').unwrap_or(frame)
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::{Quat, Vec3};

    fn pose(t: [f32; 3], axis: Vec3, angle: f32) -> Pose {
        Pose::from_parts(Vec3::from(t), Quat::from_axis_angle(axis, angle))
    }

    #[test]
    fn chains_compose_across_the_tree_and_unknown_frames_are_errors() {
        let mut f = Frames::default();
        let world_base = pose([1.0, 0.0, 0.0], Vec3::Z, 0.5);
        let base_cam = pose([0.0, 0.2, 1.0], Vec3::X, -1.0);
        let world_table = pose([0.0, -1.0, 0.7], Vec3::Z, 0.1);
        f.insert("world", "base", world_base);
        f.insert("base", "/camera", base_cam);
        f.insert("/world", "table", world_table);
        let p = Vec3::new(0.1, 0.2, 0.3);
        let expect = world_base * base_cam;
        let got = f.lookup("world", "camera").expect("world from camera");
        assert!((got.transform_point(p) - expect.transform_point(p)).length() < 1e-5);
        // Across branches: the table frame's view of the camera.
        let got = f.lookup("table", "camera").expect("table from camera");
        let expect = world_table.inverse() * world_base * base_cam;
        assert!((got.transform_point(p) - expect.transform_point(p)).length() < 1e-5);
        // Itself.
        let id = f.lookup("camera", "camera").expect("identity");
        assert!((id.transform_point(p) - p).length() < 1e-6);
        let e = f.lookup("world", "elsewhere").expect_err("unknown");
        assert!(e.0.contains("elsewhere") && e.0.contains("world"), "{e}");
        // A cycle is an error, not a hang.
        f.insert("camera", "world", Pose::IDENTITY);
        assert!(f.lookup("world", "camera").is_err());
    }
}
