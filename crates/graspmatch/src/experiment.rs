//! `graspmatch experiment ...`, `db calibrate` and `demo`: arguments turned into the
//! requests of `graspmatch_eval::runs`, whose results are printed here.

use anyhow::Context;
use graspmatch_core::MatchMode;
use graspmatch_db::Database;
use graspmatch_eval::experiments::Protocol;
use graspmatch_eval::report::{markdown, write_reports};
use graspmatch_eval::runs::benchmark::{
    GeneralisationRequest, PhysicsExportRequest, PlanBenchRequest, SceneRequest,
};
use graspmatch_eval::runs::calibrate::CalibrateRequest;
use graspmatch_eval::runs::paper::{
    DbSizeRequest, IdealRequest, PruningRequest, SingleViewRequest,
};
use graspmatch_eval::runs::{self, MatchSetting};

use crate::cli::{
    DemoArgs, ExperimentCommand, MatchLabelsArg, ModeArg, ParamsSource, ProtocolArg, SceneArgs,
};
use crate::progress::Bars;

fn mode(m: ModeArg) -> MatchMode {
    match m {
        ModeArg::Pruned => MatchMode::Pruned,
        ModeArg::Exhaustive => MatchMode::Exhaustive,
    }
}

fn protocols(p: ProtocolArg) -> Vec<Protocol> {
    [Protocol::LeaveOneGraspOut, Protocol::LeaveOneObjectOut]
        .into_iter()
        .filter(|&x| p.includes(x))
        .collect()
}

fn protocol(p: ProtocolArg) -> Protocol {
    if p == ProtocolArg::Grasp {
        Protocol::LeaveOneGraspOut
    } else {
        Protocol::LeaveOneObjectOut
    }
}

/// A name for the parameters `source` names, for file names and titles: the preset, or the
/// parameter file's stem; empty for the paper's default.
fn setting_tag(source: &ParamsSource) -> String {
    match (&source.preset, &source.params) {
        (Some(p), _) if p.name() != "zhang2011" => p.name().to_string(),
        (_, Some(f)) => f
            .file_stem()
            .map_or_else(String::new, |s| s.to_string_lossy().into_owned()),
        _ => String::new(),
    }
}

/// The matching `source` and `labels` name (the database's parameters when `source` names
/// none).
pub fn setting(source: &ParamsSource, labels: MatchLabelsArg) -> anyhow::Result<MatchSetting> {
    let config = if source.params.is_some() || source.preset.is_some() {
        Some(crate::params::load(source)?)
    } else {
        None
    };
    Ok(MatchSetting {
        config,
        labels: labels.set(),
        tag: setting_tag(source),
    })
}

/// The benchmark scenes `a` describes, with sub-databases of `object_counts` objects.
pub fn scene_request(a: &SceneArgs, object_counts: &[usize]) -> anyhow::Result<SceneRequest> {
    Ok(SceneRequest {
        scale: a.scale,
        params: graspmatch_eval::generalisation::GeneralisationParams {
            views: a.views,
            planner: a.planner,
            perturbed: a.perturbed,
            random: a.random,
            noise: a.noise.model(),
            seed: a.seed,
            object_counts: object_counts.to_vec(),
        },
        physics: crate::physics_labels::load_params(&a.physics)?,
        setting: setting(&a.source, a.match_labels)?,
    })
}

fn wrote(dir: &std::path::Path, file: &str) {
    println!("wrote {}", dir.join(file).display());
}

