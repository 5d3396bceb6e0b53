//! `graspmatch evaluate`: grasps in, one score per grasp out.

use graspmatch_core::{MatchMode, Matcher};
use graspmatch_db::Database;

use crate::cli::{EvaluateArgs, ModeArg};
use crate::grasps_io::{ScoreRecord, ScoresFile, read_grasps, write_json_out};

/// Opens `db` and makes a matcher with the parameters `source` names (or the database's)
/// and the label set `labels`, refusing a gripper other than `gripper` when one is asked for.
pub fn open_matcher<'a>(
    db: &'a Database,
    source: &crate::cli::ParamsSource,
    labels: graspmatch_db::LabelSet,
    gripper: Option<&str>,
) -> anyhow::Result<Matcher<'a>> {
    let config = crate::params::load_for_db(source, db)?;
    let want = gripper.map(crate::gripper_arg::load).transpose()?;
    graspmatch_pipeline::evaluate::check_fits(db, &config, want.as_ref())?;
    Ok(Matcher::new(
        db.view_for(labels)?,
        config,
        &db.metadata().gripper,
    )?)
}

/// Runs `evaluate`: the pipeline's [`graspmatch_pipeline::Evaluator`] on the grasps file
/// and the sensor data, the scores file written.
pub fn run(args: EvaluateArgs) -> anyhow::Result<()> {
    use graspmatch_pipeline::{Evaluator, EvaluatorOptions};
    let mut inputs = args.sensor.files();
    inputs.push(args.grasps.clone());
    inputs.extend(args.db.clone());
    inputs.extend(args.source.params.clone());
    crate::sensor_args::refuse_outputs_over_inputs(&[args.out.as_deref()], &inputs)?;
    let db = Database::open(&crate::db_cmd::resolve_db(args.db.as_deref())?)?;
    if let Some(problem) = db.index_problem() {
        tracing::warn!("{problem}; matching without the index (same results, slower)");
    }
    let config = if args.source.params.is_some() || args.source.preset.is_some() {
        Some(crate::params::load(&args.source)?)
    } else {
        None
    };
    let gripper = args
        .gripper
        .as_deref()
        .map(crate::gripper_arg::load)
        .transpose()?;
    let evaluator = Evaluator::new(
        std::sync::Arc::new(db),
        EvaluatorOptions {
            config,
            score: args.score.map(Into::into),
            labels: args.match_labels.set(),
            gripper,
            mode: match args.mode {
                ModeArg::Pruned => MatchMode::Pruned,
                ModeArg::Exhaustive => MatchMode::Exhaustive,
            },
        },
    )?;
    let grasps = read_grasps(&args.grasps)?;
    let obs = args.sensor.load()?;
    let poses: Vec<_> = grasps.iter().map(|g| g.pose).collect();
    let results = evaluator.evaluate(&obs, &poses)?;
    let file = ScoresFile {
        scores: grasps
            .iter()
            .zip(&results)
            .map(|(g, r)| ScoreRecord {
                id: g.id.clone(),
                score: r.score,
                baseline: Some(r.baseline),
                status: r.status,
                known_fraction: r.known_fraction,
                neighbours: r.neighbours.len(),
                nearby_matching: r.nearby_matching,
            })
            .collect(),
    };
    write_json_out(args.out.as_deref(), &file)
}
