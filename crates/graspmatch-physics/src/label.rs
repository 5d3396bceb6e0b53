//! A grasp's physics label: the share of trials that held, over the nominal pose and small
//! random perturbations of it.

use graspmatch_core::Gripper;
use parry3d::math::Pose;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use graspmatch_geometry::sampling::perturb_normal as perturb;

use crate::object::PlacedObject;
use crate::params::TrialParams;
use crate::trial::{NotRun, Outcome, TrialResult, run_trial};

/// The physics label of one grasp.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PhysicsLabel {
    /// Trials that held.
    pub held: u32,
    /// Trials counted (0 when the nominal grasp was not run).
    pub trials: u32,
    /// Why the nominal grasp was not simulated, if it was not.
    pub not_run: Option<NotRun>,
    /// Every trial, nominal first.
    pub results: Vec<TrialResult>,
}

impl PhysicsLabel {
    /// Share of the trials that held, in [0, 1]; 0 for a grasp that was not run.
    pub fn success(&self) -> f32 {
        if self.trials == 0 {
            0.0
        } else {
            self.held as f32 / self.trials as f32
        }
    }

    /// Total simulation steps.
    pub fn steps(&self) -> u64 {
        self.results.iter().map(|r| r.steps as u64).sum()
    }
}

/// Tries `gripper` at `world_from_gripper` `params.trials` times: once as given, then at
/// perturbed poses drawn from `seed`. A grasp whose nominal pose cannot be run (through the
/// plane, or colliding) gets no trial at all; a perturbed pose that collides counts as a
/// failed trial (the robot would have knocked the object).
pub fn label_grasp(
    placed: &PlacedObject,
    gripper: &Gripper,
    world_from_gripper: &Pose,
    params: &TrialParams,
    seed: u64,
) -> PhysicsLabel {
    // The nominal trial makes the pre-trial checks: if it cannot run, no trial counts.
    let nominal = run_trial(placed, gripper, world_from_gripper, params);
    if let Outcome::NotRun(why) = nominal.outcome {
        return PhysicsLabel {
            held: 0,
            trials: 0,
            not_run: Some(why),
            results: Vec::new(),
        };
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut results = Vec::with_capacity(params.trials as usize);
    results.push(nominal);
    for _ in 1..params.trials {
        let pose = perturb(
            world_from_gripper,
            params.perturb_position_m,
            params.perturb_rotation_deg,
            &mut rng,
        );
        results.push(run_trial(placed, gripper, &pose, params));
    }
    PhysicsLabel {
        held: results
            .iter()
            .filter(|r| r.outcome == Outcome::Held)
            .count() as u32,
        trials: results.len() as u32,
        not_run: None,
        results,
    }
}
