//! The planning benchmark: `plan` with its default settings on simulated single-view scenes
//! of objects the database does not hold, alone and in clutter; the returned grasps are
//! executed in the project's physics trial on the true meshes.
//!
//! A scene is one object resting in its most probable pose (or one drawn by probability,
//! [`Resting`]), or 3-6 of them at random
//! positions and headings within a 15 cm radius (near or touching), seen once by a noisy
//! camera (a random azimuth, 30-60° elevation, 0.55-0.8 m away). Each of the first `top`
//! grasps returned is checked against the true meshes of every object (a grasp whose open
//! gripper touches any of them fails) and, if free, tried in physics on the object it
//! holds (the one most of whose surface samples lie in its closing region); in clutter the
//! trial runs with that object alone on the table, so a neighbour pushed by the fingers is
//! not modelled beyond the collision check. A grasp holds when its nominal trial holds;
//! the share of its perturbed trials that held is reported beside.

use std::time::Instant;

use glam::{Quat, Vec3};
use graspmatch_core::{Gripper, MatchConfig, Matcher};
use graspmatch_db::Database;
use graspmatch_geometry::{Mesh, Pose};
use graspmatch_physics::{PhysicsObject, PhysicsParams, PlacedObject, label_grasp};
use graspmatch_plan::{PlanError, PlanParams, plan};
use graspmatch_sensor::simulate::{NoiseModel, SimScene};
use graspmatch_sensor::{Intrinsics, Observations, View, look_at};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::experiments::{ExperimentError, object_ranges};
use crate::generalisation::TestObject;

/// Parameters of the planning benchmark.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanBenchParams {
    /// Single-object scenes (views) per test object.
    pub views: usize,
    /// Clutter scenes.
    pub clutter_scenes: usize,
    /// Fewest and most objects in a clutter scene.
    pub clutter_objects: [usize; 2],
    /// Grasps executed per scene, best first.
    pub top: usize,
    /// Sensor noise.
    pub noise: NoiseModel,
    /// Seed of the scenes and trials.
    pub seed: u64,
    /// Antipodal grasps of the true mesh tried in physics, at most, to tell whether a
    /// single object can be held at all in its resting pose (0: not asked).
    #[serde(default = "default_holdable_tries")]
    pub holdable_tries: usize,
    /// A folder to write each scene into (`scene-NNN/`: the depth image, its intrinsics and
    /// camera pose as `graspmatch scan` writes them, the true meshes placed in the world
    /// frame as `object-K.stl`, and `result.json`, the scene's [`SceneResult`]), so that a
    /// miss can be replayed with `graspmatch plan --depth` and looked at. Not part of the
    /// report.
    #[serde(skip)]
    pub save_scenes: Option<std::path::PathBuf>,
    /// How each object rests on the table.
    #[serde(default)]
    pub resting: Resting,
}

/// Which of an object's stable poses ([`TestObject::resting_poses`]: the three most probable of at
/// least 5 % each) a scene puts it in.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Resting {
    /// Always the most probable: the same pose in every scene of an object (a shallow bowl
    /// upside down, 57-72 % of drops).
    #[default]
    MostProbable,
    /// One drawn by probability for each scene: an object is seen in the poses it lands in
    /// (a bowl upright in 28-42 % of its scenes).
    Drawn,
}

fn default_holdable_tries() -> usize {
    48
}

impl Default for PlanBenchParams {
    fn default() -> Self {
        Self {
            views: 1,
            clutter_scenes: 10,
            clutter_objects: [3, 6],
            top: 5,
            noise: NoiseModel::kinect(),
            seed: 1,
            holdable_tries: default_holdable_tries(),
            save_scenes: None,
            resting: Resting::default(),
        }
    }
}

/// One executed grasp.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ExecutedGrasp {
    /// Its rank (0 = the first returned).
    pub rank: usize,
    /// The score `plan` ranked it by.
    pub score: f64,
    /// The object it holds (index into the scene's objects), if any.
    pub object: Option<usize>,
    /// Its open gripper touches a true mesh or the table.
    pub collides: bool,
    /// The nominal trial held.
    pub held: bool,
    /// The share of its trials (nominal and perturbed) that held.
    pub held_share: f32,
    /// `world_from_gripper`: position and `[x, y, z, w]`.
    pub pose: ([f32; 3], [f32; 4]),
}

/// One scene of the benchmark.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SceneResult {
    /// Its objects' names.
    pub objects: Vec<String>,
    /// Its objects' families (a single object's, or `clutter`).
    pub family: String,
    /// More than one object.
    pub clutter: bool,
    /// Every object fits the gripper's opening across its narrowest horizontal width (its
    /// footprint's; closing across its height would put a finger under it, in the table).
    pub fits: bool,
    /// Why `plan` returned nothing, if it did not.
    pub refusal: Option<String>,
    /// Candidates scored.
    pub scored: usize,
    /// For a single object: whether a grasp is known that holds it, one of the planner's
    /// executed ones or one of up to `holdable_tries` antipodal grasps of its true mesh free
    /// of it and of the table, in the nominal trial (`None`: not asked, or clutter). What
    /// tells an object the gripper cannot hold (as far as these grasps show) from a
    /// planner's miss.
    #[serde(default)]
    pub holdable: Option<bool>,
    /// The grasps executed, best first.
    pub grasps: Vec<ExecutedGrasp>,
    /// Wall time of `plan`, seconds.
    pub seconds: f64,
}

