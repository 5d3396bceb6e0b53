//! `db calibrate`: the probability that a grasp holds, fitted on training objects (their
//! own grasps left out of matching), optionally with the matching's weights tuned first,
//! written into a copy of the database.

use std::path::PathBuf;

use graspmatch_core::Calibration;
use graspmatch_db::Database;
use graspmatch_pipeline::{Progress, Stage};

use super::benchmark::{SceneRequest, collect_scenes};
use super::objects::Held;
use super::{out_dir, write_json, write_text};
use crate::experiments::ExperimentError;
use crate::generalisation::{Outcome, Scorer, ScorerSummary, Trial, fit_calibration, summarise};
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
    graspmatch_db::copy_with_build(&db, build, &req.out)?;
    Ok(CalibrateReport {
        model,
        scenes: calibrated.scenes,
        fit,
        tuning,
    })
}

fn to_json<T: serde::Serialize>(v: &T) -> Result<serde_json::Value, ExperimentError> {
    serde_json::to_value(v).map_err(|e| ExperimentError::Other(e.to_string()))
}
