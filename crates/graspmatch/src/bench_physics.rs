//! `graspmatch bench physics`: how long a physics trial takes, on one core and on all, and
//! what the time step costs in label accuracy (the default step against one 5 times finer).

use std::sync::atomic::AtomicBool;
use std::time::Instant;

use anyhow::Context;
use graspmatch_core::{GridSpec, Gripper};
use graspmatch_geometry::Mesh;
use graspmatch_geometry::dataset::{DatasetParams, build_object};
use graspmatch_physics::{
    PhysicsObject, PlacedObject, TrialParams, TrialResult, label_grasp, run_trial,
};
use rayon::prelude::*;
use serde::Serialize;

use crate::cli::BenchPhysicsArgs;
use crate::progress;

#[derive(Debug, Serialize)]
struct PhysicsFigures {
    objects: usize,
    grasps: usize,
    trials: usize,
    mean_parts: f64,
    decomposition_ms_per_object: f64,
    ms_per_trial_one_thread: f64,
    trials_per_s_one_thread: f64,
    threads: usize,
    trials_per_s_all_threads: f64,
    reference_timestep_s: f32,
    ms_per_trial_reference: f64,
    speedup_vs_reference: f64,
    nominal_agreement_with_reference: f64,
    held_default_step: usize,
    held_reference_step: usize,
    between_pads_trials: usize,
    ms_per_trial_between_pads: f64,
    agreement_between_pads: f64,
    convex_trials: usize,
    ms_per_trial_convex: f64,
    agreement_convex: f64,
    paper_db_minutes: f64,
}

/// One grasp to try: its object's placement and the gripper pose in the world.
struct Job {
    object: usize,
    pose: usize,
    world_from_gripper: graspmatch_geometry::Pose,
}