impl SceneResult {
    /// Whether one of the first `k` grasps held.
    pub fn success_within(&self, k: usize) -> bool {
        self.grasps.iter().take(k).any(|g| g.held)
    }
}

/// The benchmark's result.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PlanOutcome {
    /// Every scene.
    pub scenes: Vec<SceneResult>,
    /// The matching parameters.
    pub config: MatchConfig,
    /// The planning parameters.
    pub plan: PlanParams,
    /// The benchmark's parameters.
    pub params: PlanBenchParams,
}

/// A random view of `target`: azimuth anywhere, elevation 30-60°, 0.55-0.8 m away.
pub fn random_camera(target: Vec3, rng: &mut ChaCha8Rng) -> Pose {
    let az = rng.random::<f32>() * std::f32::consts::TAU;
    let el = (30.0 + 30.0 * rng.random::<f32>()).to_radians();
    let dist = 0.55 + 0.25 * rng.random::<f32>();
    let eye = target + dist * Vec3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin());
    look_at(eye, target)
}

/// A test object placed on the table: its mesh in the world, its physics body, surface
/// samples to tell which object a grasp holds.
struct Placed {
    name: String,
    mesh: Mesh,
    physical: PlacedObject,
    samples: Vec<Vec3>,
    /// Its footprint's narrowest width (across the table, in any direction), metres.
    narrowest_m: f32,
}

fn place(
    object: &TestObject,
    physics: &PhysicsParams,
    heading: f32,
    offset: Vec3,
    resting: Resting,
    seed: u64,
) -> Result<Option<Placed>, ExperimentError> {
    let poses = object.resting_poses()?;
    let stable = match resting {
        Resting::MostProbable => poses.first().copied(),
        Resting::Drawn => {
            let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5E57);
            let total: f32 = poses.iter().map(|p| p.probability).sum();
            let mut u = rng.random::<f32>() * total;
            poses
                .iter()
                .find(|p| {
                    u -= p.probability;
                    u < 0.0
                })
                .or(poses.last())
                .copied()
        }
    };
    let Some(stable) = stable else {
        return Ok(None);
    };
    let rested = object
        .mesh
        .transformed(|v| stable.table_from_object.transform_point(v));
    let (lo, hi) = rested.bounds();
    let footprint: Vec<glam::Vec2> = rested.vertices.iter().map(|v| v.truncate()).collect();
    let narrowest_m = graspmatch_plan::hull::min_width(&footprint).unwrap_or(0.0);
    // Centred over `offset`, turned by `heading` about the vertical.
    let centre = Vec3::new(0.5 * (lo.x + hi.x), 0.5 * (lo.y + hi.y), 0.0);
    let world_from_object = Pose::from_parts(offset, Quat::from_rotation_z(heading))
        * Pose::from_translation(-centre)
        * stable.table_from_object;
    let mesh = object
        .mesh
        .transformed(|v| world_from_object.transform_point(v));
    let object_params = object.body_params(&physics.object);
    let physical = PhysicsObject::new(&object.mesh, &object_params)
        .and_then(|p| p.place(world_from_object))
        .map_err(|e| ExperimentError::Other(format!("{}: {e}", object.name)))?;
    let table = mesh.area_table();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let samples = (0..1500)
        .map(|_| mesh.sample_surface(&table, &mut rng).0)
        .collect();
    Ok(Some(Placed {
        name: object.name.clone(),
        mesh,
        physical,
        samples,
        narrowest_m,
    }))
}

/// Whether `placed` (alone on the table of `sim`) can be held: antipodal grasps of its
/// true mesh (in the trial's friction cone), free of it and the table, are tried in
/// physics, four at a time, until one holds in its nominal trial or `tries` have failed.
/// Draws that find no antipodal pair or a colliding gripper are not counted; 50 draws per
/// try at most.
fn holdable(
    placed: &Placed,
    sim: &SimScene,
    gripper: &Gripper,
    physics: &PhysicsParams,
    tries: usize,
    seed: u64,
) -> bool {
    use graspmatch_geometry::sampling::{SamplingParams, antipodal};
    let areas = placed.mesh.area_table();
    // In the trial's friction cone: the metric's narrower one finds no pair on a ball a
    // little wider than the opening, which the trial holds by its cap.
    let sampling = SamplingParams {
        free_approach_share: 1.0,
        friction: physics
            .pad_contact_friction()
            .max(SamplingParams::default().friction),
        ..SamplingParams::default()
    };
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x401D);
    let mut poses = Vec::with_capacity(tries);
    for _ in 0..50 * tries {
        if poses.len() >= tries {
            break;
        }
        if let Some(pose) = antipodal(
            &placed.mesh,
            &areas,
            sim.scene(),
            gripper,
            &sampling,
            &mut rng,
        ) && !sim.scene().gripper_collides(gripper, &pose)
        {
            poses.push(pose);
        }
    }
    let trial = graspmatch_physics::TrialParams {
        trials: 1,
        ..physics.trial.clone()
    };
    poses.chunks(4).enumerate().any(|(c, batch)| {
        batch.par_iter().enumerate().any(|(i, pose)| {
            let label = label_grasp(
                &placed.physical,
                gripper,
                pose,
                &trial,
                seed.wrapping_mul(37).wrapping_add((4 * c + i) as u64),
            );
            label.results.first().is_some_and(|r| r.outcome.held())
        })
    })
}

