//! The benchmarks of real use: objects the database never held, one noisy view, grasps
//! from a sampler that is not the database's own, physics as the truth
//! (`experiment generalisation`, `experiment plan`), and the export of rapier trials for a
//! cross-check in another engine (`experiment physics-export`).

use std::path::{Path, PathBuf};

use graspmatch_core::{Calibration, Gripper};
use graspmatch_db::Database;
use graspmatch_physics::PhysicsParams;
use graspmatch_pipeline::{Progress, ScoreKind, Stage};

use super::MatchSetting;
use super::objects::{Held, test_objects};
use crate::crosscheck::CrossCheck;
use crate::experiments::ExperimentError;
use crate::generalisation::{GeneralisationParams, KnownTruth, Outcome, Scenes};
use crate::planning::{PlanBenchParams, PlanOutcome};

/// The scenes of a benchmark and how they are scored.
#[derive(Debug, Clone)]
pub struct SceneRequest {
    /// Factor from the meshes' units to metres.
    pub scale: f32,
    /// Views per object, grasps per scene, noise, seed and sub-database sizes.
    pub params: GeneralisationParams,
    /// The physics trial that is the truth.
    pub physics: PhysicsParams,
    /// The matching.
    pub setting: MatchSetting,
}

impl Default for SceneRequest {
    fn default() -> Self {
        Self {
            scale: 1.0,
            params: GeneralisationParams::default(),
            physics: PhysicsParams::default(),
            setting: MatchSetting::default(),
        }
    }
}

/// The benchmark's scenes of the meshes `paths` for `db`: meshes checked by digest against
/// the database's sources (`held` says which way), scanned and tried in physics (skipping
/// the grasps `truth` knows), not yet matched; with the benchmark's parameters, and with
/// `nearby` the grids at each grasp's nearby poses.
pub fn collect_scenes(
    db: &Database,
    paths: &[PathBuf],
    held: Held,
    req: &SceneRequest,
    truth: Option<&KnownTruth>,
    nearby: bool,
    progress: &dyn Progress,
) -> Result<Scenes, ExperimentError> {
    req.physics.validate()?;
    let objects = test_objects(Some(db), paths, held, req.scale)?;
    let params = &req.params;
    progress.begin(Stage::Scenes, (objects.len() * params.views.max(1)) as u64);
    let scenes = crate::generalisation::collect_scenes(
        &db.metadata().spec,
        &db.metadata().gripper,
        &objects,
        &req.physics,
        params,
        truth,
        nearby,
        &|| progress.step(Stage::Scenes, None),
    );
    progress.end(Stage::Scenes);
    scenes
}

/// The benchmark's scenes of `paths` against `db` (see [`collect_scenes`]), scored with
/// `req`'s matching (on the whole database and on sub-databases of
/// `req.params.object_counts` objects), and with the probability of `calibration` when
/// given.
pub fn benchmark_scenes(
    db: &Database,
    paths: &[PathBuf],
    held: Held,
    req: &SceneRequest,
    calibration: Option<&Calibration>,
    truth: Option<&KnownTruth>,
    progress: &dyn Progress,
) -> Result<Outcome, ExperimentError> {
    let config = req.setting.config_for(db)?;
    let nearby = calibration.is_some_and(|c| c.needs_nearby());
    let scenes = collect_scenes(db, paths, held, req, truth, nearby, progress)?;
    crate::generalisation::score_scenes(
        db,
        req.setting.labels,
        &config,
        &scenes,
        &req.params.object_counts,
        req.params.seed,
        calibration,
    )
}

/// The physics outcomes of an earlier report (`generalisation.json` or
/// `calibration.json`), when one is named.
pub fn read_truth(json: Option<&Path>) -> Result<Option<KnownTruth>, ExperimentError> {
    Ok(json
        .map(read_outcome)
        .transpose()?
        .map(|earlier| KnownTruth::from_trials(&earlier.trials)))
}

/// A `generalisation.json` an earlier run wrote, read back.
pub fn read_outcome(json: &Path) -> Result<Outcome, ExperimentError> {
    let bytes = std::fs::read(json).map_err(ExperimentError::io(json))?;
    serde_json::from_slice(&bytes).map_err(|e| {
        ExperimentError::Other(format!(
            "{}: not a generalisation report: {e}",
            json.display()
        ))
    })
}

/// What `experiment generalisation` runs.
#[derive(Debug, Clone)]
pub struct GeneralisationRequest {
    /// The database (it must not hold the test objects: checked by file digest).
    pub db: PathBuf,
    /// Test meshes (files or folders).
    pub objects: Vec<PathBuf>,
    /// The scenes, the matching and the sub-database sizes.
    pub scenes: SceneRequest,
    /// A `generalisation.json` of an earlier run of the same scenes whose physics outcomes
    /// are reused (grasps found there by scene and exact pose are not tried again).
    pub truth_from: Option<PathBuf>,
    /// Where `generalisation.{md,json}` and the plots go.
    pub out_dir: PathBuf,
}

/// What a benchmark run found, with the report it wrote.
#[derive(Debug, Clone)]
pub struct BenchmarkRun<T> {
    /// The outcome (every trial).
    pub outcome: T,
    /// The Markdown report written.
    pub markdown: String,
}

