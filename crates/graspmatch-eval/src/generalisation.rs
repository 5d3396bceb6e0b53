//! The new-object benchmark: how well scores predict that a grasp *holds*, on objects the
//! database never held, seen once by a noisy depth camera, for grasps from samplers that
//! are not the database's own.
//!
//! Each test object rests in its most probable pose on a table; one simulated noisy view
//! per scene (a random azimuth, 30-60° elevation, 0.55-0.8 m away). Query grasps come in
//! three kinds, reported apart so that a shift between samplers shows:
//! - `planner`: the planner's collision-free candidates on the observed surface
//!   ([`graspmatch_plan::candidates`]), a random subset;
//! - `perturbed`: planner candidates moved by ~8 mm and ~12°, unchecked;
//! - `random`: a random point near the observed object, a random approach from above or
//!   the side, a random closing axis.
//!
//! The truth is the physics trial ([`graspmatch_physics::label_grasp`]) on the true mesh:
//! the share of trials (nominal and perturbed) that held; a grasp that cannot be run
//! (through the table or the object) has held 0. Every grasp is scored by matching, the
//! database-free baseline and their hybrid, against the whole database and against
//! sub-databases of fewer objects.

use glam::Vec3;
use graspmatch_core::{Baseline, GridDatabase, Gripper, MatchConfig, MatchMode, Matcher, Pyramid};
use graspmatch_core::{DatabaseView, Status};
use graspmatch_db::Database;
use graspmatch_geometry::sampling::gripper_pose;
use graspmatch_geometry::stable::stable_poses;
use graspmatch_geometry::{Mesh, Pose};
use graspmatch_physics::{PhysicsObject, PhysicsParams, label_grasp, perturb};
use graspmatch_plan::{Holding, HoldingScene, PlanParams, candidates};
use graspmatch_sensor::simulate::{NoiseModel, SimScene};
use graspmatch_sensor::{Intrinsics, Observations, View};
use rand::seq::SliceRandom;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::experiments::{ExperimentError, object_ranges};
use crate::metrics::{Scored, average_precision, roc_auc};

/// Where a query grasp came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Kind {
    /// A planner candidate (collision-free against what was seen).
    Planner,
    /// A planner candidate moved by a few millimetres and degrees, unchecked.
    Perturbed,
    /// A random pose near the observed object.
    Random,
}

impl Kind {
    /// Every kind, in report order.
    pub const ALL: [Kind; 3] = [Kind::Planner, Kind::Perturbed, Kind::Random];

    /// Its name in reports.
    pub fn name(self) -> &'static str {
        match self {
            Kind::Planner => "planner",
            Kind::Perturbed => "perturbed",
            Kind::Random => "random",
        }
    }
}

/// A test object: a mesh the database does not hold, or one it does whose grasps are left
/// out of matching (to fit a calibration on training objects).
#[derive(Debug, Clone)]
pub struct TestObject {
    /// Its name (file name).
    pub name: String,
    /// Its family (generated objects) or `ycb`.
    pub family: String,
    /// Its mesh, metres.
    pub mesh: Mesh,
    /// Its index among the database's objects, if the database holds it: its grasps are
    /// then left out of every match.
    pub held_out: Option<usize>,
    /// Its density, kg/m³, when known (generated objects' manifest); else the physics
    /// parameters' default.
    pub density_kg_m3: Option<f32>,
}

impl TestObject {
    /// Its three most probable resting poses (each at least 5 % likely, the first always),
    /// most probable first; an error names the object.
    pub fn resting_poses(
        &self,
    ) -> Result<Vec<graspmatch_geometry::stable::StablePose>, ExperimentError> {
        stable_poses(&self.mesh, 3, 0.05)
            .map_err(|e| ExperimentError::Other(format!("{}: {e}", self.name)))
    }

    /// `base` with this object's density where it is known (and positive).
    pub fn body_params(
        &self,
        base: &graspmatch_physics::ObjectParams,
    ) -> graspmatch_physics::ObjectParams {
        let mut params = base.clone();
        if let Some(d) = self.density_kg_m3.filter(|d| d.is_finite() && *d > 0.0) {
            params.density_kg_m3 = d;
        }
        params
    }
}

/// Parameters of the benchmark.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GeneralisationParams {
    /// Scenes (views) per test object.
    pub views: usize,
    /// Planner candidates scored per scene.
    pub planner: usize,
    /// Perturbed candidates per scene.
    pub perturbed: usize,
    /// Random grasps per scene.
    pub random: usize,
    /// Sensor noise.
    pub noise: NoiseModel,
    /// Seed of the scenes, the grasps and the trials.
    pub seed: u64,
    /// Sub-database sizes in objects (the whole database is always scored as well).
    pub object_counts: Vec<usize>,
}

impl Default for GeneralisationParams {
    fn default() -> Self {
        Self {
            views: 1,
            planner: 32,
            perturbed: 12,
            random: 12,
            noise: NoiseModel::kinect(),
            seed: 1,
            object_counts: vec![10, 100, 1000],
        }
    }
}

/// A score of one grasp from one database.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GraspScore {
    /// Objects in the database it was matched against.
    pub db_objects: usize,
    /// The graspable feature score.
    pub matching: f64,
    /// The matcher's status.
    pub status: Status,
    /// The hybrid of the matching and the baseline score.
    pub hybrid: f64,
}

/// One query grasp of the benchmark.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Trial {
    /// Index of the test object.
    pub object: u32,
    /// Its family.
    pub family: String,
    /// The scene (object, view) it was scored in.
    pub scene: u32,
    /// Where the grasp came from.
    pub kind: Kind,
    /// `world_from_gripper`: position (m) and quaternion `[x, y, z, w]`.
    pub pose: ([f32; 3], [f32; 4]),
    /// Share of the physics trials that held (0 when it could not be run).
    pub held: f32,
    /// Whether the nominal trial ran (false: the gripper was placed through the table or
    /// the object).
    pub ran: bool,
    /// The baseline's score.
    pub baseline: f64,
    /// Share of the grid's cells known.
    pub known_fraction: f64,
    /// Scores against each database: sub-databases first, the whole one last.
    pub scores: Vec<GraspScore>,
    /// The calibrated probability of holding (whole database), when a calibration was given.
    #[serde(default)]
    pub calibrated: Option<f64>,
    /// What the view says about holding it beyond its grid (reports before it: zeros).
    #[serde(default)]
    pub holding: Holding,
    /// The mean matching score (whole database) at the grasp's nearby poses
    /// ([`graspmatch_core::Feature::NearbyMatching`]), when the scenes held their grids
    /// (for a calibration that reads it, or to fit one); reports before it: 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub nearby_matching: Option<f64>,
}