/// The object whose surface samples fill the closing region of `pose` most, if any does.
fn held_object(placed: &[Placed], gripper: &Gripper, pose: &Pose) -> Option<usize> {
    let region = gripper.boxes().closing_region;
    let grow = 0.005;
    placed
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let n = p
                .samples
                .iter()
                .filter(|&&s| {
                    let q = pose.inverse_transform_point(s);
                    (0..3).all(|a| q[a] >= region.min[a] - grow && q[a] <= region.max[a] + grow)
                })
                .count();
            (i, n)
        })
        .filter(|&(_, n)| n > 0)
        .max_by_key(|&(i, n)| (n, std::cmp::Reverse(i)))
        .map(|(i, _)| i)
}

/// Runs the benchmark: single-object scenes of each of `objects`, then clutter scenes of
/// random draws from them; `plan` with `plan_params` against `db` (labels `labels`,
/// matching `config`); `progress` is called after each scene.
#[allow(clippy::too_many_arguments)]
pub fn plan_benchmark(
    db: &Database,
    labels: graspmatch_db::LabelSet,
    config: &MatchConfig,
    objects: &[TestObject],
    physics: &PhysicsParams,
    plan_params: &PlanParams,
    params: &PlanBenchParams,
    progress: &(dyn Fn() + Sync),
) -> Result<PlanOutcome, ExperimentError> {
    if objects.is_empty() {
        return Err(ExperimentError::Other("no test objects".into()));
    }
    let view = db.view_for(labels)?;
    let ranges = object_ranges(db)?;
    let gripper: Gripper = db.metadata().gripper.clone();
    let matcher = Matcher::new(view.clone(), config.clone(), &gripper)?;
    // A scene of objects the database holds (`db calibrate`'s plans of its calibration
    // objects) is planned against the database without them, built once per such set.
    let mut without: Option<(Vec<usize>, graspmatch_core::GridDatabase)> = None;
    let mut layouts: Vec<Vec<(usize, f32, Vec3)>> = Vec::new();
    for (o, _) in objects.iter().enumerate() {
        for _ in 0..params.views.max(1) {
            layouts.push(vec![(o, 0.0, Vec3::ZERO)]);
        }
    }
    let mut rng = ChaCha8Rng::seed_from_u64(params.seed ^ 0xC1u64 << 40);
    let [fewest, most] = params.clutter_objects;
    let (fewest, most) = (fewest.max(2), most.max(fewest.max(2)));
    for _ in 0..params.clutter_scenes {
        let k = rng.random_range(fewest..=most).min(objects.len());
        let mut layout: Vec<(usize, f32, Vec3)> = Vec::new();
        let mut circles: Vec<(Vec3, f32)> = Vec::new();
        let mut tries = 0;
        while layout.len() < k && tries < 400 {
            tries += 1;
            let o = rng.random_range(0..objects.len());
            if layout.iter().any(|l| l.0 == o) {
                continue;
            }
            let (lo, hi) = objects[o].mesh.bounds();
            let r = 0.5 * Vec3::new(hi.x - lo.x, hi.y - lo.y, hi.z - lo.z).max_element();
            let a = rng.random::<f32>() * std::f32::consts::TAU;
            let d = 0.15 * rng.random::<f32>().sqrt();
            let at = Vec3::new(d * a.cos(), d * a.sin(), 0.0);
            // Near or touching, never overlapping (by bounding circles).
            if circles.iter().all(|&(c, rc)| c.distance(at) >= rc + r) {
                circles.push((at, r));
                layout.push((o, rng.random::<f32>() * std::f32::consts::TAU, at));
            }
        }
        if layout.len() >= 2 {
            layouts.push(layout);
        }
    }
    let mut scenes = Vec::with_capacity(layouts.len());
    for (s, layout) in layouts.iter().enumerate() {
        let scene_seed = params.seed ^ ((s as u64) << 20);
        let mut placed = Vec::new();
        for &(o, heading, at) in layout {
            let seed = scene_seed ^ o as u64;
            if let Some(p) = place(&objects[o], physics, heading, at, params.resting, seed)? {
                placed.push(p);
            }
        }
        if placed.is_empty() {
            continue;
        }
        let meshes: Vec<Mesh> = placed.iter().map(|p| p.mesh.clone()).collect();
        let sim = SimScene::new(&meshes, Some(0.0))?;
        let (lo, hi) = meshes
            .iter()
            .map(Mesh::bounds)
            .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(a, b), (l, h)| {
                (a.min(l), b.max(h))
            });
        let target = 0.5 * (lo + hi);
        let mut rng = ChaCha8Rng::seed_from_u64(scene_seed);
        let camera = random_camera(target, &mut rng);
        let image = sim.render(&Intrinsics::vga(), &camera, &params.noise, rng.random());
        let saved = match &params.save_scenes {
            Some(dir) => Some(save_scene(
                &dir.join(format!("scene-{s:03}")),
                &image,
                &camera,
                &meshes,
            )?),
            None => None,
        };
        let obs = Observations::new(vec![View::Depth {
            image,
            world_from_camera: camera,
        }])?;
        let clutter = placed.len() > 1;
        let family = if clutter {
            "clutter".to_string()
        } else {
            objects[layout[0].0].family.clone()
        };
        let fits = placed
            .iter()
            .all(|p| p.narrowest_m <= gripper.max_opening_m - 0.004);
        let mut held_out: Vec<usize> = layout
            .iter()
            .filter_map(|&(o, _, _)| objects[o].held_out)
            .collect();
        held_out.sort_unstable();
        held_out.dedup();
        let own_matcher;
        let matcher = if held_out.is_empty() {
            &matcher
        } else {
            let grids = match &mut without {
                Some((k, g)) if *k == held_out => &*g,
                slot => {
                    let others: Vec<usize> = (0..ranges.len())
                        .filter(|o| held_out.binary_search(o).is_err())
                        .collect();
                    let g = crate::generalisation::sub_database(&view, &ranges, &others)?;
                    &slot.insert((held_out, g)).1
                }
            };
            own_matcher = Matcher::new(grids.view(), config.clone(), &gripper)?;
            &own_matcher
        };
        let t = Instant::now();
        let result = plan(
            &obs,
            matcher,
            &gripper,
            &PlanParams {
                top_k: params.top.max(1),
                seed: scene_seed,
                ..plan_params.clone()
            },
        );
        let seconds = t.elapsed().as_secs_f64();
        let (planned, refusal, scored) = match result {
            Ok(p) => {
                let scored = p.scored;
                (p.grasps, None, scored)
            }
            Err(e @ (PlanError::NoGrasp(_) | PlanError::Nothing(_))) => {
                (Vec::new(), Some(e.to_string()), 0)
            }
            Err(PlanError::Core(e)) => return Err(e.into()),
        };
        let grasps: Vec<ExecutedGrasp> = planned
            .par_iter()
            .enumerate()
            .map(|(rank, g)| {
                let collides = sim.scene().gripper_collides(&gripper, &g.pose);
                let object = held_object(&placed, &gripper, &g.pose);
                let (held, held_share) = match (collides, object) {
                    (false, Some(o)) => {
                        let label = label_grasp(
                            &placed[o].physical,
                            &gripper,
                            &g.pose,
                            &physics.trial,
                            scene_seed.wrapping_mul(31).wrapping_add(rank as u64),
                        );
                        let nominal = label.results.first().is_some_and(|r| r.outcome.held());
                        (nominal, label.success())
                    }
                    _ => (false, 0.0),
                };
                ExecutedGrasp {
                    rank,
                    score: g.score,
                    object,
                    collides,
                    held,
                    held_share,
                    pose: (g.pose.translation.to_array(), g.pose.rotation.to_array()),
                }
            })
            .collect();
        // Held by one of the planner's own grasps, or else by one of the antipodal ones.
        let holdable = (!clutter && params.holdable_tries > 0).then(|| {
            grasps.iter().any(|g| g.held)
                || holdable(
                    &placed[0],
                    &sim,
                    &gripper,
                    physics,
                    params.holdable_tries,
                    scene_seed,
                )
        });
        let result = SceneResult {
            objects: placed.iter().map(|p| p.name.clone()).collect(),
            family,
            clutter,
            fits,
            refusal,
            scored,
            holdable,
            grasps,
            seconds,
        };
        if let Some(dir) = saved {
            let path = dir.join("result.json");
            graspmatch_sensor::io::write_json(&path, &result)?;
        }
        scenes.push(result);
        progress();
    }
    Ok(PlanOutcome {
        scenes,
        config: config.clone(),
        plan: plan_params.clone(),
        params: params.clone(),
    })
}

