//! The physics trial's cross-check against an independent engine: grasps of test objects
//! (planner candidates on a noisy view and perturbations of them) tried in the project's
//! rapier trial, written with everything another engine needs to run the same trial on the
//! same bodies: each object's convex parts, pose, mass and friction, the gripper's boxes and
//! the trial's phases. `scripts/mujoco_crosscheck.py` runs them in MuJoCo and reports the
//! agreement.

use glam::Vec3;
use graspmatch_core::Gripper;
use graspmatch_geometry::Pose;
use graspmatch_physics::{PhysicsObject, PhysicsParams, TrialParams, run_trial};
use graspmatch_plan::{PlanParams, candidates};
use graspmatch_sensor::simulate::{NoiseModel, SimScene};
use graspmatch_sensor::{Intrinsics, Observations, View};
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::Serialize;

use crate::experiments::ExperimentError;
use crate::generalisation::TestObject;

/// A pose as written: position and `[x, y, z, w]`.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct PoseOut {
    /// Metres.
    pub position: [f32; 3],
    /// Unit quaternion, `[x, y, z, w]`.
    pub orientation: [f32; 4],
}

impl From<&Pose> for PoseOut {
    fn from(p: &Pose) -> Self {
        Self {
            position: p.translation.to_array(),
            orientation: p.rotation.to_array(),
        }
    }
}

/// One object of the cross-check.
#[derive(Debug, Clone, Serialize)]
pub struct CrossObject {
    /// Its file name.
    pub name: String,
    /// Its family.
    pub family: String,
    /// Mass, kg.
    pub mass_kg: f32,
    /// Density, kg/m³.
    pub density_kg_m3: f32,
    /// Friction coefficient of its surface.
    pub friction: f32,
    /// Where it rests: `world_from_object`.
    pub world_from_object: PoseOut,
    /// Its convex parts' vertices, object frame, metres.
    pub hulls: Vec<Vec<[f32; 3]>>,
}

/// One grasp and what the rapier trial made of it.
#[derive(Debug, Clone, Serialize)]
pub struct CrossGrasp {
    /// Index into the objects.
    pub object: usize,
    /// `planner` or `perturbed`.
    pub kind: &'static str,
    /// `world_from_gripper`.
    pub pose: PoseOut,
    /// The rapier trial's outcome (`held`, `missed`, `dropped`).
    pub rapier: String,
    /// The rise of the object's centre of mass, metres.
    pub rapier_rise_m: f32,
    /// The gap between the pads when closing stopped, metres.
    pub rapier_closed_width_m: f32,
    /// The rapier trial squeezed the mesh clipped to the closing region instead of some
    /// convex parts (another engine given the parts alone runs a different body).
    pub between_pads: bool,
    /// Each finger's squeeze, newtons.
    pub grip_force_n: f32,
    /// Each finger's mass, kg.
    pub finger_mass_kg: f32,
}

/// The gripper as boxes, gripper frame, metres.
#[derive(Debug, Clone, Serialize)]
pub struct CrossGripper {
    /// The two fingers, `[min, max]`: finger 0 at −y closes towards +y.
    pub fingers: [[[f32; 3]; 2]; 2],
    /// The palm.
    pub palm: [[f32; 3]; 2],
    /// The closing region.
    pub closing_region: [[f32; 3]; 2],
    /// How far each finger travels, metres.
    pub travel_m: f32,
}

/// The whole export.
#[derive(Debug, Clone, Serialize)]
pub struct CrossCheck {
    /// The trial's parameters.
    pub trial: TrialParams,
    /// The gripper.
    pub gripper: CrossGripper,
    /// The objects.
    pub objects: Vec<CrossObject>,
    /// The grasps (those the pre-trial checks let run).
    pub grasps: Vec<CrossGrasp>,
}