impl Trial {
    /// Whether the grasp held (at least half the trials).
    pub fn holds(&self) -> bool {
        self.held >= 0.5
    }

    /// Its calibration features (its scores against the whole database; a nearby score not
    /// measured is 0).
    pub fn features(&self) -> graspmatch_core::Features {
        graspmatch_core::Features {
            nearby_matching: self.nearby_matching.unwrap_or(0.0),
            ..self
                .holding
                .features(self.full().matching, self.baseline, self.known_fraction)
        }
    }

    /// The score against the whole database.
    pub fn full(&self) -> GraspScore {
        self.scores.last().copied().unwrap_or(GraspScore {
            db_objects: 0,
            matching: 0.5,
            status: Status::NoMatch,
            hybrid: 0.5,
        })
    }
}

/// Which score a summary is about.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Scorer {
    /// Graspable feature matching.
    Matching,
    /// The database-free baseline.
    Baseline,
    /// Their mean.
    Hybrid,
    /// The calibrated probability of holding (the hybrid where there is none).
    Calibrated,
}

impl Scorer {
    /// Every scorer, in report order.
    pub const ALL: [Scorer; 4] = [
        Scorer::Matching,
        Scorer::Baseline,
        Scorer::Hybrid,
        Scorer::Calibrated,
    ];

    /// Its name in reports.
    pub fn name(self) -> &'static str {
        match self {
            Scorer::Matching => "matching",
            Scorer::Baseline => "baseline",
            Scorer::Hybrid => "hybrid",
            Scorer::Calibrated => "calibrated",
        }
    }

    /// Its score of `t` against the database at `db` (an index into `t.scores`).
    pub fn of(self, t: &Trial, db: usize) -> f64 {
        let s = t.scores.get(db).copied().unwrap_or_else(|| t.full());
        match self {
            Scorer::Matching => s.matching,
            Scorer::Baseline => t.baseline,
            Scorer::Hybrid => s.hybrid,
            Scorer::Calibrated => t.calibrated.unwrap_or(s.hybrid),
        }
    }
}

/// The benchmark's result: every trial, and scenes where the planner proposed nothing.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Outcome {
    /// Every scored grasp.
    pub trials: Vec<Trial>,
    /// Scenes scored, and those in which the planner found no candidate.
    pub scenes: usize,
    /// Scenes without a planner candidate: `(object name, why)`.
    pub empty_scenes: Vec<(String, String)>,
    /// Object counts of the databases scored against, in `Trial::scores` order.
    pub db_objects: Vec<usize>,
    /// The matching parameters.
    pub config: MatchConfig,
}

/// Objects kept in a sub-database of `count` of `total` objects, drawn with `seed`.
fn object_subset(total: usize, count: usize, seed: u64) -> Vec<usize> {
    let mut ids: Vec<usize> = (0..total).collect();
    ids.shuffle(&mut ChaCha8Rng::seed_from_u64(seed ^ 0x0b1ec7));
    ids.truncate(count.min(total));
    ids.sort_unstable();
    ids
}

/// The entries of `objects` of `view` as a database of their own.
pub(crate) fn sub_database(
    view: &DatabaseView<'_>,
    ranges: &[std::ops::Range<u32>],
    objects: &[usize],
) -> Result<GridDatabase, ExperimentError> {
    let mut grids = GridDatabase::new(view.spec().clone());
    for &o in objects {
        for e in ranges[o].clone() {
            grids.push(&view.pyramid(e as usize)?, view.label(e as usize))?;
        }
    }
    Ok(grids)
}

/// A random grasp near `points`: the centre 0-3 cm from an observed point, the approach
/// from above or the side (never from below the table), the closing axis at random.
fn random_grasp(points: &[Vec3], rng: &mut ChaCha8Rng) -> Option<Pose> {
    if points.is_empty() {
        return None;
    }
    let p = points[rng.random_range(0..points.len())];
    let offset = unit_vector(rng) * 0.03 * rng.random::<f32>();
    let mut x = unit_vector(rng);
    if x.z > 0.3 {
        x.z = -x.z;
    }
    let y = x.cross(unit_vector(rng)).try_normalize()?;
    Some(gripper_pose(p + offset, x, y))
}

/// A uniformly random unit vector (rejection sampling in the unit ball).
fn unit_vector(rng: &mut ChaCha8Rng) -> Vec3 {
    loop {
        let v = Vec3::new(
            rng.random::<f32>() * 2.0 - 1.0,
            rng.random::<f32>() * 2.0 - 1.0,
            rng.random::<f32>() * 2.0 - 1.0,
        );
        let l = v.length();
        if l > 0.05 && l <= 1.0 {
            return v / l;
        }
    }
}

/// One benchmark grasp before matching: where it came from, its grid and its truth.
#[derive(Debug, Clone)]
pub struct SceneQuery {
    /// Index of the test object.
    pub object: u32,
    /// Its family.
    pub family: String,
    /// The test object's index among the database's objects, when the database holds it
    /// (its grasps are then left out of every match).
    pub held_out: Option<usize>,
    /// The scene (object, view) it was scored in.
    pub scene: u32,
    /// Where the grasp came from.
    pub kind: Kind,
    /// `world_from_gripper`.
    pub pose: Pose,
    /// Share of the physics trials that held (0 when it could not be run).
    pub held: f32,
    /// Whether the nominal trial ran.
    pub ran: bool,
    /// The baseline's score.
    pub baseline: f64,
    /// Share of the grid's cells known.
    pub known_fraction: f64,
    /// What the view says about holding it beyond its grid (the grasped object's lever).
    pub holding: Holding,
    /// The grid pyramid extracted from the scene's view.
    pub pyramid: Pyramid,
    /// The pyramids at the grasp's nearby poses ([`graspmatch_plan::nearby::nearby_poses`]).
    pub nearby: Vec<Pyramid>,
}