/// Runs an `experiment` subcommand.
pub fn run(cmd: ExperimentCommand) -> anyhow::Result<()> {
    match cmd {
        ExperimentCommand::Ideal(a) => {
            let reports = runs::paper::ideal(&IdealRequest {
                db: a.db.clone(),
                queries: a.queries.clone(),
                protocols: protocols(a.protocol),
                mode: mode(a.mode),
                stride: a.stride,
                setting: setting(&a.source, a.match_labels)?,
                out_dir: a.out_dir.clone(),
            })?;
            print!("{}", markdown(&reports));
            wrote(&a.out_dir, "ideal.md");
        }
        ExperimentCommand::SingleView(a) => {
            let db = Database::open(&a.db)?;
            let meshes = runs::objects::meshes_for(&db, &a.objects, a.scale)?;
            for (s, m) in db.metadata().sources.iter().zip(&meshes) {
                if m.is_none() {
                    eprintln!(
                        "graspmatch: no mesh file named {} given: its grasps are not scanned",
                        s.name
                    );
                }
            }
            let r = runs::paper::single_view(
                &db,
                &meshes,
                &SingleViewRequest {
                    views: a.views,
                    per_class: a.per_class,
                    noise: a.noise.model(),
                    seed: a.seed,
                    protocol: protocol(a.protocol),
                    setting: setting(&a.source, a.match_labels)?,
                    out_dir: a.out_dir.clone(),
                },
            )?;
            write_reports(&a.out_dir, "single-view", std::slice::from_ref(&r), "")
                .with_context(|| a.out_dir.display().to_string())?;
            print!("{}", markdown(std::slice::from_ref(&r)));
            wrote(&a.out_dir, "single-view.md");
        }
        ExperimentCommand::Generalisation(a) => {
            let md = match (&a.from_json, &a.db) {
                (Some(json), _) => {
                    runs::benchmark::generalisation_report_from_json(json, &a.out_dir)?
                }
                (None, Some(db)) => {
                    runs::benchmark::generalisation(
                        &GeneralisationRequest {
                            db: db.clone(),
                            objects: a.objects.clone(),
                            scenes: scene_request(&a.scenes, &a.object_counts)?,
                            truth_from: a.truth_from.clone(),
                            out_dir: a.out_dir.clone(),
                        },
                        &Bars::default(),
                    )?
                    .markdown
                }
                (None, None) => anyhow::bail!("--db is needed (or --from-json)"),
            };
            print!("{md}");
            wrote(&a.out_dir, "generalisation.md");
        }
        ExperimentCommand::Plan(a) => {
            let run = runs::benchmark::plan_benchmark(
                &PlanBenchRequest {
                    db: crate::db_cmd::resolve_db(a.db.as_deref())?,
                    objects: a.objects.clone(),
                    scale: a.scale,
                    setting: setting(&a.source, a.match_labels)?,
                    score: a.score.map(Into::into),
                    candidates: a.candidates,
                    bench: graspmatch_eval::planning::PlanBenchParams {
                        views: a.views,
                        clutter_scenes: a.clutter,
                        holdable_tries: a.holdable_tries,
                        save_scenes: a.save_scenes.clone(),
                        top: a.top,
                        noise: a.noise.model(),
                        seed: a.seed,
                        resting: a.resting.into(),
                        ..Default::default()
                    },
                    physics: crate::physics_labels::load_params(&a.physics)?,
                    out_dir: a.out_dir.clone(),
                },
                &Bars::default(),
            )?;
            print!("{}", run.markdown);
            wrote(&a.out_dir, "plan.md");
        }
        ExperimentCommand::PhysicsExport(a) => {
            let out = runs::benchmark::physics_export(
                &PhysicsExportRequest {
                    objects: a.objects.clone(),
                    scale: a.scale,
                    gripper: crate::gripper_arg::load(&a.gripper)?,
                    physics: crate::physics_labels::load_params(&a.physics)?,
                    per_object: a.per_object,
                    seed: a.seed,
                    out: a.out.clone(),
                },
                &Bars::default(),
            )?;
            let held = out.grasps.iter().filter(|g| g.rapier == "held").count();
            println!(
                "wrote {} grasps of {} objects ({held} held in rapier) to {}",
                out.grasps.len(),
                out.objects.len(),
                a.out.display()
            );
        }
        ExperimentCommand::DbSize(a) => {
            let r = runs::paper::db_size(&DbSizeRequest {
                db: a.db.clone(),
                sizes: a.sizes.clone(),
                queries: a.queries,
                seed: a.seed,
                protocols: protocols(a.protocol),
                setting: setting(&a.source, MatchLabelsArg::Stored)?,
                out_dir: a.out_dir.clone(),
            })?;
            print!("{}", r.markdown);
        }
        ExperimentCommand::Pruning(a) => {
            let r = runs::paper::pruning(&PruningRequest {
                db: a.db.clone(),
                stride: a.stride,
                setting: setting(&a.source, MatchLabelsArg::Stored)?,
                out_dir: a.out_dir.clone(),
            })?;
            print!("{}", r.markdown);
        }
        ExperimentCommand::Labels(a) => {
            let r = runs::label_report::labels(&a.db, &a.out_dir)?;
            print!("{}", r.markdown);
            wrote(&a.out_dir, "labels.md");
        }
    }
    Ok(())
}