/// Writes one scene's view and true meshes into `dir` (see [`PlanBenchParams::save_scenes`]);
/// returns `dir`.
fn save_scene(
    dir: &std::path::Path,
    image: &graspmatch_sensor::DepthImage,
    camera: &Pose,
    meshes: &[Mesh],
) -> Result<std::path::PathBuf, ExperimentError> {
    use graspmatch_sensor::io::{write_depth_png, write_json};
    std::fs::create_dir_all(dir).map_err(|source| ExperimentError::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    write_depth_png(&dir.join("depth.png"), image)?;
    write_json(&dir.join("intrinsics.json"), &image.intrinsics)?;
    write_json(
        &dir.join("camera_pose.json"),
        &graspmatch_sensor::PoseJson::from_pose(camera),
    )?;
    for (k, mesh) in meshes.iter().enumerate() {
        mesh.write_stl(&dir.join(format!("object-{k}.stl")))?;
    }
    Ok(dir.to_path_buf())
}

/// The figures of a group of scenes.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct PlanSummary {
    /// The group's name.
    pub name: String,
    /// Scenes.
    pub scenes: usize,
    /// Share of scenes whose first grasp held.
    pub top1: f64,
    /// Its 95 % Wilson interval ([`crate::metrics::wilson_interval`]; `[0, 1]` without
    /// scenes).
    pub top1_interval: [f64; 2],
    /// Share of scenes in which one of the first five held.
    pub top5: f64,
    /// The first grasp's share of its trials that held (the nominal pose and the perturbed
    /// ones: a robot's pose error), averaged over the scenes (0 for a scene without a
    /// grasp): what `top1` is worth when the arm does not reach the pose exactly.
    pub top1_trials: f64,
    /// Share of scenes without a grasp.
    pub empty: f64,
    /// Scenes without a grasp whose objects all fit the gripper.
    pub empty_fitting: usize,
    /// Returned grasps (of those executed) whose open gripper touches a true mesh.
    pub colliding: usize,
    /// Grasps executed.
    pub executed: usize,
    /// Mean wall time of `plan`, seconds.
    pub mean_seconds: f64,
    /// Scenes whose object can be held ([`SceneResult::holdable`]), of those asked.
    pub holdable: usize,
    /// Share of the holdable scenes whose first grasp held.
    pub top1_holdable: f64,
    /// Its 95 % Wilson interval (`[0, 1]` without holdable scenes).
    pub top1_holdable_interval: [f64; 2],
    /// Scenes asked whose object cannot be held, and of them those `plan` returned no
    /// grasp for (the right answer).
    pub unholdable: [usize; 2],
}