/// The benchmark's scenes, scanned and tried in physics, not yet matched.
#[derive(Debug, Clone, Default)]
pub struct Scenes {
    /// Every query grasp, scene by scene.
    pub queries: Vec<SceneQuery>,
    /// Scenes made.
    pub scenes: usize,
    /// Scenes without a planner candidate: `(object name, why)`.
    pub empty_scenes: Vec<(String, String)>,
}

/// Physics outcomes of an earlier run of the same scenes (same objects, parameters and
/// seed), so that a run that changes only the matching skips the trials. A grasp is looked
/// up by its scene and its exact pose; one not found is tried.
#[derive(Debug, Clone, Default)]
pub struct KnownTruth {
    outcomes: std::collections::HashMap<(u32, [u32; 7]), (f32, bool)>,
}

impl KnownTruth {
    /// The outcomes of `trials` (a report's `trials`).
    pub fn from_trials(trials: &[Trial]) -> Self {
        let outcomes = trials
            .iter()
            .map(|t| ((t.scene, pose_key(t.pose.0, t.pose.1)), (t.held, t.ran)))
            .collect();
        Self { outcomes }
    }

    /// Grasps known.
    pub fn len(&self) -> usize {
        self.outcomes.len()
    }

    /// True when no grasp is known.
    pub fn is_empty(&self) -> bool {
        self.outcomes.is_empty()
    }

    fn get(&self, scene: u32, pose: &Pose) -> Option<(f32, bool)> {
        self.outcomes
            .get(&(
                scene,
                pose_key(pose.translation.to_array(), pose.rotation.to_array()),
            ))
            .copied()
    }
}

fn pose_key(t: [f32; 3], q: [f32; 4]) -> [u32; 7] {
    let mut k = [0u32; 7];
    for (o, v) in k.iter_mut().zip(t.iter().chain(q.iter())) {
        *o = v.to_bits();
    }
    k
}

/// Makes the benchmark's scenes: every test object of `objects` on the table,
/// `params.views` noisy views each, the query grasps of each view (planner, perturbed,
/// random) with their grids on `spec` and their physics outcome on the true mesh (from
/// `truth` where it knows the grasp), and with `with_nearby` the grids at each grasp's nearby
/// poses too (eight more extractions a grasp, and eight more matches when scored).
/// `progress` is called once per scene done.
#[allow(clippy::too_many_arguments)]
pub fn collect_scenes(
    spec: &graspmatch_core::GridSpec,
    gripper: &Gripper,
    objects: &[TestObject],
    physics: &PhysicsParams,
    params: &GeneralisationParams,
    truth: Option<&KnownTruth>,
    with_nearby: bool,
    progress: &(dyn Fn() + Sync),
) -> Result<Scenes, ExperimentError> {
    let baseline = Baseline::new(spec, gripper);
    let mut out = Scenes::default();
    let mut scene = 0u32;
    for (o, object) in objects.iter().enumerate() {
        let table_from_object = match object.resting_poses()?.first() {
            Some(p) => p.table_from_object,
            None => continue,
        };
        let placed_mesh = object
            .mesh
            .transformed(|v| table_from_object.transform_point(v));
        let (lo, hi) = placed_mesh.bounds();
        let target = 0.5 * (lo + hi);
        let sim = SimScene::new(&[placed_mesh], Some(0.0))?;
        let object_params = object.body_params(&physics.object);
        let physical = PhysicsObject::new(&object.mesh, &object_params)
            .and_then(|p| p.place(table_from_object))
            .map_err(|e| ExperimentError::Other(format!("{}: {e}", object.name)))?;
        for v in 0..params.views.max(1) {
            let scene_seed = params.seed ^ ((o as u64) << 24) ^ ((v as u64) << 8);
            let mut rng = ChaCha8Rng::seed_from_u64(scene_seed);
            let camera = crate::planning::random_camera(target, &mut rng);
            let image = sim.render(&Intrinsics::vga(), &camera, &params.noise, rng.random());
            let obs = Observations::new(vec![View::Depth {
                image,
                world_from_camera: camera,
            }])?;
            let plan_params = PlanParams {
                candidates: 200,
                seed: scene_seed,
                ..PlanParams::default()
            };
            let mut planned: Vec<Pose> = match candidates(&obs, spec, gripper, &plan_params) {
                Ok(c) => c.grasps.into_iter().map(|(_, p)| p).collect(),
                Err(e) => {
                    out.empty_scenes.push((object.name.clone(), e.to_string()));
                    Vec::new()
                }
            };
            planned.shuffle(&mut rng);
            let mut grasps: Vec<(Kind, Pose)> = planned
                .iter()
                .take(params.planner)
                .map(|&p| (Kind::Planner, p))
                .collect();
            for i in 0..params.perturbed.min(planned.len() * 4) {
                let p = perturb(&planned[i % planned.len()], 0.008, 12.0, &mut rng);
                grasps.push((Kind::Perturbed, p));
            }
            let object_points: Vec<Vec3> = obs.points().filter(|p| p.z > 0.008).collect();
            let holding_scene = HoldingScene::new(&graspmatch_plan::scene::segment(
                &obs,
                &plan_params.segmentation(),
            ))
            .with_unseen(&obs);
            for _ in 0..params.random {
                if let Some(p) = random_grasp(&object_points, &mut rng) {
                    grasps.push((Kind::Random, p));
                }
            }
            let queries: Vec<SceneQuery> = grasps
                .par_iter()
                .enumerate()
                .map(|(i, &(kind, pose))| {
                    let grid = obs.extract(&pose, spec);
                    let base = baseline.score(&grid);
                    let known = grid.known_fraction();
                    let holding = holding_scene.holding(&pose, gripper);
                    let pyramid = Pyramid::from_finest(spec, grid)?;
                    let nearby = if with_nearby {
                        graspmatch_plan::nearby::nearby_poses(&pose)
                            .iter()
                            .map(|p| Pyramid::from_finest(spec, obs.extract(p, spec)))
                            .collect::<Result<Vec<_>, _>>()?
                    } else {
                        Vec::new()
                    };
                    let (held, ran) = match truth.and_then(|t| t.get(scene, &pose)) {
                        Some(known) => known,
                        None => {
                            let label = label_grasp(
                                &physical,
                                gripper,
                                &pose,
                                &physics.trial,
                                scene_seed.wrapping_mul(31).wrapping_add(i as u64),
                            );
                            (label.success(), label.not_run.is_none())
                        }
                    };
                    Ok(SceneQuery {
                        object: o as u32,
                        family: object.family.clone(),
                        held_out: object.held_out,
                        scene,
                        kind,
                        pose,
                        held,
                        ran,
                        baseline: base,
                        known_fraction: known,
                        holding,
                        pyramid,
                        nearby,
                    })
                })
                .collect::<Result<_, ExperimentError>>()?;
            out.queries.extend(queries);
            scene += 1;
            progress();
        }
    }
    out.scenes = scene as usize;
    Ok(out)
}