/// Runs `db calibrate` on `req`, printing the model and its figures.
pub fn calibrate(req: &CalibrateRequest) -> anyhow::Result<()> {
    let r = runs::calibrate::calibrate(req, &Bars::default())?;
    if let Some(t) = &r.tuning {
        print!("{}", graspmatch_eval::tune::markdown(t));
    }
    println!(
        "calibrated on {} grasps of {} scenes: p = {}; on them ROC AUC {}, ECE {}",
        r.model.fitted_on,
        r.scenes,
        r.model,
        r.fit.roc_auc.map_or("n/a".into(), |x| format!("{x:.3}")),
        r.fit.ece.map_or("n/a".into(), |x| format!("{x:.3}")),
    );
    let held = r.first_grasps.iter().filter(|g| g.held).count();
    match (r.model.selected, &r.no_selection) {
        (Some(m), _) => println!(
            "the first grasps of {} plans of the calibration objects held in {held}: plan \
             reports its grasps' probability through {m}",
            r.first_grasps.len()
        ),
        (None, why) => println!(
            "the first grasps of {} plans of the calibration objects held in {held}: no map of \
             what plan's probability is worth ({}); it reports the screen's",
            r.first_grasps.len(),
            why.as_deref().unwrap_or("not fitted")
        ),
    }
    println!("wrote {}", req.out.display());
    Ok(())
}

/// The request of `db calibrate`'s arguments.
pub fn calibrate_request(a: &crate::cli::CalibrateArgs) -> anyhow::Result<CalibrateRequest> {
    Ok(CalibrateRequest {
        db: a.db.clone(),
        objects: a.objects.clone(),
        scenes: scene_request(&a.scenes, &[])?,
        tune: a.tune,
        tune_report: a.tune_report.clone(),
        truth_from: a.truth_from.clone(),
        report_dir: a.report_dir.clone(),
        out: a.out.clone(),
    })
}

/// Runs `demo`.
pub fn demo(a: DemoArgs) -> anyhow::Result<()> {
    let started = std::time::Instant::now();
    let r = runs::demo::demo(
        &runs::demo::DemoRequest {
            out_dir: a.out_dir.clone(),
            seed: a.seed,
            quick: a.quick,
        },
        &Bars::default(),
        &crate::build_db::interrupt_flag(),
    )?;
    crate::build_db::print_report(&r.build, &r.db);
    println!();
    print!("{}", markdown(&r.reports));
    println!(
        "\nquality metric against physics trials (labels.md):\n{}",
        graspmatch_eval::labels::confusion_table(&r.labels.all.confusion).trim_end()
    );
    println!(
        "\nnew objects, one noisy view, physics as the truth ({} scenes, {} grasps; generalisation.md):\n{}",
        r.generalisation.scenes,
        r.generalisation.trials.len(),
        graspmatch_eval::generalisation::headline(&r.generalisation)
    );
    println!(
        "\ngraspmatch demo: done in {:.0} s; report, plots and summary in {}/ (summary.md, summary.json, *.png, *.svg)",
        started.elapsed().as_secs_f64(),
        a.out_dir.display()
    );
    Ok(())
}