/// The figures of `scenes` under `name`.
pub fn summarise_plans(name: &str, scenes: &[&SceneResult]) -> PlanSummary {
    let n = scenes.len().max(1) as f64;
    let share =
        |f: &dyn Fn(&SceneResult) -> bool| scenes.iter().filter(|s| f(s)).count() as f64 / n;
    let holdable: Vec<&&SceneResult> = scenes.iter().filter(|s| s.holdable == Some(true)).collect();
    let unholdable: Vec<&&SceneResult> = scenes
        .iter()
        .filter(|s| s.holdable == Some(false))
        .collect();
    let interval = |k: usize, n: usize| {
        crate::metrics::wilson_interval(k, n).map_or([0.0, 1.0], |(lo, hi)| [lo, hi])
    };
    let first_held = scenes.iter().filter(|s| s.success_within(1)).count();
    let holdable_first_held = holdable.iter().filter(|s| s.success_within(1)).count();
    PlanSummary {
        name: name.to_string(),
        scenes: scenes.len(),
        top1: share(&|s| s.success_within(1)),
        top1_interval: interval(first_held, scenes.len()),
        top5: share(&|s| s.success_within(5)),
        // Folded from +0: the sum of no floats is −0, which the report would print.
        top1_trials: scenes
            .iter()
            .filter_map(|s| s.grasps.first())
            .map(|g| f64::from(g.held_share))
            .fold(0.0, |a, b| a + b)
            / n,
        empty: share(&|s| s.grasps.is_empty()),
        empty_fitting: scenes
            .iter()
            .filter(|s| s.grasps.is_empty() && s.fits)
            .count(),
        colliding: scenes
            .iter()
            .flat_map(|s| &s.grasps)
            .filter(|g| g.collides)
            .count(),
        executed: scenes.iter().map(|s| s.grasps.len()).sum(),
        mean_seconds: scenes.iter().map(|s| s.seconds).sum::<f64>() / n,
        holdable: holdable.len(),
        top1_holdable: holdable_first_held as f64 / holdable.len().max(1) as f64,
        top1_holdable_interval: interval(holdable_first_held, holdable.len()),
        unholdable: [
            unholdable.len(),
            unholdable.iter().filter(|s| s.grasps.is_empty()).count(),
        ],
    }
}

/// The first grasps of single-object scenes by the score `plan` gave them: what a
/// caller can read into that score. One band of scores and the first grasps in it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FirstGraspBand {
    /// Scores in `[lo, hi)` (the last band includes its upper end).
    pub lo: f64,
    /// Upper end.
    pub hi: f64,
    /// First grasps in the band.
    pub count: usize,
    /// Their mean score.
    pub mean_score: f64,
    /// Share of them whose nominal trial held.
    pub held: f64,
    /// Their mean share of trials held (nominal and perturbed).
    pub trials_held: f64,
}

/// The bands [`first_grasp_bands`] reports, as score limits: finer at the top, where most
/// first grasps are (a plan's first grasp is the best of hundreds).
pub const FIRST_GRASP_BANDS: [f64; 6] = [0.0, 0.5, 0.7, 0.8, 0.9, 1.0];

/// The first grasps of `scenes` (scenes without one are left out) in the
/// [`FIRST_GRASP_BANDS`]; empty bands too.
pub fn first_grasp_bands(scenes: &[&SceneResult]) -> Vec<FirstGraspBand> {
    let last = FIRST_GRASP_BANDS.len() - 2;
    FIRST_GRASP_BANDS
        .windows(2)
        .enumerate()
        .map(|(b, w)| {
            let (lo, hi) = (w[0], w[1]);
            let firsts: Vec<&ExecutedGrasp> = scenes
                .iter()
                .filter_map(|s| s.grasps.first())
                .filter(|g| g.score >= lo && (g.score < hi || (b == last && g.score <= hi)))
                .collect();
            let n = firsts.len().max(1) as f64;
            FirstGraspBand {
                lo,
                hi,
                count: firsts.len(),
                mean_score: firsts.iter().map(|g| g.score).sum::<f64>() / n,
                held: firsts.iter().filter(|g| g.held).count() as f64 / n,
                trials_held: firsts.iter().map(|g| f64::from(g.held_share)).sum::<f64>() / n,
            }
        })
        .collect()
}