/// Scores `scenes` against `db`'s label set `labels` with `config`: against the whole
/// database and against sub-databases of `object_counts` objects; with the calibrated
/// probability when `calibration` is given.
pub fn score_scenes(
    db: &Database,
    labels: graspmatch_db::LabelSet,
    config: &MatchConfig,
    scenes: &Scenes,
    object_counts: &[usize],
    seed: u64,
    calibration: Option<&graspmatch_core::Calibration>,
) -> Result<Outcome, ExperimentError> {
    let view = db.view_for(labels)?;
    let gripper: Gripper = db.metadata().gripper.clone();
    let ranges = object_ranges(db)?;
    let total = ranges.len();
    // The databases: sub-databases of fewer objects, then the whole one.
    let mut counts: Vec<usize> = object_counts
        .iter()
        .copied()
        .filter(|&c| c > 0 && c < total)
        .collect();
    counts.sort_unstable();
    counts.dedup();
    let subsets: Vec<Vec<usize>> = counts
        .iter()
        .map(|&c| object_subset(total, c, seed))
        .collect();
    let subs: Vec<GridDatabase> = subsets
        .iter()
        .map(|objs| sub_database(&view, &ranges, objs))
        .collect::<Result<_, _>>()?;
    // Where each database object's entries sit in each database scored (sub-databases
    // first, the whole one last), to leave a held-out training object's grasps out.
    let mut placement: Vec<Vec<Option<std::ops::Range<u32>>>> = subsets
        .iter()
        .map(|objs| {
            let mut at = vec![None; total];
            let mut start = 0u32;
            for &o in objs {
                let len = ranges[o].end - ranges[o].start;
                at[o] = Some(start..start + len);
                start += len;
            }
            at
        })
        .collect();
    placement.push(ranges.iter().cloned().map(Some).collect());
    let mut matchers: Vec<Matcher<'_>> = subs
        .iter()
        .map(|g| Matcher::new(g.view(), config.clone(), &gripper))
        .collect::<Result<_, _>>()?;
    matchers.push(Matcher::new(view.clone(), config.clone(), &gripper)?);
    let mut db_objects = counts.clone();
    db_objects.push(total);
    let trials = scenes
        .queries
        .par_iter()
        .map(|q| {
            let scores = matchers
                .iter()
                .zip(&db_objects)
                .zip(&placement)
                .map(|((m, &n), at)| {
                    let left_out = q
                        .held_out
                        .and_then(|h| at.get(h).cloned().flatten())
                        .unwrap_or(0..0);
                    let e = m.evaluate_excluding(&q.pyramid, MatchMode::Pruned, left_out)?;
                    Ok(GraspScore {
                        db_objects: n,
                        matching: e.score,
                        status: e.status,
                        hybrid: graspmatch_core::hybrid_score(e.score, q.baseline),
                    })
                })
                .collect::<Result<Vec<_>, ExperimentError>>()?;
            // The nearby score against the whole database only (what the calibration reads),
            // when the scenes hold the nearby grids.
            let nearby_matching = match matchers.last() {
                Some(m) if !q.nearby.is_empty() => {
                    let left_out = q
                        .held_out
                        .and_then(|h| placement.last().and_then(|a| a.get(h).cloned().flatten()))
                        .unwrap_or(0..0);
                    Some(graspmatch_plan::nearby::mean_score(m, &q.nearby, left_out)?)
                }
                _ => None,
            };
            let calibrated = calibration.zip(scores.last()).map(|(c, s)| {
                c.probability(&graspmatch_core::Features {
                    nearby_matching: nearby_matching.unwrap_or(0.0),
                    ..q.holding.features(s.matching, q.baseline, q.known_fraction)
                })
            });
            Ok(Trial {
                calibrated,
                object: q.object,
                family: q.family.clone(),
                scene: q.scene,
                kind: q.kind,
                pose: (q.pose.translation.to_array(), q.pose.rotation.to_array()),
                held: q.held,
                ran: q.ran,
                baseline: q.baseline,
                known_fraction: q.known_fraction,
                holding: q.holding,
                scores,
                nearby_matching,
            })
        })
        .collect::<Result<_, ExperimentError>>()?;
    Ok(Outcome {
        trials,
        scenes: scenes.scenes,
        empty_scenes: scenes.empty_scenes.clone(),
        db_objects,
        config: config.clone(),
    })
}

/// Runs the benchmark: every test object of `objects`, `params.views` scenes each, scored
/// against `db`'s label set `labels` (the database must not hold them; the caller checks)
/// with `config`, truth by the physics trial with `physics` (or `truth` where it knows the
/// grasp). `progress` is called once per scene done.
#[allow(clippy::too_many_arguments)]
pub fn generalisation(
    db: &Database,
    labels: graspmatch_db::LabelSet,
    config: &MatchConfig,
    objects: &[TestObject],
    physics: &PhysicsParams,
    params: &GeneralisationParams,
    calibration: Option<&graspmatch_core::Calibration>,
    truth: Option<&KnownTruth>,
    progress: &(dyn Fn() + Sync),
) -> Result<Outcome, ExperimentError> {
    let spec = db.metadata().spec.clone();
    let gripper: Gripper = db.metadata().gripper.clone();
    let nearby = calibration.is_some_and(|c| c.needs_nearby());
    let scenes = collect_scenes(
        &spec, &gripper, objects, physics, params, truth, nearby, progress,
    )?;
    score_scenes(
        db,
        labels,
        config,
        &scenes,
        &params.object_counts,
        params.seed,
        calibration,
    )
}

