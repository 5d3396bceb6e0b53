//! `graspmatch evaluate`: grasps in, one score per grasp out.

use anyhow::bail;
use graspmatch_core::{Evaluation, GridSpec, MatchMode, Matcher, Pyramid};
use graspmatch_db::Database;
use graspmatch_sensor::Observations;
use rayon::prelude::*;

use crate::cli::{EvaluateArgs, ModeArg, ScoreArg};
use crate::grasps_io::{Grasp, ScoreRecord, ScoresFile, read_grasps, write_json_out};

/// The grid pyramid of each grasp, extracted from `obs`, in parallel.
pub fn pyramids(
    obs: &Observations,
    grasps: &[Grasp],
    spec: &GridSpec,
) -> anyhow::Result<Vec<Pyramid>> {
    grasps
        .par_iter()
        .map(|g| Ok(Pyramid::from_finest(spec, obs.extract(&g.pose, spec))?))
        .collect()
}

/// Scores of `grasps` from `obs` with `matcher`, and the baseline's score of each grid.
pub fn score(
    obs: &Observations,
    grasps: &[Grasp],
    matcher: &Matcher<'_>,
    gripper: &graspmatch_core::Gripper,
    mode: MatchMode,
) -> anyhow::Result<(Vec<Evaluation>, Vec<f64>)> {
    let spec = matcher.database().spec().clone();
    let p = pyramids(obs, grasps, &spec)?;
    let baseline = graspmatch_core::Baseline::new(&spec, gripper);
    let base = p.iter().map(|q| baseline.score(q.finest())).collect();
    Ok((matcher.evaluate_many(&p, mode)?, base))
}

/// What a scores file's `score` is.
#[derive(Debug, Clone)]
pub enum Written {
    /// The graspable feature score.
    Matching,
    /// The mean of it and the baseline's.
    Hybrid,
    /// The calibrated probability of holding.
    Probability(graspmatch_core::Calibration),
}

impl Written {
    /// What `score` names for `db` (its calibration read when asked for).
    pub fn for_db(score: ScoreArg, db: &Database) -> anyhow::Result<Self> {
        Ok(match score {
            ScoreArg::Matching => Written::Matching,
            ScoreArg::Hybrid => Written::Hybrid,
            ScoreArg::Probability => match crate::params::calibration_for_db(db)? {
                Some(c) => Written::Probability(c),
                None => bail!("{}: not calibrated", db.path().display()),
            },
        })
    }

    /// The score of evaluation `e` whose baseline score is `b`.
    pub fn of(&self, e: &Evaluation, b: f64) -> f64 {
        match self {
            Written::Matching => e.score,
            Written::Hybrid => graspmatch_core::hybrid_score(e.score, b),
            Written::Probability(c) => c.probability(&graspmatch_core::Features {
                matching: e.score,
                baseline: b,
                known_fraction: e.known_fraction,
            }),
        }
    }
}

/// The scores file of `evals` and the baseline scores `base`, each `score` as `written`.
pub fn scores_file(
    grasps: &[Grasp],
    evals: &[Evaluation],
    base: &[f64],
    written: &Written,
) -> ScoresFile {
    ScoresFile {
        scores: grasps
            .iter()
            .zip(evals)
            .zip(base)
            .map(|((g, e), &b)| ScoreRecord {
                id: g.id.clone(),
                score: written.of(e, b),
                baseline: Some(b),
                status: e.status,
                known_fraction: e.known_fraction,
                neighbours: e.neighbours.len(),
            })
            .collect(),
    }
}

/// Opens `db` and makes a matcher with the parameters `source` names (or the database's)
/// and the label set `labels`, refusing a gripper other than `gripper` when one is asked for.
pub fn open_matcher<'a>(
    db: &'a Database,
    source: &crate::cli::ParamsSource,
    labels: graspmatch_db::LabelSet,
    gripper: Option<&str>,
) -> anyhow::Result<Matcher<'a>> {
    let config = crate::params::load_for_db(source, db)?;
    let meta = db.metadata();
    if let Some(g) = gripper {
        let want = crate::gripper_arg::load(g)?;
        if want != meta.gripper {
            bail!(
                "{}: built for the gripper '{}', not the '{}' asked for",
                db.path().display(),
                meta.gripper.name,
                want.name
            );
        }
    }
    let spec = config.spec()?;
    if spec != meta.spec {
        bail!(
            "{}: built for a {} m grid at {:?} cells; the matching parameters ask for {} m at {:?}",
            db.path().display(),
            meta.spec.side_m(),
            meta.spec.levels(),
            spec.side_m(),
            spec.levels()
        );
    }
    Ok(Matcher::new(db.view_for(labels)?, config, &meta.gripper)?)
}

/// Runs `evaluate`.
pub fn run(args: EvaluateArgs) -> anyhow::Result<()> {
    let db = Database::open(&crate::db_cmd::resolve_db(args.db.as_deref())?)?;
    let matcher = open_matcher(
        &db,
        &args.source,
        args.match_labels.set(),
        args.gripper.as_deref(),
    )?;
    let grasps = read_grasps(&args.grasps)?;
    let obs = args.sensor.load()?;
    let mode = match args.mode {
        ModeArg::Pruned => MatchMode::Pruned,
        ModeArg::Exhaustive => MatchMode::Exhaustive,
    };
    let (evals, base) = score(&obs, &grasps, &matcher, &db.metadata().gripper, mode)?;
    write_json_out(
        args.out.as_deref(),
        &scores_file(
            &grasps,
            &evals,
            &base,
            &Written::for_db(crate::params::score_for_db(args.score, &db)?, &db)?,
        ),
    )
}