/// The Markdown table of `bands` (its non-empty ones) with its heading; empty when every
/// band is.
pub fn first_grasp_table(bands: &[FirstGraspBand]) -> String {
    let mut md = String::new();
    if bands.iter().all(|b| b.count == 0) {
        return md;
    }
    // The score is the ranking's (for a calibrated database, the screen's probability), and
    // the first grasp is the best of many: selection makes it optimistic.
    md.push_str(
        "\nSingle objects' first grasps by their score:\n\n\
         | score | first grasps | mean score | nominal trial held | trials held |\n\
         |---|---|---|---|---|\n",
    );
    for b in bands.iter().filter(|b| b.count > 0) {
        md.push_str(&format!(
            "| {:.1}-{:.1} | {} | {:.3} | {:.3} | {:.3} |\n",
            b.lo, b.hi, b.count, b.mean_score, b.held, b.trials_held
        ));
    }
    md
}

/// Summaries: single objects, clutter, all, the single objects that fit the opening and
/// those that do not ([`SceneResult::fits`]), then each family of single objects.
pub fn plan_summaries(outcome: &PlanOutcome) -> Vec<PlanSummary> {
    let all: Vec<&SceneResult> = outcome.scenes.iter().collect();
    let single: Vec<&SceneResult> = all.iter().copied().filter(|s| !s.clutter).collect();
    let clutter: Vec<&SceneResult> = all.iter().copied().filter(|s| s.clutter).collect();
    // The planner's misses are of two kinds: an object it can close around, and one of
    // which only a part (a rim, a cap, an edge) fits between the fingers; the split tells
    // them apart.
    let (fits, wide): (Vec<&SceneResult>, Vec<&SceneResult>) =
        single.iter().copied().partition(|s| s.fits);
    let mut out = vec![
        summarise_plans("single objects", &single),
        summarise_plans("clutter", &clutter),
        summarise_plans("all", &all),
        summarise_plans("single, fitting the opening", &fits),
        summarise_plans("single, wider than the opening", &wide),
    ];
    let mut families: Vec<&str> = single.iter().map(|s| s.family.as_str()).collect();
    families.sort_unstable();
    families.dedup();
    for f in families {
        let group: Vec<&SceneResult> = single.iter().copied().filter(|s| s.family == f).collect();
        out.push(summarise_plans(f, &group));
    }
    out
}

/// The benchmark's Markdown summary.
pub fn plan_markdown(outcome: &PlanOutcome) -> String {
    let mut md = String::from(
        "# Planning: new objects, one noisy view, the first grasps executed in physics\n\n",
    );
    md.push_str(&format!(
        "`plan` with the default settings ({} candidates, ranked by {:?}); {} grasps \
         executed per scene; each object resting in {}.\n\n",
        outcome.plan.candidates,
        outcome.plan.score,
        outcome.params.top,
        match outcome.params.resting {
            Resting::MostProbable => "its most probable stable pose",
            Resting::Drawn => "a stable pose drawn by probability for each scene",
        }
    ));
    md.push_str(
        "| scenes | n | top-1 held | first grasp's trials held | top-5 held | no grasp | no grasp, fits | colliding | s per scene | holdable | top-1 held, holdable | unholdable: refused |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for s in plan_summaries(outcome) {
        if s.scenes == 0 {
            continue;
        }
        md.push_str(&format!(
            "| {} | {} | {:.3} | {:.3} | {:.3} | {:.3} | {} | {}/{} | {:.2} | {} | {} | {} |\n",
            s.name,
            s.scenes,
            s.top1,
            s.top1_trials,
            s.top5,
            s.empty,
            s.empty_fitting,
            s.colliding,
            s.executed,
            s.mean_seconds,
            s.holdable,
            if s.holdable > 0 {
                format!("{:.3}", s.top1_holdable)
            } else {
                "-".into()
            },
            if s.unholdable[0] > 0 {
                format!("{}/{}", s.unholdable[1], s.unholdable[0])
            } else {
                "-".into()
            },
        ));
    }
    // What the shares are worth: one scene of 65 is 0.015, and runs that differ by one or
    // two scenes cannot be told apart.
    let intervals: Vec<String> = plan_summaries(outcome)
        .iter()
        .take(5)
        .filter(|s| s.scenes > 0)
        .map(|s| {
            let [lo, hi] = s.top1_interval;
            let mut t = format!("{} {lo:.3}-{hi:.3}", s.name);
            if s.holdable > 0 {
                let [lo, hi] = s.top1_holdable_interval;
                t.push_str(&format!(" (of the holdable {lo:.3}-{hi:.3})"));
            }
            t
        })
        .collect();
    md.push_str(&format!(
        "\n95 % intervals of top-1 held (Wilson): {}.\n",
        intervals.join("; ")
    ));
    let single: Vec<&SceneResult> = outcome.scenes.iter().filter(|s| !s.clutter).collect();
    md.push_str(&first_grasp_table(&first_grasp_bands(&single)));
    let refused: Vec<&SceneResult> = outcome
        .scenes
        .iter()
        .filter(|s| s.refusal.is_some())
        .collect();
    md.push_str(&format!(
        "\n*Holdable*: a single object one of whose executed grasps held, or one of up to {} \
         antipodal grasps of its true mesh (free of it and the table) in the nominal trial; \
         *unholdable: refused*: of the others, those `plan` returned no grasp for.\n",
        outcome.params.holdable_tries
    ));
    let unholdable: Vec<&SceneResult> = outcome
        .scenes
        .iter()
        .filter(|s| s.holdable == Some(false))
        .collect();
    if !unholdable.is_empty() {
        md.push_str("\nObjects no known grasp held:\n\n");
        for s in unholdable {
            md.push_str(&format!(
                "- {} ({}): {}\n",
                s.objects.join(", "),
                s.family,
                if s.grasps.is_empty() {
                    "refused"
                } else {
                    "grasps returned"
                }
            ));
        }
    }
    if !refused.is_empty() {
        md.push_str("\nScenes without a grasp:\n\n");
        for s in refused {
            md.push_str(&format!(
                "- {}: {}\n",
                s.objects.join(", "),
                s.refusal.as_deref().unwrap_or("")
            ));
        }
    }
    md
}