/// Fits a calibration of the probability of holding on `outcome`'s grasps (their scores
/// against the whole database): a logistic model of [`CALIBRATION_FEATURES`], lightly
/// penalised, on every grasp, with its screen in it: the same fit without [`NOT_SCREENED`],
/// on the planner's candidates alone ([`SCREEN_KIND`]; on every grasp when those are too
/// few to fit, fewer than ten or all of one outcome).
pub fn fit_calibration(outcome: &Outcome) -> Result<graspmatch_core::Calibration, ExperimentError> {
    use graspmatch_core::{Calibration, Feature, Features};
    let sample = |t: &Trial| (t.features(), t.holds());
    let samples: Vec<(Features, bool)> = outcome.trials.iter().map(sample).collect();
    let screen_features: Vec<Feature> = CALIBRATION_FEATURES
        .iter()
        .copied()
        .filter(|f| !NOT_SCREENED.contains(f))
        .collect();
    let candidates: Vec<(Features, bool)> = outcome
        .trials
        .iter()
        .filter(|t| t.kind == SCREEN_KIND)
        .map(sample)
        .collect();
    let screen = Calibration::fit(&screen_features, &candidates, 1.0)
        .or_else(|_| Calibration::fit(&screen_features, &samples, 1.0))?;
    let full = Calibration::fit(CALIBRATION_FEATURES, &samples, 1.0)?;
    Ok(Calibration {
        screen: Some(Box::new(screen)),
        ..full
    }
    .validated()?)
}

/// The grasps the screen is fitted on: what it ranks is the planner's candidates, and the
/// perturbed and random grasps (most of which collide or close on air) teach it what
/// separates those from candidates rather than what orders candidates. With the contacts'
/// alignment in it (stop 37), three seeds of the planning benchmark held the first grasp in
/// 157 of 195 scenes against 154 fitted on every grasp without it (153 on the candidates
/// without it, 154 on every grasp with it); in five leave-objects-out folds of `db
/// default`'s calibration set, 76-78 of 104 against 71-73 (docs/generalisation.md, "Fits for
/// ranking").
pub const SCREEN_KIND: Kind = Kind::Planner;

/// The features `db calibrate` fits its model on: the scores and the known share, and
/// two the grid cannot see, the lever of the object's weight about the closing axis and
/// how vertical that axis is. Chosen by leave-objects-out cross-validation on the
/// calibration objects of `db default` (ROC AUC 0.894 -> 0.918, planner candidates
/// 0.797 -> 0.844; docs/generalisation.md, "Beyond the grid"); the object's height and
/// length, the approach's tilt and the grasp's height added nothing. Then the mean score
/// at the grasp's nearby poses (0.915 -> 0.923, planner 0.838 -> 0.853, same folds). Then
/// the contacts' alignment and the observed width, read from the view's points
/// (0.923 -> 0.929, planner 0.859 -> 0.870, same folds on the current planner's candidates).
pub const CALIBRATION_FEATURES: &[graspmatch_core::Feature] = &[
    graspmatch_core::Feature::Matching,
    graspmatch_core::Feature::Baseline,
    graspmatch_core::Feature::KnownFraction,
    graspmatch_core::Feature::LeverArm,
    graspmatch_core::Feature::ClosingUp,
    graspmatch_core::Feature::NearbyMatching,
    graspmatch_core::Feature::ContactAlignment,
    graspmatch_core::Feature::ObservedWidth,
];

/// The features the screen (the model `plan` ranks its candidates by) leaves out: the
/// nearby score, which costs eight more matches a candidate, and the width under the pads.
/// The width scores given grasps better (ROC AUC 0.926 -> 0.935 with the alignment on the
/// benchmark's test objects) but, in the screen, lowered the planning benchmark's top-1
/// from 0.800 to 0.738: a search over 500 candidates finds where it is wrong, e.g. a grasp
/// whose far side the view did not see looks narrower (docs/generalisation.md, "Under the
/// pads"); again in stop 34, with the shape prior of the unseen side centred truly: 146 of
/// 195 scenes' first grasps held on three seeds, against 151 without it. The contacts'
/// alignment is screened since stop 37, with the screen fitted on the planner's candidates
/// ([`SCREEN_KIND`]).
pub const NOT_SCREENED: &[graspmatch_core::Feature] = &[
    graspmatch_core::Feature::NearbyMatching,
    graspmatch_core::Feature::ObservedWidth,
];

/// Summary figures of one scorer on a set of trials.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ScorerSummary {
    /// ROC AUC, held against not held.
    pub roc_auc: Option<f64>,
    /// Average precision of "held".
    pub ap: Option<f64>,
    /// Share of scenes whose best-scored planner candidate held (of scenes with any).
    pub top1: Option<f64>,
    /// Expected calibration error: the count-weighted mean of |mean score − share held|
    /// over ten score bins.
    pub ece: Option<f64>,
    /// The largest |mean score − share held| over bins of at least 10 grasps.
    pub max_calibration_gap: Option<f64>,
}

/// One bin of a reliability curve.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ReliabilityBin {
    /// Scores in `[lo, hi)` (the last bin includes 1).
    pub lo: f64,
    /// Upper end.
    pub hi: f64,
    /// Grasps in the bin.
    pub count: usize,
    /// Their mean score.
    pub mean_score: f64,
    /// Share of them that held.
    pub held: f64,
}

/// The reliability curve of `(score, held)` pairs over ten equal bins.
pub fn reliability(pairs: &[(f64, bool)]) -> Vec<ReliabilityBin> {
    (0..10)
        .map(|b| {
            let (lo, hi) = (b as f64 / 10.0, (b + 1) as f64 / 10.0);
            let inside: Vec<&(f64, bool)> = pairs
                .iter()
                .filter(|(s, _)| *s >= lo && (*s < hi || (b == 9 && *s <= 1.0)))
                .collect();
            let n = inside.len();
            ReliabilityBin {
                lo,
                hi,
                count: n,
                mean_score: inside.iter().map(|p| p.0).sum::<f64>() / n.max(1) as f64,
                held: inside.iter().filter(|p| p.1).count() as f64 / n.max(1) as f64,
            }
        })
        .collect()
}

