//! Planning grasps on a scene with an evaluator's settings: the pipeline behind
//! `graspmatch plan` and the Python package's `Evaluator.plan`.

use graspmatch_db::Database;
use graspmatch_plan::{Plan, PlanError, PlanParams, PlanScore};
use graspmatch_sensor::Observations;

use crate::settings::{ScoreKind, calibration_for_db};
use crate::{Evaluator, PipelineError};

/// The planning parameters for `db` ranking by `score`: the planner's defaults, with the
/// database's calibration and, for a calibrated probability (the only score whose
/// threshold means the same on every database), its default minimum.
pub fn plan_params(
    db: &Database,
    score: ScoreKind,
    candidates: usize,
    top: usize,
) -> Result<PlanParams, PipelineError> {
    let score = match score {
        ScoreKind::Matching => PlanScore::Matching,
        ScoreKind::Hybrid => PlanScore::Hybrid,
        ScoreKind::Probability => PlanScore::Probability,
    };
    let calibration = calibration_for_db(db)?;
    let min_score = if score == PlanScore::Probability && calibration.is_some() {
        graspmatch_plan::DEFAULT_MIN_PROBABILITY
    } else {
        0.0
    };
    Ok(PlanParams {
        top_k: top,
        candidates,
        score,
        calibration,
        min_score,
        ..PlanParams::default()
    })
}

impl Evaluator {
    /// Plans grasps on the objects of `obs` with these settings (`params` from
    /// [`plan_params`], adjusted by the caller): the best first, or
    /// [`PlanError::NoGrasp`] with the reason for each object.
    pub fn plan(&self, obs: &Observations, params: &PlanParams) -> Result<Plan, PlanOrPipeline> {
        let matcher = self.matcher()?;
        Ok(graspmatch_plan::plan(
            obs,
            &matcher,
            &self.database().metadata().gripper,
            params,
        )?)
    }
}

/// Why [`Evaluator::plan`] returned no plan: the planner's reason (kept whole, so that a
/// caller can list the refusals), or the settings'.
#[derive(Debug, thiserror::Error)]
pub enum PlanOrPipeline {
    /// The planner found nothing (or failed).
    #[error(transparent)]
    Plan(#[from] PlanError),
    /// The settings could not be used.
    #[error(transparent)]
    Pipeline(#[from] PipelineError),
}