/// Writes `plan.json`, `plan.md` and `plan-topk.{png,svg}` (share of scenes with a held
/// grasp within the first k) into `dir`; returns the Markdown.
pub fn write_plan_report(
    dir: &std::path::Path,
    outcome: &PlanOutcome,
) -> Result<String, ExperimentError> {
    let io = |e: std::io::Error| ExperimentError::Other(format!("{}: {e}", dir.display()));
    std::fs::create_dir_all(dir).map_err(io)?;
    let md = plan_markdown(outcome);
    let mut series = Vec::new();
    for (name, clutter) in [("single objects", false), ("clutter", true)] {
        let group: Vec<&SceneResult> = outcome
            .scenes
            .iter()
            .filter(|s| s.clutter == clutter)
            .collect();
        if group.is_empty() {
            continue;
        }
        let pts = (1..=outcome.params.top.max(1))
            .map(|k| {
                let held = group.iter().filter(|s| s.success_within(k)).count();
                (k as f64, held as f64 / group.len() as f64)
            })
            .collect();
        series.push((name.to_string(), pts));
    }
    crate::plots::write_lines(
        &dir.join("plan-topk"),
        "Planning: share of scenes with a held grasp among the first k",
        "k (grasps executed, best first)",
        "share of scenes",
        false,
        &series,
    )
    .map_err(|e| ExperimentError::Other(e.to_string()))?;
    let json =
        serde_json::to_vec_pretty(outcome).map_err(|e| ExperimentError::Other(e.to_string()))?;
    graspmatch_geometry::atomic::write_atomic(&dir.join("plan.json"), &json).map_err(io)?;
    graspmatch_geometry::atomic::write_atomic(&dir.join("plan.md"), md.as_bytes()).map_err(io)?;
    Ok(md)
}

#[cfg(test)]
mod tests {
    use super::*;
    use graspmatch_geometry::generate::{Family, generate};

    /// An executed grasp of the scene's object, not touching it.
    fn grasp(rank: usize, score: f64, held: bool, held_share: f32) -> ExecutedGrasp {
        ExecutedGrasp {
            rank,
            score,
            object: Some(0),
            collides: false,
            held,
            held_share,
            pose: ([0.0; 3], [0.0, 0.0, 0.0, 1.0]),
        }
    }

    /// A single-object scene that fits and can be held, with `grasps`.
    fn scene(grasps: Vec<ExecutedGrasp>) -> SceneResult {
        SceneResult {
            objects: vec!["a.stl".into()],
            family: "box".into(),
            clutter: false,
            fits: true,
            refusal: None,
            scored: 1,
            holdable: Some(true),
            grasps,
            seconds: 0.1,
        }
    }

    #[test]
    fn a_summary_averages_the_first_grasps_trials_over_every_scene() {
        let grasp = |rank, held, held_share| grasp(rank, 0.5, held, held_share);
        let scenes = [
            // Held at the nominal pose, in one of three trials.
            scene(vec![grasp(0, true, 1.0 / 3.0), grasp(1, true, 1.0)]),
            scene(vec![grasp(0, false, 0.0), grasp(1, true, 1.0)]),
            scene(vec![grasp(0, true, 1.0)]),
            scene(Vec::new()),
        ];
        let refs: Vec<&SceneResult> = scenes.iter().collect();
        let s = summarise_plans("all", &refs);
        assert!((s.top1 - 0.5).abs() < 1e-12);
        assert!((s.top5 - 0.75).abs() < 1e-12);
        // Only the first grasps, and the empty scene counts as 0.
        assert!((s.top1_trials - (1.0 / 3.0 + 1.0) / 4.0).abs() < 1e-6);
        // Scenes without a grasp only: a share of +0, not −0.
        let empty = [scene(Vec::new())];
        let refs: Vec<&SceneResult> = empty.iter().collect();
        let s = summarise_plans("empty", &refs);
        assert!(s.top1_trials == 0.0 && s.top1_trials.is_sign_positive());
    }

    #[test]
    fn the_summaries_split_single_objects_by_whether_they_fit() {
        let wide = |grasps| SceneResult {
            fits: false,
            ..scene(grasps)
        };
        let clutter = SceneResult {
            clutter: true,
            fits: false,
            ..scene(vec![grasp(0, 0.9, true, 1.0)])
        };
        let outcome = PlanOutcome {
            scenes: vec![
                scene(vec![grasp(0, 0.9, true, 1.0)]),
                scene(vec![grasp(0, 0.9, false, 0.0)]),
                wide(vec![grasp(0, 0.4, false, 0.0)]),
                wide(Vec::new()),
                wide(vec![grasp(0, 0.6, true, 1.0)]),
                clutter,
            ],
            config: MatchConfig::default(),
            plan: PlanParams::default(),
            params: PlanBenchParams::default(),
        };
        let s = plan_summaries(&outcome);
        let by = |name: &str| {
            s.iter()
                .find(|x| x.name == name)
                .unwrap_or_else(|| panic!("no row {name}"))
        };
        let (fit, wider) = (
            by("single, fitting the opening"),
            by("single, wider than the opening"),
        );
        // Clutter counts in neither.
        assert_eq!((fit.scenes, wider.scenes), (2, 3));
        assert!((fit.top1 - 0.5).abs() < 1e-12);
        assert!((wider.top1 - 1.0 / 3.0).abs() < 1e-12);
        assert_eq!(by("single objects").scenes, 5);
        let md = plan_markdown(&outcome);
        assert!(
            md.contains("| single, wider than the opening | 3 | 0.333 |"),
            "{md}"
        );
    }