/// `scorer`'s figures on `trials` against database `db` (an index into `Trial::scores`).
pub fn summarise(trials: &[&Trial], scorer: Scorer, db: usize) -> ScorerSummary {
    let samples: Vec<Scored> = trials
        .iter()
        .map(|t| Scored {
            score: scorer.of(t, db),
            good: t.holds(),
            quality: 0.0,
        })
        .collect();
    let pairs: Vec<(f64, bool)> = samples.iter().map(|s| (s.score, s.good)).collect();
    let bins = reliability(&pairs);
    let n: usize = bins.iter().map(|b| b.count).sum();
    let ece = (n > 0).then(|| {
        bins.iter()
            .map(|b| b.count as f64 * (b.mean_score - b.held).abs())
            .sum::<f64>()
            / n as f64
    });
    let gap = bins
        .iter()
        .filter(|b| b.count >= 10)
        .map(|b| (b.mean_score - b.held).abs())
        .reduce(f64::max);
    ScorerSummary {
        roc_auc: roc_auc(&samples),
        ap: average_precision(&samples),
        top1: top1(trials, |t| scorer.of(t, db)),
        ece,
        max_calibration_gap: gap,
    }
}

/// Share of scenes whose best planner candidate by `score` held, over scenes with at least
/// one planner candidate; ties go to the first.
pub fn top1(trials: &[&Trial], score: impl Fn(&Trial) -> f64) -> Option<f64> {
    let mut best: std::collections::BTreeMap<u32, (f64, bool)> = Default::default();
    for t in trials.iter().filter(|t| t.kind == Kind::Planner) {
        let s = score(t);
        let e = best.entry(t.scene).or_insert((f64::NEG_INFINITY, false));
        if s > e.0 {
            *e = (s, t.holds());
        }
    }
    (!best.is_empty()).then(|| best.values().filter(|v| v.1).count() as f64 / best.len() as f64)
}

/// Formats an optional share or AUC to three decimals, `–` when undefined.
fn f3(x: Option<f64>) -> String {
    x.map_or("–".into(), |v| format!("{v:.3}"))
}

/// A short Markdown table of `outcome` against the whole database: per scorer, ROC AUC
/// on all grasps and on the planner's, top-1 per scene and the calibration error.
pub fn headline(outcome: &Outcome) -> String {
    use std::fmt::Write;
    let full = outcome.db_objects.len().saturating_sub(1);
    let all: Vec<&Trial> = outcome.trials.iter().collect();
    let planner: Vec<&Trial> = all
        .iter()
        .copied()
        .filter(|t| t.kind == Kind::Planner)
        .collect();
    let calibrated = all.iter().any(|t| t.calibrated.is_some());
    let mut md = String::from(
        "| score | ROC AUC, all grasps | ROC AUC, planner's | top-1 per scene | ECE |\n|---|---|---|---|---|\n",
    );
    for sc in Scorer::ALL {
        if sc == Scorer::Calibrated && !calibrated {
            continue;
        }
        let a = summarise(&all, sc, full);
        let p = summarise(&planner, sc, full);
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} |",
            sc.name(),
            f3(a.roc_auc),
            f3(p.roc_auc),
            f3(a.top1),
            f3(a.ece)
        );
    }
    md
}

