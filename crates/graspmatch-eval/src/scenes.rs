//! Fixed scenes the speed benchmarks measure on: three generated household shapes on a
//! table seen by one 640×480 Kinect-like view, with antipodal grasps on them.

use glam::Vec3;
use graspmatch_core::Gripper;
use graspmatch_geometry::sampling::{SamplingParams, antipodal};
use graspmatch_geometry::stable::place_on_table;
use graspmatch_geometry::{Mesh, Pose};
use graspmatch_sensor::simulate::{NoiseModel, SimScene};
use graspmatch_sensor::{Intrinsics, View, look_at};
use rand::SeedableRng;

use crate::experiments::ExperimentError;

/// The benchmark scene: a depth view and grasps on the objects it sees.
#[derive(Debug, Clone)]
pub struct BenchScene {
    /// The view (depth image and the camera's pose in the world).
    pub view: View,
    /// The camera's pose in the world (table) frame.
    pub world_from_camera: Pose,
    /// Antipodal grasps on the objects (world frame), deterministic.
    pub grasps: Vec<Pose>,
}

/// A box, a can and a ball on the table, one noisy 640×480 view from the front left, and
/// up to `count` antipodal grasps (fewer only if the sampler fails 100 times a grasp).
pub fn tabletop(count: usize) -> Result<BenchScene, ExperimentError> {
    let meshes = [
        Mesh::cuboid(Vec3::new(0.02, 0.03, 0.05)),
        Mesh::cylinder(0.03, 0.12, 48),
        Mesh::sphere(0.035, 3),
    ];
    let placed = place_on_table(&meshes, 0.05)?;
    let sim = SimScene::new(&placed, Some(0.0))?;
    let camera = look_at(Vec3::new(0.6, -0.3, 0.5), Vec3::new(0.0, 0.0, 0.05));
    let image = sim.render(&Intrinsics::vga(), &camera, &NoiseModel::kinect(), 1);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let mut grasps = Vec::with_capacity(count);
    let all = sim.scene().mesh().clone();
    let areas = all.area_table();
    let gripper = Gripper::pr2();
    let mut tries = 0;
    while grasps.len() < count && tries < 100 * count {
        tries += 1;
        if let Some(pose) = antipodal(
            &all,
            &areas,
            sim.scene(),
            &gripper,
            &SamplingParams::default(),
            &mut rng,
        ) {
            grasps.push(pose);
        }
    }
    Ok(BenchScene {
        view: View::Depth {
            image,
            world_from_camera: camera,
        },
        world_from_camera: camera,
        grasps,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_bench_scene_sees_its_objects_and_has_the_grasps_asked_for() {
        let s = tabletop(20).expect("scene");
        assert_eq!(s.grasps.len(), 20);
        let View::Depth { image, .. } = &s.view else {
            panic!("a depth view")
        };
        assert_eq!(
            (image.intrinsics.width, image.intrinsics.height),
            (640, 480)
        );
        let returns = image.depth_m.iter().filter(|&&d| d > 0.0).count();
        assert!(returns > 10_000, "{returns} returns");
        // Deterministic.
        let again = tabletop(20).expect("scene");
        assert_eq!(s.grasps, again.grasps);
    }
}