    #[test]
    fn first_grasps_fall_in_one_band_each_and_only_the_first_counts() {
        let scenes = [
            scene(vec![grasp(0, 0.95, true, 1.0), grasp(1, 0.3, false, 0.0)]),
            scene(vec![grasp(0, 1.0, false, 1.0 / 3.0)]),
            scene(vec![grasp(0, 0.85, false, 0.0)]),
            scene(vec![grasp(0, 0.5, true, 2.0 / 3.0)]),
            scene(Vec::new()),
        ];
        let refs: Vec<&SceneResult> = scenes.iter().collect();
        let bands = first_grasp_bands(&refs);
        assert_eq!(bands.len(), FIRST_GRASP_BANDS.len() - 1);
        let counts: Vec<usize> = bands.iter().map(|b| b.count).collect();
        // 0.3 is a second grasp; 1.0 lands in the top band; 0.5 starts the second band.
        assert_eq!(counts, [0, 1, 0, 1, 2]);
        let top = bands[4];
        assert!((top.mean_score - 0.975).abs() < 1e-12);
        assert!((top.held - 0.5).abs() < 1e-12);
        assert!((top.trials_held - (1.0 + 1.0 / 3.0) / 2.0).abs() < 1e-6);
        assert_eq!(bands[3].held, 0.0);
        assert!((bands[1].trials_held - 2.0 / 3.0).abs() < 1e-6);
        // A table of the three non-empty bands, every row of it starting at the margin.
        let table = first_grasp_table(&bands);
        let rows: Vec<&str> = table.lines().filter(|l| l.starts_with('|')).collect();
        assert_eq!(rows.len(), 2 + 3, "{table}");
        assert!(rows[2].starts_with("| 0.5-0.7 | 1 | 0.500 |"), "{table}");
        assert!(table.lines().all(|l| !l.starts_with(' ')), "{table}");
        assert!(first_grasp_table(&first_grasp_bands(&[])).is_empty());
    }

    #[test]
    fn a_drawn_rest_visits_the_stable_poses_and_the_most_probable_is_always_one() {
        // The generator's eighth object is a bowl: upside down is its most probable rest,
        // upright the next.
        let g = generate(1, 7);
        assert_eq!(g.family, Family::Bowl);
        let object = TestObject {
            name: g.name.clone(),
            family: g.family.name().into(),
            mesh: g.mesh,
            held_out: None,
            density_kg_m3: Some(g.density_kg_m3),
        };
        let physics = PhysicsParams::default();
        // The bowl's own up axis in the world: +1 upright, -1 upside down.
        let up = |resting, seed| {
            let p = place(&object, &physics, 0.0, Vec3::ZERO, resting, seed)
                .expect("placed")
                .expect("a stable pose");
            let up = p.physical.world_from_object().rotation * Vec3::Z;
            assert!(up.z.abs() > 0.99, "{up}");
            up.z.signum()
        };
        let most: Vec<f32> = (0..10).map(|s| up(Resting::MostProbable, s)).collect();
        assert!(most.iter().all(|&u| u == -1.0), "{most:?}");
        let drawn: Vec<f32> = (0..10).map(|s| up(Resting::Drawn, s)).collect();
        let same = drawn.iter().filter(|&&u| u == most[0]).count();
        assert!((3..10).contains(&same), "{drawn:?} against {most:?}");
    }

    #[test]
    fn an_object_fits_by_its_footprint_not_its_height() {
        let physics = PhysicsParams::default();
        let placed = |half: Vec3, heading: f32| {
            let object = TestObject {
                name: "box.stl".into(),
                family: "box".into(),
                mesh: graspmatch_geometry::Mesh::cuboid(half),
                held_out: None,
                density_kg_m3: Some(500.0),
            };
            place(
                &object,
                &physics,
                heading,
                Vec3::ZERO,
                Resting::MostProbable,
                1,
            )
            .expect("placed")
            .expect("a stable pose")
            .narrowest_m
        };
        // A flat 16 × 14 × 5 cm box rests on its broad face: its 5 cm height is no width a
        // gripper on the table can close across, so it is 14 cm at its narrowest.
        let flat = placed(Vec3::new(0.08, 0.07, 0.025), 0.0);
        assert!((flat - 0.14).abs() < 1e-3, "{flat}");
        // A 16 × 4 × 3 cm bar lies on its broad face, 4 cm wide whichever way it is turned.
        let thin = placed(Vec3::new(0.08, 0.02, 0.015), 0.7);
        assert!((thin - 0.04).abs() < 1e-3, "{thin}");
    }
}
