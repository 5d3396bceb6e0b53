//! Evaluating given grasps from observations: the pipeline behind `graspmatch evaluate`
//! and the Python package's `Evaluator`.

use std::sync::Arc;

use graspmatch_core::{
    Baseline, Gripper, MatchConfig, MatchMode, Matcher, Neighbour, Pyramid, Status,
};
use graspmatch_db::{Database, LabelSet};
use graspmatch_geometry::Pose;
use graspmatch_sensor::Observations;
use rayon::prelude::*;

use crate::PipelineError;
use crate::settings::{ScoreKind, ScoreRule, config_for_db, score_for_db};
use graspmatch_plan::{Holding, HoldingScene};

/// What an [`Evaluator`] is asked for; every field left `None` takes what the database
/// records (see [`crate::settings`]).
#[derive(Debug, Clone)]
pub struct EvaluatorOptions {
    /// Matching parameters (else the database's, else the default preset).
    pub config: Option<MatchConfig>,
    /// The score to report (else the database's choice).
    pub score: Option<ScoreKind>,
    /// The label set to match with.
    pub labels: LabelSet,
    /// The gripper the caller means: refused when the database was built for another.
    pub gripper: Option<Gripper>,
    /// Pruned (the paper's) or exhaustive matching.
    pub mode: MatchMode,
}

impl Default for EvaluatorOptions {
    fn default() -> Self {
        Self {
            config: None,
            score: None,
            labels: LabelSet::Stored,
            gripper: None,
            mode: MatchMode::Pruned,
        }
    }
}

/// The evaluation of one grasp.
#[derive(Debug, Clone, PartialEq)]
pub struct GraspResult {
    /// The reported score in [0, 1] (the [`ScoreRule`]'s).
    pub score: f64,
    /// The graspable feature score in [0, 1].
    pub matching: f64,
    /// The database-free baseline's score of the same grid, in [0, 1].
    pub baseline: f64,
    /// What the matching score rests on.
    pub status: Status,
    /// Share of the grid's finest cells observed.
    pub known_fraction: f64,
    /// The neighbour pool, nearest first.
    pub neighbours: Vec<Neighbour>,
    /// The mean graspable feature score at the grasp's nearby poses, in [0, 1], when the
    /// score reads it ([`ScoreRule::needs_nearby`]).
    pub nearby_matching: Option<f64>,
}

/// Refuses matching `db` with `config` when `gripper` (the caller's, if given) is not the
/// one the database was built for, or the parameters describe another grid than its.
pub fn check_fits(
    db: &Database,
    config: &MatchConfig,
    gripper: Option<&Gripper>,
) -> Result<(), PipelineError> {
    let meta = db.metadata();
    if let Some(want) = gripper
        && want != &meta.gripper
    {
        return Err(PipelineError::Invalid(format!(
            "{}: built for the gripper '{}', not the '{}' asked for",
            db.path().display(),
            meta.gripper.name,
            want.name
        )));
    }
    let spec = config.spec()?;
    if spec != meta.spec {
        return Err(PipelineError::Invalid(format!(
            "{}: built for a {} m grid at {:?} cells; the matching parameters ask for {} m at {:?}",
            db.path().display(),
            meta.spec.side_m(),
            meta.spec.levels(),
            spec.side_m(),
            spec.levels()
        )));
    }
    Ok(())
}

/// A database with the settings to score grasps against it.
#[derive(Debug, Clone)]
pub struct Evaluator {
    db: Arc<Database>,
    config: MatchConfig,
    rule: ScoreRule,
    asked_score: Option<ScoreKind>,
    labels: LabelSet,
    mode: MatchMode,
}

