//! `db calibrate`: the probability that a grasp holds, fitted on training objects (their
//! own grasps left out of matching), optionally with the matching's weights tuned first,
//! written into a copy of the database.

use std::path::PathBuf;

use graspmatch_core::{Calibration, SelectionMap};
use graspmatch_db::Database;
use graspmatch_pipeline::{Progress, Stage};
use graspmatch_plan::{PlanParams, PlanScore};

use super::benchmark::{SceneRequest, collect_scenes};
use super::objects::{Held, test_objects};
use super::{out_dir, write_json, write_text};
use crate::experiments::ExperimentError;
use crate::generalisation::{Outcome, Scorer, ScorerSummary, Trial, fit_calibration, summarise};
use crate::planning::PlanBenchParams;
use crate::tune::{TuneOutcome, TuneParams};

/// What `db calibrate` runs.
#[derive(Debug, Clone)]
pub struct CalibrateRequest {
    /// The database.
    pub db: PathBuf,
    /// Its training meshes (files or folders; each must be one the database was built
    /// from).
    pub objects: Vec<PathBuf>,
    /// The scenes and the matching (the sub-database sizes are not used).
    pub scenes: SceneRequest,
    /// Tune the matching's weights (region, inside weight, pool, neighbour weights) by
    /// cross-validation first.
    pub tune: bool,
    /// Where the tuning's `tuning.{md,json}` go, if anywhere.
    pub tune_report: Option<PathBuf>,
    /// A `calibration.json` (or `generalisation.json`) of an earlier run of the same
    /// scenes whose physics outcomes are reused.
    pub truth_from: Option<PathBuf>,
    /// Where `calibration.json` (the model and every grasp it was fitted on) goes, if
    /// anywhere.
    pub report_dir: Option<PathBuf>,
    /// The calibrated database to write (never one of the inputs).
    pub out: PathBuf,
}

/// What `db calibrate` fitted.
#[derive(Debug, Clone)]
pub struct CalibrateReport {
    /// The model written into the database's build record.
    pub model: Calibration,
    /// Scenes it was fitted on.
    pub scenes: usize,
    /// Its figures on the grasps it was fitted on (an optimistic view).
    pub fit: ScorerSummary,
    /// The tuning, when asked for.
    pub tuning: Option<TuneOutcome>,
    /// The first grasps of the calibration objects' plans the selection map was fitted on.
    pub first_grasps: Vec<FirstGrasp>,
    /// Why no selection map was fitted, when none was (too few first grasps, one outcome,
    /// or no increasing map fits them).
    pub no_selection: Option<String>,
}

/// The first grasp of a plan of a calibration scene.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FirstGrasp {
    /// Its probability by the screen the plan ranked by, in [0, 1].
    pub score: f64,
    /// Whether it held in half its physics trials or more.
    pub held: bool,
}

/// `db calibrate`: fits the model and writes `req.out`, the database with the model (and an
/// adopted tuning's parameters) in its build record.
pub fn calibrate(
    req: &CalibrateRequest,
    progress: &dyn Progress,
) -> Result<CalibrateReport, ExperimentError> {
    let db = Database::open(&req.db)?;
    graspmatch_pipeline::build::refuse_overwriting_input(&req.out, std::slice::from_ref(&req.db))?;
    let base = req.scenes.setting.config_for(&db)?;
    let labels = req.scenes.setting.labels;
    let truth = super::benchmark::read_truth(req.truth_from.as_deref())?;
    let scenes = collect_scenes(
        &db,
        &req.objects,
        Held::MustBeHeld,
        &req.scenes,
        truth.as_ref(),
        // The model it fits reads the nearby score.
        true,
        progress,
    )?;
    let tuning = if req.tune {
        let tp = TuneParams::default();
        let passes = (tp.regions.len() * tp.inside_weights.len() + 1) as u64;
        progress.begin(Stage::MatchingPasses, passes);
        let t = crate::tune::tune(&db, labels, &base, &scenes, &tp, &|| {
            progress.step(Stage::MatchingPasses, None)
        });
        progress.end(Stage::MatchingPasses);
        Some(t?)
    } else {
        None
    };
    let config = tuning
        .as_ref()
        .map_or_else(|| base.clone(), |t| t.config.clone());
    let outcome = crate::generalisation::score_scenes(
        &db,
        labels,
        &config,
        &scenes,
        &[],
        req.scenes.params.seed,
        None,
    )?;
    if let (Some(t), Some(dir)) = (&tuning, &req.tune_report) {
        out_dir(dir)?;
        // The chosen setting's figures as the tuning computed them and as matching with its
        // parameters gives them: the two must agree.
        let refs: Vec<&Trial> = outcome.trials.iter().collect();
        let matched = summarise(&refs, Scorer::Matching, 0);
        let chosen = if t.adopted { t.best } else { 0 };
        let json = serde_json::json!({
            "tuning": t,
            "chosen": chosen,
            "chosen_auc_all": t.tried.get(chosen).map(|s| s.auc_all),
            "matched_auc_all": matched.roc_auc,
        });
        write_json(&dir.join("tuning.json"), &json)?;
        write_text(&dir.join("tuning.md"), &crate::tune::markdown(t))?;
    }
    let model = fit_calibration(&outcome)
        .map_err(|e| ExperimentError::Other(format!("{}: {e}", req.db.display())))?;
    let (selected, first_grasps) = fit_selection(&db, &config, req, &model, progress)?;
    let (selected, no_selection) = match selected {
        Ok(m) => (Some(m), None),
        Err(why) => (None, Some(why)),
    };
    let model = Calibration { selected, ..model };
    let calibrated = Outcome {
        trials: outcome
            .trials
            .iter()
            .map(|t| {
                let mut t = t.clone();
                t.calibrated = Some(model.probability(&t.features()));
                t
            })
            .collect(),
        ..outcome
    };
    let refs: Vec<&Trial> = calibrated.trials.iter().collect();
    let fit = summarise(&refs, Scorer::Calibrated, 0);
    if let Some(dir) = &req.report_dir {
        out_dir(dir)?;
        // The outcome's shape, so that `--truth-from` reads it back.
        let mut json = to_json(&calibrated)?;
        json["model"] = to_json(&model)?;
        json["fit"] = to_json(&fit)?;
        // What the selection map was fitted on: each plan's first grasp, its screen
        // probability and whether it held in half its trials or more.
        json["first_grasps"] = serde_json::Value::Array(
            first_grasps
                .iter()
                .map(|g| serde_json::json!({ "score": g.score, "held": g.held }))
                .collect(),
        );
        write_json(&dir.join("calibration.json"), &json)?;
    }
    let mut build = db.metadata().build.clone();
    if !build.is_object() {
        build = serde_json::json!({ "parts": build });
    }
    build["calibration"] = to_json(&model)?;
    if let Some(t) = &tuning {
        build["matching"] = to_json(&t.config)?;
        build["settings_version"] =
            serde_json::json!(graspmatch_pipeline::settings::SETTINGS_VERSION);
        build["tuning"] = serde_json::json!({
            "adopted": t.adopted,
            "setting": t.tried.get(if t.adopted { t.best } else { 0 }).map(|s| s.label()),
            "cv_tuned": t.cv_tuned,
            "cv_base": t.cv_base,
            "settings_tried": t.tried.len(),
        });
    }
    build["calibration_objects"] = serde_json::json!(req.objects.len());
    // Whether the selection map was fitted (or tried: too few first grasps leave none), so
    // that `db default` can tell a database calibrated before it was.
    build["calibration_first_grasps"] = serde_json::json!(first_grasps.len());
    graspmatch_db::copy_with_build(&db, build, &req.out)?;
    Ok(CalibrateReport {
        model,
        scenes: calibrated.scenes,
        fit,
        tuning,
        first_grasps,
        no_selection,
    })
}

