//! The pose perturbation of repeated trials.

use glam::{Quat, Vec3};
use graspmatch_physics::perturb;
use parry3d::math::Pose;
use proptest::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

proptest! {
    #[test]
    fn zero_spread_leaves_the_pose_alone(seed in any::<u64>(), x in -1.0f32..1.0, a in 0.0f32..6.0) {
        let pose = Pose::from_parts(Vec3::new(x, 0.2, -0.1), Quat::from_rotation_z(a));
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let p = perturb(&pose, 0.0, 0.0, &mut rng);
        prop_assert!((p.translation - pose.translation).length() < 1e-6);
        prop_assert!(p.rotation.angle_between(pose.rotation) < 1e-3);
    }

    #[test]
    fn perturbed_rotations_stay_unit_and_near(seed in any::<u64>(), a in 0.0f32..6.0) {
        let pose = Pose::from_parts(Vec3::ZERO, Quat::from_rotation_x(a));
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let p = perturb(&pose, 0.003, 3.0, &mut rng);
        prop_assert!((p.rotation.length() - 1.0).abs() < 1e-4);
        // Six standard deviations is a bound no fair draw reaches.
        prop_assert!(p.rotation.angle_between(pose.rotation) < 18f32.to_radians());
        prop_assert!(p.translation.length() < 6.0 * 0.003 * 3f32.sqrt());
    }
}

#[test]
fn perturbation_spread_matches_its_parameters() {
    let pose = Pose::IDENTITY;
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let n = 4000;
    let (mut sx, mut sa) = (0.0f64, 0.0f64);
    for _ in 0..n {
        let p = perturb(&pose, 0.003, 3.0, &mut rng);
        sx += (p.translation.x as f64).powi(2);
        sa += (p.rotation.angle_between(Quat::IDENTITY).to_degrees() as f64).powi(2);
    }
    let sd_x = (sx / n as f64).sqrt();
    let sd_a = (sa / n as f64).sqrt();
    assert!((sd_x - 0.003).abs() < 0.0003, "position sd {sd_x}");
    assert!((sd_a - 3.0).abs() < 0.3, "rotation sd {sd_a}");
}