/// The Markdown report of `outcome`.
pub fn markdown(outcome: &Outcome, title: &str) -> String {
    use std::fmt::Write;
    let full = outcome.db_objects.len().saturating_sub(1);
    let all: Vec<&Trial> = outcome.trials.iter().collect();
    let mut md = format!("# {title}\n\n");
    let _ = writeln!(
        md,
        "{} scenes ({} without a planner candidate), {} grasps, {} objects in the database; truth: \
         the physics trial on the true mesh (held in at least half the trials).\n",
        outcome.scenes,
        outcome.empty_scenes.len(),
        all.len(),
        outcome.db_objects.last().copied().unwrap_or(0)
    );
    let calibrated = all.iter().any(|t| t.calibrated.is_some());
    let scorers: Vec<Scorer> = Scorer::ALL
        .into_iter()
        .filter(|&s| calibrated || s != Scorer::Calibrated)
        .collect();
    let head: Vec<String> = scorers
        .iter()
        .map(|s| format!("{} AUC", s.name()))
        .collect();
    let head_ap: Vec<String> = scorers.iter().map(|s| format!("{} AP", s.name())).collect();
    let _ = writeln!(
        md,
        "| grasps | kind | held | ran | {} | {} |\n|---|---|---|---|{}",
        head.join(" | "),
        head_ap.join(" | "),
        "---|".repeat(2 * scorers.len())
    );
    let mut groups: Vec<(&str, Vec<&Trial>)> = vec![("all", all.clone())];
    for k in Kind::ALL {
        groups.push((
            k.name(),
            all.iter().copied().filter(|t| t.kind == k).collect(),
        ));
    }
    for (name, ts) in &groups {
        let s: Vec<ScorerSummary> = scorers.iter().map(|&sc| summarise(ts, sc, full)).collect();
        let held = ts.iter().filter(|t| t.holds()).count();
        let ran = ts.iter().filter(|t| t.ran).count();
        let aucs: Vec<String> = s.iter().map(|x| f3(x.roc_auc)).collect();
        let aps: Vec<String> = s.iter().map(|x| f3(x.ap)).collect();
        let _ = writeln!(
            md,
            "| {} | {name} | {:.0} % | {:.0} % | {} | {} |",
            ts.len(),
            100.0 * held as f64 / ts.len().max(1) as f64,
            100.0 * ran as f64 / ts.len().max(1) as f64,
            aucs.join(" | "),
            aps.join(" | ")
        );
    }
    // Top-1 per scene, with what picking at random and an oracle would do.
    let mut scenes: std::collections::BTreeMap<u32, (usize, usize)> = Default::default();
    for t in all.iter().filter(|t| t.kind == Kind::Planner) {
        let e = scenes.entry(t.scene).or_default();
        e.0 += 1;
        e.1 += t.holds() as usize;
    }
    let n = scenes.len().max(1) as f64;
    let oracle = scenes.values().filter(|v| v.1 > 0).count() as f64 / n;
    let random = scenes
        .values()
        .map(|v| v.1 as f64 / v.0 as f64)
        .sum::<f64>()
        / n;
    let shares: Vec<(Scorer, Option<f64>)> = scorers
        .iter()
        .map(|&sc| (sc, top1(&all, |t| sc.of(t, full))))
        .collect();
    let tops: Vec<String> = shares
        .iter()
        .map(|(sc, share)| format!("{} {}", sc.name(), f3(*share)))
        .collect();
    // What those shares are worth on this many scenes.
    let intervals: Vec<String> = shares
        .iter()
        .filter_map(|(sc, share)| {
            let k = ((*share)? * scenes.len() as f64).round() as usize;
            let (lo, hi) = crate::metrics::wilson_interval(k, scenes.len())?;
            Some(format!("{} {lo:.3}-{hi:.3}", sc.name()))
        })
        .collect();
    let _ = writeln!(
        md,
        "\nBest-scored planner candidate per scene holds ({} scenes with candidates): {}; \
         a random candidate {random:.3}; the best possible {oracle:.3}. 95 % intervals \
         (Wilson): {}.\n",
        scenes.len(),
        tops.join(", "),
        intervals.join(", "),
    );
    md.push_str("Calibration (all grasps): expected calibration error and the largest gap between mean score and share held over bins of 10 or more grasps.\n\n| scorer | ECE | largest gap |\n|---|---|---|\n");
    for &sc in &scorers {
        let s = summarise(&all, sc, full);
        let _ = writeln!(
            md,
            "| {} | {} | {} |",
            sc.name(),
            f3(s.ece),
            f3(s.max_calibration_gap)
        );
    }
    md.push_str("\nAgainst the number of objects in the database (sub-databases drawn at random):\n\n| objects | matching AUC | hybrid AUC | top-1 matching | top-1 hybrid | no match |\n|---|---|---|---|---|---|\n");
    for (d, &objects) in outcome.db_objects.iter().enumerate() {
        let m = summarise(&all, Scorer::Matching, d);
        let h = summarise(&all, Scorer::Hybrid, d);
        let none = all
            .iter()
            .filter(|t| t.scores.get(d).is_some_and(|s| s.status == Status::NoMatch))
            .count();
        let _ = writeln!(
            md,
            "| {objects} | {} | {} | {} | {} | {:.1} % |",
            f3(m.roc_auc),
            f3(h.roc_auc),
            f3(m.top1),
            f3(h.top1),
            100.0 * none as f64 / all.len().max(1) as f64
        );
    }
    let _ = writeln!(
        md,
        "\nPer family:\n\n| family | grasps | held | {} | top-1 {} | top-1 baseline |\n|---|---|---|{}---|---|",
        head.join(" | "),
        scorers.last().map_or("", |s| s.name()),
        "---|".repeat(scorers.len())
    );
    let mut families: Vec<&str> = all.iter().map(|t| t.family.as_str()).collect();
    families.sort_unstable();
    families.dedup();
    for f in families {
        let ts: Vec<&Trial> = all.iter().copied().filter(|t| t.family == f).collect();
        let s: Vec<ScorerSummary> = scorers.iter().map(|&sc| summarise(&ts, sc, full)).collect();
        let aucs: Vec<String> = s.iter().map(|x| f3(x.roc_auc)).collect();
        let _ = writeln!(
            md,
            "| {f} | {} | {:.0} % | {} | {} | {} |",
            ts.len(),
            100.0 * ts.iter().filter(|t| t.holds()).count() as f64 / ts.len().max(1) as f64,
            aucs.join(" | "),
            f3(s.last().and_then(|x| x.top1)),
            f3(s.get(1).and_then(|x| x.top1))
        );
    }
    if !outcome.empty_scenes.is_empty() {
        md.push_str("\nScenes where the planner proposed nothing:\n\n");
        for (name, why) in &outcome.empty_scenes {
            let _ = writeln!(md, "- {name}: {why}");
        }
    }
    md
}

