//! Physics labels for freshly built object datasets: one V-HACD decomposition per object,
//! then every non-colliding grasp tried in rapier, all grasps in parallel.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use anyhow::bail;
use graspmatch_core::Gripper;
use graspmatch_geometry::Mesh;
use graspmatch_geometry::dataset::ObjectDataset;
use graspmatch_physics::{PhysicsLabel, PhysicsObject, PhysicsParams, PlacedObject, label_grasp};
use rayon::prelude::*;

use crate::cli::PhysicsArgs;
use crate::progress;

/// The physics parameters of `args`: the file's, or the defaults, with overrides applied.
pub fn load_params(args: &PhysicsArgs) -> anyhow::Result<PhysicsParams> {
    let mut p = match &args.file {
        Some(path) => crate::params::read_toml(path, "physics parameters")?,
        None => PhysicsParams::default(),
    };
    if let Some(n) = args.trials {
        p.trial.trials = n;
    }
    p.validate().map_err(|e| match &args.file {
        Some(path) => anyhow::anyhow!("{}: {e}", path.display()),
        None => anyhow::anyhow!("{e}"),
    })?;
    Ok(p)
}

/// What labelling cost.
#[derive(Debug, Clone, Copy, Default)]
pub struct PhysicsTimings {
    /// Convex decompositions, summed over threads.
    pub decomposition: Duration,
    /// Trials, summed over threads.
    pub trials: Duration,
    /// Trials simulated (grasps not run count none).
    pub trial_count: u64,
    /// Wall-clock time of the whole labelling.
    pub wall: Duration,
}

/// Labels every grasp of every `(mesh, dataset)` pair, object `o` at density
/// `densities[o]` when given (else the parameters'). Returns, per object, one label per
/// sample in order. `seeds[o]` makes object `o`'s perturbations reproducible: a seed of the
/// object's own (not of its place in the list), so that a build split into shards labels
/// each object as the whole build does.
pub fn label_datasets(
    objects: &[(&Mesh, &ObjectDataset)],
    densities: &[Option<f32>],
    seeds: &[u64],
    gripper: &Gripper,
    params: &PhysicsParams,
    stop: &AtomicBool,
) -> anyhow::Result<(Vec<Vec<PhysicsLabel>>, PhysicsTimings)> {
    let started = Instant::now();
    let built: Vec<(Vec<PlacedObject>, Duration)> = objects
        .par_iter()
        .enumerate()
        .map(|(o, (mesh, d))| {
            let t = Instant::now();
            let mut object_params = params.object.clone();
            if let Some(density) = densities.get(o).copied().flatten().filter(|x| *x > 0.0) {
                object_params.density_kg_m3 = density;
            }
            let object = PhysicsObject::new(mesh, &object_params)?;
            let placed = d
                .stable_poses
                .iter()
                .map(|&pose| object.place(pose))
                .collect::<Result<Vec<_>, _>>()?;
            Ok((placed, t.elapsed()))
        })
        .collect::<Result<_, graspmatch_physics::PhysicsError>>()?;
    let decomposition = built.iter().map(|b| b.1).sum();
    let placed: Vec<Vec<PlacedObject>> = built.into_iter().map(|b| b.0).collect();

    let jobs: Vec<(usize, usize)> = objects
        .iter()
        .enumerate()
        .flat_map(|(o, (_, d))| (0..d.samples.len()).map(move |s| (o, s)))
        .collect();
    let pb = progress::bar(jobs.len() as u64, "physics trials");
    let labels: Vec<(PhysicsLabel, Duration)> = jobs
        .par_iter()
        .map(|&(o, s)| {
            if stop.load(Ordering::Relaxed) {
                return None;
            }
            let d = objects[o].1;
            let sample = &d.samples[s];
            let pi = sample.stable_pose as usize;
            let world_from_gripper = d.stable_poses[pi] * sample.object_from_gripper;
            let grasp_seed = seeds
                .get(o)
                .copied()
                .unwrap_or(0)
                .wrapping_mul(0x9E37_79B9_7F4A_7C15)
                .wrapping_add(s as u64);
            let t = Instant::now();
            let label = label_grasp(
                &placed[o][pi],
                gripper,
                &world_from_gripper,
                &params.trial,
                grasp_seed,
            );
            pb.inc(1);
            Some((label, t.elapsed()))
        })
        .collect::<Option<_>>()
        .unwrap_or_default();
    pb.finish_and_clear();
    if stop.load(Ordering::Relaxed) {
        bail!("interrupted during the physics trials");
    }
    let trials = labels.iter().map(|l| l.1).sum();
    let trial_count = labels.iter().map(|l| l.0.trials as u64).sum();
    let mut it = labels.into_iter().map(|l| l.0);
    let per_object = objects
        .iter()
        .map(|(_, d)| it.by_ref().take(d.samples.len()).collect())
        .collect();
    Ok((
        per_object,
        PhysicsTimings {
            decomposition,
            trials,
            trial_count,
            wall: started.elapsed(),
        },
    ))
}