/// Runs `bench physics`.
pub fn run(args: BenchPhysicsArgs) -> anyhow::Result<()> {
    let params = crate::physics_labels::load_params(&args.physics)?;
    let meshes: Vec<Mesh> = if args.objects.is_empty() {
        graspmatch_eval::runs::demo::household_shapes()
            .into_iter()
            .map(|(_, m)| m)
            .collect()
    } else {
        crate::build_db::collect_meshes(&args.objects)?
            .iter()
            .map(|f| Mesh::load(f, 1.0))
            .collect::<Result<_, _>>()?
    };
    let gripper = Gripper::pr2();
    let half = (args.grasps / 2).max(1);
    let dataset = DatasetParams {
        good_per_object: half,
        bad_per_object: half,
        colliding_per_object: 0,
        ..DatasetParams::default()
    };
    let stop = AtomicBool::new(false);
    let spec = GridSpec::new(0.12, vec![10]).context("grid spec")?;
    let pb = progress::bar(meshes.len() as u64, "objects");
    let built = meshes
        .par_iter()
        .enumerate()
        .map(|(i, m)| {
            let d = build_object(m, &gripper, &spec, &dataset, i as u64, &stop);
            pb.inc(1);
            d
        })
        .collect::<Result<Vec<_>, _>>()?;
    pb.finish_and_clear();

    let t = Instant::now();
    let objects: Vec<PhysicsObject> = meshes
        .iter()
        .map(|m| PhysicsObject::new(m, &params.object))
        .collect::<Result<_, _>>()?;
    let decomposition_ms = t.elapsed().as_secs_f64() * 1e3 / objects.len().max(1) as f64;
    let placed: Vec<Vec<PlacedObject>> = objects
        .iter()
        .zip(&built)
        .map(|(o, d)| d.stable_poses.iter().map(|&p| o.place(p)).collect())
        .collect::<Result<_, _>>()?;
    let jobs: Vec<Job> = built
        .iter()
        .enumerate()
        .flat_map(|(o, d)| {
            d.samples.iter().map(move |s| Job {
                object: o,
                pose: s.stable_pose as usize,
                world_from_gripper: d.stable_poses[s.stable_pose as usize] * s.object_from_gripper,
            })
        })
        .collect();
    let p = &params.trial;
    let trial = |j: &Job, p: &TrialParams| -> TrialResult {
        run_trial(
            &placed[j.object][j.pose],
            &gripper,
            &j.world_from_gripper,
            p,
        )
    };

    // One thread, the nominal pose of every grasp: the per-trial cost.
    let t = Instant::now();
    let timed: Vec<(TrialResult, f64)> = jobs
        .iter()
        .map(|j| {
            let t = Instant::now();
            let r = trial(j, p);
            (r, t.elapsed().as_secs_f64())
        })
        .collect();
    let one = t.elapsed().as_secs_f64();
    let fast: Vec<TrialResult> = timed.iter().map(|x| x.0).collect();
    let exact: Vec<&(TrialResult, f64)> = timed.iter().filter(|x| x.0.between_pads).collect();
    let convex: Vec<&(TrialResult, f64)> = timed
        .iter()
        .filter(|x| !x.0.between_pads && x.0.steps > 0)
        .collect();
    let mean_ms = |v: &[&(TrialResult, f64)]| {
        1e3 * v.iter().map(|x| x.1).sum::<f64>() / v.len().max(1) as f64
    };
    let simulated = fast.iter().filter(|r| r.steps > 0).count().max(1);

    // The same trials with a 5x finer step: the reference the default step is held to.
    let reference = TrialParams {
        timestep_s: p.timestep_s / 5.0,
        ..p.clone()
    };
    let t = Instant::now();
    let slow: Vec<TrialResult> = jobs.iter().map(|j| trial(j, &reference)).collect();
    let one_ref = t.elapsed().as_secs_f64();
    let agree_where = |exact: bool| {
        let pairs: Vec<_> = fast
            .iter()
            .zip(&slow)
            .filter(|(a, _)| a.steps > 0 && a.between_pads == exact)
            .collect();
        let same = pairs
            .iter()
            .filter(|(a, b)| a.outcome.held() == b.outcome.held())
            .count();
        (same as f64 / pairs.len().max(1) as f64, pairs.len())
    };
    let agree = fast
        .iter()
        .zip(&slow)
        .filter(|(a, b)| a.outcome.held() == b.outcome.held())
        .count() as f64
        / jobs.len().max(1) as f64;
    let held_fast = fast.iter().filter(|r| r.outcome.held()).count();
    let held_slow = slow.iter().filter(|r| r.outcome.held()).count();

    // All threads, full labels (every trial of every grasp).
    let t = Instant::now();
    let labels: Vec<_> = jobs
        .par_iter()
        .enumerate()
        .map(|(i, j)| {
            label_grasp(
                &placed[j.object][j.pose],
                &gripper,
                &j.world_from_gripper,
                p,
                i as u64,
            )
        })
        .collect();
    let all = t.elapsed().as_secs_f64();
    let trials: usize = labels.iter().map(|l| l.trials as usize).sum();
    let per_s_all = trials as f64 / all.max(1e-9);
    let fig = PhysicsFigures {
        objects: objects.len(),
        grasps: jobs.len(),
        trials,
        mean_parts: objects.iter().map(|o| o.parts() as f64).sum::<f64>()
            / objects.len().max(1) as f64,
        decomposition_ms_per_object: decomposition_ms,
        ms_per_trial_one_thread: one * 1e3 / simulated as f64,
        trials_per_s_one_thread: simulated as f64 / one.max(1e-9),
        threads: rayon::current_num_threads(),
        trials_per_s_all_threads: per_s_all,
        reference_timestep_s: reference.timestep_s,
        ms_per_trial_reference: one_ref * 1e3 / simulated as f64,
        speedup_vs_reference: one_ref / one.max(1e-9),
        nominal_agreement_with_reference: agree,
        held_default_step: held_fast,
        held_reference_step: held_slow,
        between_pads_trials: exact.len(),
        ms_per_trial_between_pads: mean_ms(&exact),
        agreement_between_pads: agree_where(true).0,
        convex_trials: convex.len(),
        ms_per_trial_convex: mean_ms(&convex),
        agreement_convex: agree_where(false).0,
        paper_db_minutes: 13_225.0 * p.trials as f64 / per_s_all / 60.0,
    };
    if args.json {
        println!("{}", serde_json::to_string(&fig)?);
        return Ok(());
    }
    println!(
        "physics trials: {} objects ({:.1} convex parts on average, decomposed in {:.0} ms each), {} grasps, {} trials",
        fig.objects, fig.mean_parts, fig.decomposition_ms_per_object, fig.grasps, fig.trials
    );
    println!(
        "one thread      {:>7.1} ms a trial   {:>7.1} trials/s",
        fig.ms_per_trial_one_thread, fig.trials_per_s_one_thread
    );
    println!(
        "{} threads       {:>7} {:>17.1} trials/s",
        fig.threads, "", fig.trials_per_s_all_threads
    );
    println!(
        "reference step  {:>7.1} ms a trial   (dt {:.5} s, {:.1}x slower); held/not held agrees on {:.1}% of grasps",
        fig.ms_per_trial_reference,
        fig.reference_timestep_s,
        fig.speedup_vs_reference,
        100.0 * fig.nominal_agreement_with_reference
    );
    println!(
        "  convex parts  {:>7.1} ms a trial   ({} nominal trials; verdicts agree with the reference on {:.1}%)",
        fig.ms_per_trial_convex,
        fig.convex_trials,
        100.0 * fig.agreement_convex
    );
    println!(
        "  pad hull      {:>7.1} ms a trial   ({} nominal trials; verdicts agree with the reference on {:.1}%)",
        fig.ms_per_trial_between_pads,
        fig.between_pads_trials,
        100.0 * fig.agreement_between_pads
    );
    println!(
        "held: {} nominal grasps at the default step, {} at the reference step",
        fig.held_default_step, fig.held_reference_step
    );
    println!(
        "labelling the paper's 13,225 grasps x {} trials: {:.1} min on {} threads (target: under 20)",
        p.trials, fig.paper_db_minutes, fig.threads
    );
    Ok(())
}