/// Tries up to `per_object` grasps of each of `objects` (three in four planner candidates on
/// one noisy view, the rest perturbed by ~8 mm and ~12°) in the rapier trial and returns
/// them with the bodies; grasps the pre-trial checks refuse are left out.
pub fn crosscheck(
    objects: &[TestObject],
    gripper: &Gripper,
    spec: &graspmatch_core::GridSpec,
    physics: &PhysicsParams,
    per_object: usize,
    seed: u64,
    progress: &(dyn Fn() + Sync),
) -> Result<CrossCheck, ExperimentError> {
    let mut out_objects = Vec::new();
    let mut out_grasps = Vec::new();
    for (o, object) in objects.iter().enumerate() {
        let Some(stable) = object.resting_poses()?.first().copied() else {
            continue;
        };
        let placed_mesh = object
            .mesh
            .transformed(|v| stable.table_from_object.transform_point(v));
        let (lo, hi) = placed_mesh.bounds();
        let sim = SimScene::new(&[placed_mesh], Some(0.0))?;
        let params = object.body_params(&physics.object);
        let body = PhysicsObject::new(&object.mesh, &params)
            .map_err(|e| ExperimentError::Other(format!("{}: {e}", object.name)))?;
        let placed = body
            .place(stable.table_from_object)
            .map_err(|e| ExperimentError::Other(format!("{}: {e}", object.name)))?;
        let scene_seed = seed ^ ((o as u64) << 24);
        let mut rng = ChaCha8Rng::seed_from_u64(scene_seed);
        let camera = crate::planning::random_camera(0.5 * (lo + hi), &mut rng);
        let image = sim.render(
            &Intrinsics::vga(),
            &camera,
            &NoiseModel::kinect(),
            rand::RngExt::random(&mut rng),
        );
        let obs = Observations::new(vec![View::Depth {
            image,
            world_from_camera: camera,
        }])?;
        let plan = PlanParams {
            candidates: 100,
            seed: scene_seed,
            ..PlanParams::default()
        };
        let mut planned: Vec<Pose> = match candidates(&obs, spec, gripper, &plan) {
            Ok(c) => c.grasps.into_iter().map(|(_, p)| p).collect(),
            Err(_) => Vec::new(),
        };
        planned.shuffle(&mut rng);
        let n_planner = (per_object * 3).div_ceil(4).min(planned.len());
        let mut poses: Vec<(&'static str, Pose)> = planned
            .iter()
            .take(n_planner)
            .map(|&p| ("planner", p))
            .collect();
        for i in 0..per_object.saturating_sub(n_planner) {
            if planned.is_empty() {
                break;
            }
            let p = graspmatch_physics::perturb(&planned[i % planned.len()], 0.008, 12.0, &mut rng);
            poses.push(("perturbed", p));
        }
        let mass = placed.mass_kg();
        let trial = &physics.trial;
        let index = out_objects.len();
        let tried: Vec<CrossGrasp> = poses
            .par_iter()
            .filter_map(|&(kind, pose)| {
                let r = run_trial(&placed, gripper, &pose, trial);
                let outcome = match r.outcome {
                    graspmatch_physics::Outcome::NotRun(_) => return None,
                    graspmatch_physics::Outcome::Held => "held",
                    graspmatch_physics::Outcome::Missed => "missed",
                    graspmatch_physics::Outcome::Dropped => "dropped",
                };
                Some(CrossGrasp {
                    object: index,
                    kind,
                    pose: PoseOut::from(&pose),
                    rapier: outcome.to_string(),
                    rapier_rise_m: r.object_rise_m,
                    rapier_closed_width_m: r.closed_width_m,
                    between_pads: r.between_pads,
                    grip_force_n: trial.grip_force_n(mass),
                    finger_mass_kg: trial.finger_mass_for(mass),
                })
            })
            .collect();
        if tried.is_empty() {
            progress();
            continue;
        }
        out_grasps.extend(tried);
        out_objects.push(CrossObject {
            name: object.name.clone(),
            family: object.family.clone(),
            mass_kg: mass,
            density_kg_m3: params.density_kg_m3,
            friction: params.friction,
            world_from_object: PoseOut::from(&stable.table_from_object),
            hulls: body
                .hull_points()
                .into_iter()
                .map(|h| h.iter().map(Vec3::to_array).collect())
                .collect(),
        });
        progress();
    }
    let b = gripper.boxes();
    let aabb = |a: graspmatch_core::gripper::Aabb| [a.min, a.max];
    Ok(CrossCheck {
        trial: physics.trial.clone(),
        gripper: CrossGripper {
            fingers: [aabb(b.fingers[0]), aabb(b.fingers[1])],
            palm: aabb(b.palm),
            closing_region: aabb(b.closing_region),
            travel_m: (0.5 * gripper.max_opening_m - 0.0005).max(0.0),
        },
        objects: out_objects,
        grasps: out_grasps,
    })
}