impl Evaluator {
    /// Settles `options` against `db`: the parameters, the score (a probability needs a
    /// calibrated database), the gripper (must be the database's) and the grid (the
    /// parameters must describe the database's).
    pub fn new(db: Arc<Database>, options: EvaluatorOptions) -> Result<Self, PipelineError> {
        let config = config_for_db(&db, options.config)?;
        check_fits(&db, &config, options.gripper.as_ref())?;
        let rule = ScoreRule::for_db(score_for_db(options.score, &db)?, &db)?;
        // The label set must exist (a physics set needs physics labels).
        db.view_for(options.labels)?;
        Ok(Self {
            db,
            config,
            rule,
            asked_score: options.score,
            labels: options.labels,
            mode: options.mode,
        })
    }

    /// The database.
    pub fn database(&self) -> &Database {
        &self.db
    }

    /// The matching parameters in use.
    pub fn config(&self) -> &MatchConfig {
        &self.config
    }

    /// How the reported score is made.
    pub fn rule(&self) -> &ScoreRule {
        &self.rule
    }

    /// The score asked for when it was made (`None`: the database's choice).
    pub fn asked_score(&self) -> Option<ScoreKind> {
        self.asked_score
    }

    /// A matcher of the database with these settings.
    pub fn matcher(&self) -> Result<Matcher<'_>, PipelineError> {
        Ok(Matcher::new(
            self.db.view_for(self.labels)?,
            self.config.clone(),
            &self.db.metadata().gripper,
        )?)
    }

    /// The grid pyramid of each grasp (`world_from_gripper`), extracted from `obs`.
    pub fn pyramids(
        &self,
        obs: &Observations,
        grasps: &[Pose],
    ) -> Result<Vec<Pyramid>, PipelineError> {
        let spec = &self.db.metadata().spec;
        grasps
            .par_iter()
            .map(|g| Ok(Pyramid::from_finest(spec, obs.extract(g, spec))?))
            .collect()
    }

    /// Scores `grasps` (`world_from_gripper`, the frame of `obs`), in order.
    pub fn evaluate(
        &self,
        obs: &Observations,
        grasps: &[Pose],
    ) -> Result<Vec<GraspResult>, PipelineError> {
        let matcher = self.matcher()?;
        let pyramids = self.pyramids(obs, grasps)?;
        let baseline = Baseline::new(&self.db.metadata().spec, &self.db.metadata().gripper);
        let evals = matcher.evaluate_many(&pyramids, self.mode)?;
        // The grasped objects' weight, when the score reads it: segmenting the view costs
        // more than scoring a few grasps.
        let holdings: Vec<Holding> = if self.rule.needs_scene() {
            let scene = HoldingScene::new(&graspmatch_plan::scene::segment(
                obs,
                &graspmatch_plan::PlanParams::default().segmentation(),
            ));
            let scene = if self.rule.needs_pads() {
                scene.with_unseen(obs)
            } else {
                scene.without_pads()
            };
            let gripper = &self.db.metadata().gripper;
            grasps.iter().map(|g| scene.holding(g, gripper)).collect()
        } else {
            vec![Holding::default(); grasps.len()]
        };
        // The score at each grasp's nearby poses, when the score reads it (that many more
        // matches a grasp).
        let nearby: Vec<Option<f64>> = if self.rule.needs_nearby() {
            grasps
                .par_iter()
                .map(|g| graspmatch_plan::nearby::nearby_matching(obs, &matcher, g, 0..0).map(Some))
                .collect::<Result<_, _>>()?
        } else {
            vec![None; grasps.len()]
        };
        Ok(evals
            .into_iter()
            .zip(&pyramids)
            .zip(holdings.iter().zip(&nearby))
            .map(|((e, q), (h, &n))| {
                let b = baseline.score(q.finest());
                GraspResult {
                    score: self.rule.of(&e, b, h, n.unwrap_or(0.0)),
                    nearby_matching: n,
                    matching: e.score,
                    baseline: b,
                    status: e.status,
                    known_fraction: e.known_fraction,
                    neighbours: e.neighbours,
                }
            })
            .collect())
    }
}