/// Candidates each calibration scene's plan scores (`plan`'s default).
const SELECTION_CANDIDATES: usize = 500;

/// The penalty that keeps a selection map fitted on a hundred first grasps near the
/// identity (the model's own ridge).
const SELECTION_RIDGE: f64 = 1.0;

/// Plans each calibration object (new views of it, its own grasps left out of matching)
/// ranked by `model`, tries each plan's first grasp in physics, and fits the map from its
/// screen probability to whether it held in half its trials or more
/// ([`graspmatch_core::SelectionMap`]): the best of hundreds of candidates is an optimistic
/// estimate. The map, or why the first grasps do not support one (too few, one outcome, not
/// increasing); and the first grasps.
fn fit_selection(
    db: &Database,
    config: &graspmatch_core::MatchConfig,
    req: &CalibrateRequest,
    model: &Calibration,
    progress: &dyn Progress,
) -> Result<(Result<SelectionMap, String>, Vec<FirstGrasp>), ExperimentError> {
    let objects = test_objects(Some(db), &req.objects, Held::MustBeHeld, req.scenes.scale)?;
    let plan_params = PlanParams {
        top_k: 1,
        candidates: SELECTION_CANDIDATES,
        score: PlanScore::Probability,
        calibration: Some(model.clone()),
        // Every scene's best, however unlikely: the map must see the low scores too.
        min_score: 0.0,
        ..PlanParams::default()
    };
    let bench = PlanBenchParams {
        views: req.scenes.params.views,
        clutter_scenes: 0,
        top: 1,
        noise: req.scenes.params.noise,
        seed: req.scenes.params.seed,
        holdable_tries: 0,
        ..PlanBenchParams::default()
    };
    progress.begin(Stage::Scenes, (objects.len() * bench.views.max(1)) as u64);
    let planned = crate::planning::plan_benchmark(
        db,
        req.scenes.setting.labels,
        config,
        &objects,
        &req.scenes.physics,
        &plan_params,
        &bench,
        &|| progress.step(Stage::Scenes, None),
    );
    progress.end(Stage::Scenes);
    let first: Vec<FirstGrasp> = planned?
        .scenes
        .iter()
        .filter_map(|s| s.grasps.first())
        .map(|g| FirstGrasp {
            score: g.score,
            held: g.held_share >= 0.5,
        })
        .collect();
    let pairs: Vec<(f64, bool)> = first.iter().map(|g| (g.score, g.held)).collect();
    let map = SelectionMap::fit(&pairs, SELECTION_RIDGE).map_err(|e| {
        tracing::warn!("no selection map for the planner's first grasps: {e}");
        e.to_string()
    });
    Ok((map, first))
}

fn to_json<T: serde::Serialize>(v: &T) -> Result<serde_json::Value, ExperimentError> {
    serde_json::to_value(v).map_err(|e| ExperimentError::Other(e.to_string()))
}
