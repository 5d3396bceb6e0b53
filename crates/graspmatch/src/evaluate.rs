//! `graspmatch evaluate`: grasps in, one score per grasp out.

use anyhow::bail;
use graspmatch_core::{Evaluation, GridSpec, MatchMode, Matcher, Pyramid};
use graspmatch_db::Database;
use graspmatch_sensor::Observations;
use rayon::prelude::*;

use crate::cli::{EvaluateArgs, ModeArg};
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

/// Scores of `grasps` from `obs` with `matcher`.
pub fn score(
    obs: &Observations,
    grasps: &[Grasp],
    matcher: &Matcher<'_>,
    mode: MatchMode,
) -> anyhow::Result<Vec<Evaluation>> {
    let spec = matcher.database().spec().clone();
    let p = pyramids(obs, grasps, &spec)?;
    Ok(matcher.evaluate_many(&p, mode)?)
}

/// The scores file of `evals`.
pub fn scores_file(grasps: &[Grasp], evals: &[Evaluation]) -> ScoresFile {
    ScoresFile {
        scores: grasps
            .iter()
            .zip(evals)
            .map(|(g, e)| ScoreRecord {
                id: g.id.clone(),
                score: e.score,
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
    let db = Database::open(&args.db)?;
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
    let evals = score(&obs, &grasps, &matcher, mode)?;
    write_json_out(args.out.as_deref(), &scores_file(&grasps, &evals))
}