/// `experiment generalisation`: the new-object benchmark, scored with the database's
/// calibration when it has one; writes the report into `req.out_dir`.
pub fn generalisation(
    req: &GeneralisationRequest,
    progress: &dyn Progress,
) -> Result<BenchmarkRun<Outcome>, ExperimentError> {
    let db = Database::open(&req.db)?;
    let calibration = graspmatch_pipeline::settings::calibration_for_db(&db)?;
    let truth = read_truth(req.truth_from.as_deref())?;
    let outcome = benchmark_scenes(
        &db,
        &req.objects,
        Held::MustBeNew,
        &req.scenes,
        calibration.as_ref(),
        truth.as_ref(),
        progress,
    )?;
    let markdown = crate::generalisation::write_report(&req.out_dir, &outcome)?;
    Ok(BenchmarkRun { outcome, markdown })
}

/// The report of an earlier `generalisation.json` written again into `out_dir`, running
/// nothing; returns the Markdown.
pub fn generalisation_report_from_json(
    json: &Path,
    out_dir: &Path,
) -> Result<String, ExperimentError> {
    let outcome = read_outcome(json)?;
    crate::generalisation::write_report(out_dir, &outcome)
}

/// What `experiment plan` runs.
#[derive(Debug, Clone)]
pub struct PlanBenchRequest {
    /// The database (it must not hold the test objects).
    pub db: PathBuf,
    /// Test meshes (files or folders).
    pub objects: Vec<PathBuf>,
    /// Factor from the meshes' units to metres.
    pub scale: f32,
    /// The matching.
    pub setting: MatchSetting,
    /// The ranking score asked for (`None`: the database's,
    /// [`graspmatch_pipeline::settings::plan_score_for_db`]).
    pub score: Option<ScoreKind>,
    /// Candidates the planner scores per scene.
    pub candidates: usize,
    /// Scenes, clutter, grasps executed per scene, noise and seed.
    pub bench: PlanBenchParams,
    /// The physics trial that is the truth.
    pub physics: PhysicsParams,
    /// Where `plan.{md,json}` go.
    pub out_dir: PathBuf,
}

/// `experiment plan`: the planning benchmark; writes its report into `req.out_dir`.
pub fn plan_benchmark(
    req: &PlanBenchRequest,
    progress: &dyn Progress,
) -> Result<BenchmarkRun<PlanOutcome>, ExperimentError> {
    if req.bench.top == 0 || req.candidates == 0 {
        return Err(ExperimentError::Other(
            "the grasps executed per scene and the candidates must be at least 1".into(),
        ));
    }
    req.physics.validate()?;
    let db = Database::open(&req.db)?;
    let config = req.setting.config_for(&db)?;
    let objects = test_objects(Some(&db), &req.objects, Held::MustBeNew, req.scale)?;
    let kind = graspmatch_pipeline::settings::plan_score_for_db(req.score, &db)?;
    let plan_params = graspmatch_pipeline::plan_params(&db, kind, req.candidates, req.bench.top)?;
    progress.begin(
        Stage::Scenes,
        (objects.len() * req.bench.views.max(1) + req.bench.clutter_scenes) as u64,
    );
    let outcome = crate::planning::plan_benchmark(
        &db,
        req.setting.labels,
        &config,
        &objects,
        &req.physics,
        &plan_params,
        &req.bench,
        &|| progress.step(Stage::Scenes, None),
    );
    progress.end(Stage::Scenes);
    let outcome = outcome?;
    let markdown = crate::planning::write_plan_report(&req.out_dir, &outcome)?;
    Ok(BenchmarkRun { outcome, markdown })
}

/// What `experiment physics-export` runs.
#[derive(Debug, Clone)]
pub struct PhysicsExportRequest {
    /// Meshes (files or folders).
    pub objects: Vec<PathBuf>,
    /// Factor from the meshes' units to metres.
    pub scale: f32,
    /// The gripper.
    pub gripper: Gripper,
    /// The rapier trial.
    pub physics: PhysicsParams,
    /// Grasps tried per object.
    pub per_object: usize,
    /// Seed of the views, the grasps and the trials.
    pub seed: u64,
    /// The JSON file to write.
    pub out: PathBuf,
}

/// `experiment physics-export`: grasps tried in the rapier trial, with the bodies, written
/// to `req.out` for a cross-check in another engine.
pub fn physics_export(
    req: &PhysicsExportRequest,
    progress: &dyn Progress,
) -> Result<CrossCheck, ExperimentError> {
    req.physics.validate()?;
    req.gripper.validate()?;
    let objects = test_objects(None, &req.objects, Held::MustBeNew, req.scale)?;
    progress.begin(Stage::Objects, objects.len() as u64);
    let out = crate::crosscheck::crosscheck(
        &objects,
        &req.gripper,
        &graspmatch_core::GridSpec::zhang2011(),
        &req.physics,
        req.per_object,
        req.seed,
        &|| progress.step(Stage::Objects, None),
    );
    progress.end(Stage::Objects);
    let out = out?;
    let json = serde_json::to_vec(&out)
        .map_err(|e| ExperimentError::Other(format!("{}: {e}", req.out.display())))?;
    crate::report::write_atomic(&req.out, &json).map_err(ExperimentError::io(&req.out))?;
    Ok(out)
}