/// Writes `generalisation.md`, `generalisation.json` and the plots (reliability curve,
/// accuracy against database objects) into `dir`.
pub fn write_report(dir: &std::path::Path, outcome: &Outcome) -> Result<String, ExperimentError> {
    let io = |e: std::io::Error| ExperimentError::Other(format!("{}: {e}", dir.display()));
    std::fs::create_dir_all(dir).map_err(io)?;
    let md = markdown(outcome, "New objects, one noisy view, physics as the truth");
    let full = outcome.db_objects.len().saturating_sub(1);
    let all: Vec<&Trial> = outcome.trials.iter().collect();
    let mut series = vec![(
        "perfectly calibrated".to_string(),
        vec![(0.0, 0.0), (1.0, 1.0)],
    )];
    let calibrated = all.iter().any(|t| t.calibrated.is_some());
    for sc in Scorer::ALL {
        if sc == Scorer::Calibrated && !calibrated {
            continue;
        }
        let pairs: Vec<(f64, bool)> = all.iter().map(|t| (sc.of(t, full), t.holds())).collect();
        let pts: Vec<(f64, f64)> = reliability(&pairs)
            .iter()
            .filter(|b| b.count >= 5)
            .map(|b| (b.mean_score, b.held))
            .collect();
        series.push((sc.name().to_string(), pts));
    }
    crate::plots::write_lines(
        &dir.join("generalisation-reliability"),
        "Reliability: share held against score (bins of 0.1)",
        "score",
        "share held",
        false,
        &series,
    )
    .map_err(|e| ExperimentError::Other(e.to_string()))?;
    if outcome.db_objects.len() > 1 {
        let mut by_size = Vec::new();
        for sc in [Scorer::Matching, Scorer::Hybrid] {
            let pts = outcome
                .db_objects
                .iter()
                .enumerate()
                .filter_map(|(d, &n)| summarise(&all, sc, d).roc_auc.map(|a| (n as f64, a)))
                .collect();
            by_size.push((format!("{} ROC AUC", sc.name()), pts));
        }
        let base = summarise(&all, Scorer::Baseline, full)
            .roc_auc
            .unwrap_or(0.5);
        let (lo, hi) = (
            *outcome.db_objects.first().unwrap_or(&1) as f64,
            *outcome.db_objects.last().unwrap_or(&1) as f64,
        );
        by_size.push(("baseline ROC AUC".into(), vec![(lo, base), (hi, base)]));
        crate::plots::write_lines(
            &dir.join("generalisation-db-objects"),
            "New objects: ROC AUC against objects in the database",
            "objects in the database",
            "ROC AUC (held vs not)",
            true,
            &by_size,
        )
        .map_err(|e| ExperimentError::Other(e.to_string()))?;
    }
    let json =
        serde_json::to_vec_pretty(outcome).map_err(|e| ExperimentError::Other(e.to_string()))?;
    graspmatch_geometry::atomic::write_atomic(&dir.join("generalisation.json"), &json)
        .map_err(io)?;
    graspmatch_geometry::atomic::write_atomic(&dir.join("generalisation.md"), md.as_bytes())
        .map_err(io)?;
    Ok(md)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn trial(scene: u32, kind: Kind, score: f64, held: f32) -> Trial {
        Trial {
            object: 0,
            family: "box".into(),
            scene,
            kind,
            pose: ([0.0; 3], [0.0, 0.0, 0.0, 1.0]),
            held,
            ran: true,
            baseline: 1.0 - score,
            known_fraction: 0.5,
            calibrated: None,
            holding: Holding::default(),
            nearby_matching: Some(score),
            scores: vec![GraspScore {
                db_objects: 1,
                matching: score,
                status: Status::Matched,
                hybrid: 0.5 * (score + 1.0 - score),
            }],
        }
    }

    #[test]
    fn top1_takes_the_best_planner_grasp_of_each_scene() {
        let ts = [
            trial(0, Kind::Planner, 0.9, 1.0),
            trial(0, Kind::Planner, 0.2, 0.0),
            trial(0, Kind::Random, 0.99, 0.0), // not a planner grasp: ignored
            trial(1, Kind::Planner, 0.8, 0.0),
            trial(1, Kind::Planner, 0.7, 1.0),
        ];
        let refs: Vec<&Trial> = ts.iter().collect();
        assert_eq!(top1(&refs, |t| Scorer::Matching.of(t, 0)), Some(0.5));
        // The baseline here is 1 - score: it picks the other grasp in each scene.
        assert_eq!(top1(&refs, |t| Scorer::Baseline.of(t, 0)), Some(0.5));
        assert_eq!(top1(&[], |_| 0.0), None);
    }

    /// An outcome of `planner` planner candidates and as many random grasps: the
    /// candidates' alignment with the pads says whether they held, the random grasps'
    /// matching score does.
    fn outcome(planner: usize) -> Outcome {
        let mut trials = Vec::new();
        for i in 0..planner {
            let held = i % 2 == 0;
            let mut t = trial(0, Kind::Planner, 0.5, if held { 1.0 } else { 0.0 });
            t.holding.contact_alignment = if held { 0.95 } else { 0.6 } + 0.001 * i as f32;
            trials.push(t);
        }
        for i in 0..planner.max(20) {
            let held = i % 3 == 0;
            let score = if held { 0.9 } else { 0.2 } - 0.001 * i as f64;
            trials.push(trial(1, Kind::Random, score, if held { 1.0 } else { 0.0 }));
        }
        Outcome {
            trials,
            scenes: 2,
            empty_scenes: Vec::new(),
            db_objects: vec![1],
            config: MatchConfig::default(),
        }
    }

    #[test]
    fn the_screen_reads_the_alignment_and_is_fitted_on_the_planners_candidates() {
        use graspmatch_core::Feature;
        let model = fit_calibration(&outcome(40)).expect("a fit");
        let screen = model.screen.as_deref().expect("a screen");
        assert_eq!(model.fitted_on, 80);
        assert_eq!(screen.fitted_on, 40);
        assert!(screen.features.contains(&Feature::ContactAlignment));
        assert!(!screen.features.contains(&Feature::ObservedWidth));
        assert!(!screen.needs_nearby());
        let w = |c: &graspmatch_core::Calibration, f: Feature| {
            c.features
                .iter()
                .position(|&g| g == f)
                .map(|i| c.weights[i])
        };
        // Fitted on the candidates alone, the alignment is what it learns from.
        let align = w(screen, Feature::ContactAlignment).unwrap_or(0.0);
        assert!(align > 1.0, "alignment weight {align}");
        // Too few candidates to fit: every grasp.
        let few = fit_calibration(&outcome(4)).expect("a fit");
        assert_eq!(few.screen.as_deref().map(|s| s.fitted_on), Some(24));
    }

    #[test]
    fn reliability_bins_count_and_average() {
        let pairs = [
            (0.05, false),
            (0.15, true),
            (0.95, true),
            (1.0, true),
            (0.91, false),
        ];
        let bins = reliability(&pairs);
        assert_eq!(bins.len(), 10);
        assert_eq!(bins[0].count, 1);
        assert_eq!(bins[9].count, 3);
        assert!((bins[9].held - 2.0 / 3.0).abs() < 1e-12);
        assert!((bins[9].mean_score - (0.95 + 1.0 + 0.91) / 3.0).abs() < 1e-12);
        let refs_owned = [
            trial(0, Kind::Planner, 0.9, 1.0),
            trial(0, Kind::Planner, 0.1, 0.0),
        ];
        let refs: Vec<&Trial> = refs_owned.iter().collect();
        let s = summarise(&refs, Scorer::Matching, 0);
        assert_eq!(s.roc_auc, Some(1.0));
        assert!((s.ece.unwrap_or(1.0) - 0.1).abs() < 1e-12);
    }

    #[test]
    fn subsets_are_deterministic_and_sized() {
        let a = object_subset(50, 10, 3);
        assert_eq!(a.len(), 10);
        assert_eq!(a, object_subset(50, 10, 3));
        assert!(a.windows(2).all(|w| w[0] < w[1]));
        assert_eq!(object_subset(5, 10, 3).len(), 5);
    }
}
