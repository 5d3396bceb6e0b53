//! Local optimisation of a good grasp's energy: the last step of a grasp planner.
//!
//! The paper's database grasps came out of *GraspIt!*'s planner, which searches for low
//! energy and so returns grasps at (or near) local minima of the metric, several restarts
//! often ending on the same graspable feature. Antipodal sampling alone returns good grasps
//! spread evenly over the good range, half of them close to the threshold of 10 where good
//! and bad grasps look alike. [`refine`] moves a good grasp downhill: random steps about the
//! grasp centre, shrinking from the configured size to a tenth of it, each kept only when it
//! lowers the (robust) energy without a collision.

use glam::Vec3;
use graspmatch_core::Gripper;
use parry3d::math::Pose;
use rand::Rng;
use serde::{Deserialize, Serialize};

use crate::quality::{Quality, QualityParams, evaluate, evaluate_robust_below};
use crate::sampling::{SamplingParams, perturb};
use crate::scene::Scene;

/// How good grasps are optimised before they are stored.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RefineParams {
    /// Downhill steps tried per good grasp (0, the default: store grasps as sampled). A step
    /// screened out at its nominal pose costs one quality evaluation, any other eight to
    /// thirteen.
    pub steps: usize,
    /// Largest translation of the first step, metres (the last is a tenth of it).
    pub translation_m: f32,
    /// Largest rotation of the first step, radians (the last is a tenth of it).
    pub rotation_rad: f32,
}

impl Default for RefineParams {
    fn default() -> Self {
        Self {
            steps: 0,
            translation_m: 0.03,
            rotation_rad: 0.6,
        }
    }
}

/// Why a step is refused besides a higher energy: with a support plane, an approach that
/// points up by more than this would come from under the table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RefineLimits {
    /// Largest upward component of the approach axis, or `None` without a support plane.
    pub max_upward_approach: Option<f32>,
}

/// `start` (a pose and its quality) moved downhill in energy by `params.steps` random
/// steps; returns the best pose found and its quality, `start` itself when no step helped.
/// A colliding start is returned unchanged.
pub fn refine(
    scene: &Scene,
    gripper: &Gripper,
    start: (Pose, Quality),
    quality: &QualityParams,
    params: &RefineParams,
    limits: RefineLimits,
    rng: &mut impl Rng,
) -> (Pose, Quality) {
    let (mut best, mut best_q) = start;
    if best_q.energy < 0.0 || params.steps == 0 {
        return (best, best_q);
    }
    for step in 0..params.steps {
        // Step sizes shrink geometrically from 1 to 1/10 of the configured size.
        let shrink = 0.1f32.powf(step as f32 / (params.steps.max(2) - 1) as f32);
        let size = SamplingParams {
            perturb_translation_m: params.translation_m * shrink,
            perturb_rotation_rad: params.rotation_rad * shrink,
            ..SamplingParams::default()
        };
        let pose = perturb(&best, &size, rng);
        if limits
            .max_upward_approach
            .is_some_and(|m| pose.transform_vector(Vec3::X).z > m)
        {
            continue;
        }
        // Screening at the nominal pose first (1 evaluation instead of 13): a step whose
        // nominal energy is no better than the current robust energy is almost never a
        // robust improvement, and most steps are refused.
        let nominal = evaluate(scene, gripper, &pose, quality);
        if nominal.energy < 0.0 || nominal.energy >= best_q.energy {
            continue;
        }
        if let Some(q) =
            evaluate_robust_below(scene, gripper, &pose, quality, nominal, best_q.energy)
        {
            best = pose;
            best_q = q;
        }
    }
    (best, best_q)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::quality::evaluate_robust;
    use crate::sampling::gripper_pose;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn setup() -> (Scene, Gripper, QualityParams) {
        let mesh = crate::Mesh::cuboid(Vec3::new(0.025, 0.025, 0.1));
        (
            Scene::new(mesh, None).expect("scene"),
            Gripper::pr2(),
            QualityParams::default(),
        )
    }

    #[test]
    fn refining_never_raises_the_energy_and_improves_a_tilted_grasp() {
        let (scene, gripper, qp) = setup();
        // Closing across the box, approach tilted 0.25 rad and the palm 2 cm back: good-ish
        // but well above the minimum.
        let tilt = glam::Quat::from_rotation_y(0.25);
        let start = gripper_pose(Vec3::new(-0.02, 0.0, 0.0), tilt * Vec3::X, Vec3::Y);
        let q0 = evaluate_robust(&scene, &gripper, &start, &qp);
        assert!(q0.energy >= 0.0, "start collides: {q0:?}");
        let params = RefineParams {
            steps: 40,
            ..RefineParams::default()
        };
        let limits = RefineLimits {
            max_upward_approach: None,
        };
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let (pose, q) = refine(
            &scene,
            &gripper,
            (start, q0),
            &qp,
            &params,
            limits,
            &mut rng,
        );
        assert!(q.energy <= q0.energy);
        assert!(
            q.energy < q0.energy - 0.5,
            "no progress: {} -> {}",
            q0.energy,
            q.energy
        );
        // The returned quality is the pose's own.
        assert_eq!(
            evaluate_robust(&scene, &gripper, &pose, &qp).energy,
            q.energy
        );
        assert!(evaluate(&scene, &gripper, &pose, &qp).energy >= 0.0);
    }

    #[test]
    fn zero_steps_or_a_colliding_start_return_the_start() {
        let (scene, gripper, qp) = setup();
        let start = gripper_pose(Vec3::ZERO, Vec3::X, Vec3::Y);
        let q0 = Quality::colliding();
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let limits = RefineLimits {
            max_upward_approach: None,
        };
        let on = RefineParams {
            steps: 10,
            ..RefineParams::default()
        };
        let (p, q) = refine(&scene, &gripper, (start, q0), &qp, &on, limits, &mut rng);
        assert_eq!((p, q.energy), (start, -1.0));
        let q1 = evaluate_robust(&scene, &gripper, &start, &qp);
        let off = RefineParams {
            steps: 0,
            ..RefineParams::default()
        };
        let (p, q) = refine(&scene, &gripper, (start, q1), &qp, &off, limits, &mut rng);
        assert_eq!((p, q), (start, q1));
    }
}
