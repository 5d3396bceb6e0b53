//! `graspmatch experiment ...` and `graspmatch demo`.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, bail};
use glam::Vec3;
use graspmatch_core::MatchMode;
use graspmatch_db::Database;
use graspmatch_eval::experiments::{self, Protocol, SingleViewParams};
use graspmatch_eval::plots::write_lines;
use graspmatch_eval::report::{Report, make_report, markdown, write_atomic, write_reports};
use graspmatch_geometry::Mesh;

use crate::cli::{
    DbSizeArgs, DemoArgs, ExperimentCommand, IdealArgs, MatchLabelsArg, ModeArg, ProtocolArg,
    PruningArgs, SingleViewArgs,
};

fn mode(m: ModeArg) -> MatchMode {
    match m {
        ModeArg::Pruned => MatchMode::Pruned,
        ModeArg::Exhaustive => MatchMode::Exhaustive,
    }
}

fn out_dir(dir: &Path) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).with_context(|| dir.display().to_string())
}

/// Runs an `experiment` subcommand.
pub fn run(cmd: ExperimentCommand) -> anyhow::Result<()> {
    match cmd {
        ExperimentCommand::Ideal(a) => {
            let reports = ideal(&a)?;
            print!("{}", markdown(&reports));
            println!("wrote {}", a.out_dir.join("ideal.md").display());
            Ok(())
        }
        ExperimentCommand::SingleView(a) => {
            let db = Database::open(&a.db)?;
            let meshes = meshes_for(&db, &a.objects, a.scale)?;
            let r = single_view(&db, &a.source, &meshes, &a, &a.out_dir)?;
            write_reports(&a.out_dir, "single-view", std::slice::from_ref(&r), "")?;
            print!("{}", markdown(std::slice::from_ref(&r)));
            println!("wrote {}", a.out_dir.join("single-view.md").display());
            Ok(())
        }
        ExperimentCommand::Generalisation(a) => generalisation(&a),
        ExperimentCommand::Plan(a) => plan_experiment(&a),
        ExperimentCommand::PhysicsExport(a) => physics_export(&a),
        ExperimentCommand::DbSize(a) => db_size(&a),
        ExperimentCommand::Pruning(a) => pruning(&a),
        ExperimentCommand::Labels(a) => {
            let md = labels(&a.db, &a.out_dir)?;
            print!("{md}");
            println!("wrote {}", a.out_dir.join("labels.md").display());
            Ok(())
        }
    }
}

/// Which meshes a benchmark run takes: new to the database, or training objects it holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Held {
    /// Test objects: refused if the database was built from them.
    MustBeNew,
    /// Training objects: refused unless the database was built from them; their own
    /// grasps are left out of matching.
    MustBeHeld,
}

/// The meshes of `paths` as benchmark objects: checked by digest against `db`'s sources
/// (`held` says which way; no check without a database), with their family (from the
/// generated file name, else `ycb`) and density (from the folder's `objects.json`, if any).
pub fn test_objects(
    db: Option<&Database>,
    paths: &[PathBuf],
    held: Held,
    scale: f32,
) -> anyhow::Result<Vec<graspmatch_eval::generalisation::TestObject>> {
    use graspmatch_eval::generalisation::TestObject;
    let sources: &[graspmatch_db::SourceMesh] = db.map_or(&[], |d| &d.metadata().sources);
    let db_path = db.map_or_else(String::new, |d| d.path().display().to_string());
    let mut objects = Vec::new();
    let mut manifests: std::collections::HashMap<PathBuf, _> = Default::default();
    for f in crate::build_db::collect_meshes(paths)? {
        let folder = f.parent().map(Path::to_path_buf).unwrap_or_default();
        if !manifests.contains_key(&folder) {
            let m = graspmatch_geometry::generate::read_manifest(&folder)?;
            manifests.insert(folder.clone(), m);
        }
        let bytes = std::fs::read(&f).with_context(|| f.display().to_string())?;
        let digest = format!("{:08x}", crc32fast::hash(&bytes));
        let index = sources.iter().position(|s| s.digest == digest);
        match (held, index, db.is_some()) {
            (Held::MustBeNew, Some(_), _) => bail!(
                "{}: the database {db_path} was built from this mesh: a test object must be new to it",
                f.display(),
            ),
            (Held::MustBeHeld, None, true) => bail!(
                "{}: not a mesh the database {db_path} was built from (digest differs)",
                f.display(),
            ),
            _ => {}
        }
        let name = f
            .file_name()
            .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
        let family = graspmatch_geometry::generate::Family::from_file_name(&name)
            .map_or("ycb".to_string(), |fam| fam.name().to_string());
        let density_kg_m3 = manifests
            .get(&folder)
            .and_then(|m| m.get(&name))
            .map(|e| e.density_kg_m3);
        objects.push(TestObject {
            name,
            family,
            mesh: Mesh::load(&f, scale)?,
            held_out: index,
            density_kg_m3,
        });
    }
    Ok(objects)
}

/// The benchmark's scenes on `paths` for `db`: meshes checked by digest against the
/// database's sources (`held` says which way), scanned and tried in physics (skipping the
/// grasps `truth` knows), not yet matched; with the benchmark's parameters.
pub fn collect_scenes(
    db: &Database,
    paths: &[PathBuf],
    held: Held,
    object_counts: &[usize],
    a: &crate::cli::SceneArgs,
    truth: Option<&graspmatch_eval::generalisation::KnownTruth>,
) -> anyhow::Result<(
    graspmatch_eval::generalisation::Scenes,
    graspmatch_eval::generalisation::GeneralisationParams,
)> {
    use graspmatch_eval::generalisation::GeneralisationParams;
    let physics = crate::physics_labels::load_params(&a.physics)?;
    let noise = a.noise.model();
    let objects = test_objects(Some(db), paths, held, a.scale)?;
    let params = GeneralisationParams {
        views: a.views,
        planner: a.planner,
        perturbed: a.perturbed,
        random: a.random,
        noise,
        seed: a.seed,
        object_counts: object_counts.to_vec(),
    };
    let bar = crate::progress::bar((objects.len() * a.views.max(1)) as u64, "scenes");
    let scenes = graspmatch_eval::generalisation::collect_scenes(
        &db.metadata().spec,
        &db.metadata().gripper,
        &objects,
        &physics,
        &params,
        truth,
        &|| bar.inc(1),
    )?;
    bar.finish_and_clear();
    Ok((scenes, params))
}

/// The benchmark's scenes on `paths` against `db` (see [`collect_scenes`]), scored with the
/// parameters `a` names (else the database's).
pub fn benchmark_scenes(
    db: &Database,
    paths: &[PathBuf],
    held: Held,
    object_counts: &[usize],
    a: &crate::cli::SceneArgs,
    calibration: Option<&graspmatch_core::Calibration>,
    truth: Option<&graspmatch_eval::generalisation::KnownTruth>,
) -> anyhow::Result<graspmatch_eval::generalisation::Outcome> {
    let matcher = crate::evaluate::open_matcher(db, &a.source, a.match_labels.set(), None)?;
    let (scenes, params) = collect_scenes(db, paths, held, object_counts, a, truth)?;
    Ok(graspmatch_eval::generalisation::score_scenes(
        db,
        a.match_labels.set(),
        matcher.config(),
        &scenes,
        &params.object_counts,
        params.seed,
        calibration,
    )?)
}

/// `experiment generalisation`: the new-object benchmark.
pub fn generalisation(a: &crate::cli::GeneralisationArgs) -> anyhow::Result<()> {
    if let Some(json) = &a.from_json {
        let bytes = std::fs::read(json).with_context(|| json.display().to_string())?;
        let outcome: graspmatch_eval::generalisation::Outcome = serde_json::from_slice(&bytes)
            .map_err(|e| anyhow::anyhow!("{}: not a generalisation report: {e}", json.display()))?;
        let md = graspmatch_eval::generalisation::write_report(&a.out_dir, &outcome)?;
        print!("{md}");
        println!("wrote {}", a.out_dir.join("generalisation.md").display());
        return Ok(());
    }
    let Some(db_path) = &a.db else {
        bail!("--db is needed (or --from-json)");
    };
    let db = Database::open(db_path)?;
    let calibration = crate::params::calibration_for_db(&db)?;
    let truth = match &a.truth_from {
        Some(json) => {
            let bytes = std::fs::read(json).with_context(|| json.display().to_string())?;
            let earlier: graspmatch_eval::generalisation::Outcome = serde_json::from_slice(&bytes)
                .map_err(|e| {
                    anyhow::anyhow!("{}: not a generalisation report: {e}", json.display())
                })?;
            Some(graspmatch_eval::generalisation::KnownTruth::from_trials(
                &earlier.trials,
            ))
        }
        None => None,
    };
    let outcome = benchmark_scenes(
        &db,
        &a.objects,
        Held::MustBeNew,
        &a.object_counts,
        &a.scenes,
        calibration.as_ref(),
        truth.as_ref(),
    )?;
    let md = graspmatch_eval::generalisation::write_report(&a.out_dir, &outcome)?;
    print!("{md}");
    println!("wrote {}", a.out_dir.join("generalisation.md").display());
    Ok(())
}

/// `experiment physics-export`: grasps tried in the rapier trial, with the bodies, for a
/// cross-check in another engine.
pub fn physics_export(a: &crate::cli::PhysicsExportArgs) -> anyhow::Result<()> {
    let gripper = crate::gripper_arg::load(&a.gripper)?;
    let physics = crate::physics_labels::load_params(&a.physics)?;
    let objects = test_objects(None, &a.objects, Held::MustBeNew, a.scale)?;
    let bar = crate::progress::bar(objects.len() as u64, "objects");
    let out = graspmatch_eval::crosscheck::crosscheck(
        &objects,
        &gripper,
        &graspmatch_core::GridSpec::zhang2011(),
        &physics,
        a.per_object,
        a.seed,
        &|| bar.inc(1),
    )?;
    bar.finish_and_clear();
    let json = serde_json::to_vec(&out)?;
    graspmatch_geometry::atomic::write_atomic(&a.out, &json)
        .with_context(|| a.out.display().to_string())?;
    let held = out.grasps.iter().filter(|g| g.rapier == "held").count();
    println!(
        "wrote {} grasps of {} objects ({held} held in rapier) to {}",
        out.grasps.len(),
        out.objects.len(),
        a.out.display()
    );
    Ok(())
}

/// `experiment plan`: the planning benchmark.
pub fn plan_experiment(a: &crate::cli::PlanExperimentArgs) -> anyhow::Result<()> {
    use graspmatch_eval::planning::{PlanBenchParams, plan_benchmark, write_plan_report};
    let db = Database::open(&crate::db_cmd::resolve_db(a.db.as_deref())?)?;
    let matcher = crate::evaluate::open_matcher(&db, &a.source, a.match_labels.set(), None)?;
    let physics = crate::physics_labels::load_params(&a.physics)?;
    let noise = a.noise.model();
    if a.top == 0 || a.candidates == 0 {
        bail!("--top and --candidates must be at least 1");
    }
    let objects = test_objects(Some(&db), &a.objects, Held::MustBeNew, a.scale)?;
    let plan_params = crate::plan_cmd::plan_params(&db, a.score, a.candidates, a.top)?;
    let params = PlanBenchParams {
        views: a.views,
        clutter_scenes: a.clutter,
        top: a.top,
        noise,
        seed: a.seed,
        ..PlanBenchParams::default()
    };
    let bar = crate::progress::bar(
        (objects.len() * a.views.max(1) + a.clutter) as u64,
        "scenes",
    );
    let outcome = plan_benchmark(
        &db,
        a.match_labels.set(),
        matcher.config(),
        &objects,
        &physics,
        &plan_params,
        &params,
        &|| bar.inc(1),
    )?;
    bar.finish_and_clear();
    let md = write_plan_report(&a.out_dir, &outcome)?;
    print!("{md}");
    println!("wrote {}", a.out_dir.join("plan.md").display());
    Ok(())
}

/// `db calibrate`: fits the probability of holding on training objects and writes the
/// database with the model in its build record.
pub fn calibrate(a: &crate::cli::CalibrateArgs) -> anyhow::Result<()> {
    let db = Database::open(&a.db)?;
    crate::build_db::refuse_overwriting_input(&a.out, std::slice::from_ref(&a.db))?;
    let matcher =
        crate::evaluate::open_matcher(&db, &a.scenes.source, a.scenes.match_labels.set(), None)?;
    let base = matcher.config().clone();
    drop(matcher);
    let (scenes, params) = collect_scenes(&db, &a.objects, Held::MustBeHeld, &[], &a.scenes, None)?;
    let labels = a.scenes.match_labels.set();
    let tuning = if a.tune {
        let tp = graspmatch_eval::tune::TuneParams::default();
        let passes = (tp.regions.len() * tp.inside_weights.len() + 1) as u64;
        let bar = crate::progress::bar(passes, "matching passes");
        let t = graspmatch_eval::tune::tune(&db, labels, &base, &scenes, &tp, &|| bar.inc(1))?;
        bar.finish_and_clear();
        Some(t)
    } else {
        None
    };
    let config = tuning
        .as_ref()
        .map_or_else(|| base.clone(), |t| t.config.clone());
    let outcome = graspmatch_eval::generalisation::score_scenes(
        &db,
        labels,
        &config,
        &scenes,
        &[],
        params.seed,
        None,
    )?;
    if let Some(t) = &tuning {
        let md = graspmatch_eval::tune::markdown(t);
        print!("{md}");
        if let Some(dir) = &a.tune_report {
            out_dir(dir)?;
            // The chosen setting's figures as the tuning computed them and as matching
            // with its parameters gives them: the two must agree.
            let refs: Vec<&graspmatch_eval::generalisation::Trial> =
                outcome.trials.iter().collect();
            let matched = graspmatch_eval::generalisation::summarise(
                &refs,
                graspmatch_eval::generalisation::Scorer::Matching,
                0,
            );
            let chosen = if t.adopted { t.best } else { 0 };
            let json = serde_json::json!({
                "tuning": t,
                "chosen": chosen,
                "chosen_auc_all": t.tried[chosen].auc_all,
                "matched_auc_all": matched.roc_auc,
            });
            write_atomic(&dir.join("tuning.json"), &serde_json::to_vec_pretty(&json)?)?;
            write_atomic(&dir.join("tuning.md"), md.as_bytes())?;
        }
    }
    let model = graspmatch_eval::generalisation::fit_calibration(&outcome)
        .with_context(|| a.db.display().to_string())?;
    // The fit's own figures, on the training grasps (an optimistic view).
    let calibrated = graspmatch_eval::generalisation::Outcome {
        trials: outcome
            .trials
            .iter()
            .map(|t| {
                let mut t = t.clone();
                t.calibrated = Some(model.probability(&graspmatch_core::Features {
                    matching: t.full().matching,
                    baseline: t.baseline,
                    known_fraction: t.known_fraction,
                }));
                t
            })
            .collect(),
        ..outcome
    };
    let refs: Vec<&graspmatch_eval::generalisation::Trial> = calibrated.trials.iter().collect();
    let fit = graspmatch_eval::generalisation::summarise(
        &refs,
        graspmatch_eval::generalisation::Scorer::Calibrated,
        0,
    );
    let mut build = db.metadata().build.clone();
    if !build.is_object() {
        build = serde_json::json!({ "parts": build });
    }
    build["calibration"] = serde_json::to_value(&model)?;
    if let Some(t) = &tuning {
        build["matching"] = serde_json::to_value(&t.config)?;
        build["settings_version"] = serde_json::json!(crate::params::SETTINGS_VERSION);
        build["tuning"] = serde_json::json!({
            "adopted": t.adopted,
            "setting": t.tried[if t.adopted { t.best } else { 0 }].label(),
            "cv_tuned": t.cv_tuned,
            "cv_base": t.cv_base,
            "settings_tried": t.tried.len(),
        });
    }
    build["calibration_objects"] = serde_json::json!(a.objects.len());
    graspmatch_db::copy_with_build(&db, build, &a.out)?;
    println!(
        "calibrated on {} grasps of {} scenes: p = sigmoid({:.3} + {:.3} matching + {:.3} baseline + {:.3} known); \
         on them ROC AUC {}, ECE {}",
        model.fitted_on,
        calibrated.scenes,
        model.bias,
        model.weights.first().copied().unwrap_or(0.0),
        model.weights.get(1).copied().unwrap_or(0.0),
        model.weights.get(2).copied().unwrap_or(0.0),
        fit.roc_auc.map_or("n/a".into(), |x| format!("{x:.3}")),
        fit.ece.map_or("n/a".into(), |x| format!("{x:.3}")),
    );
    println!("wrote {}", a.out.display());
    Ok(())
}

/// `experiment labels`: writes `labels.{md,json,png,svg}` into `dir`; returns the Markdown.
pub fn labels(db_path: &Path, dir: &Path) -> anyhow::Result<String> {
    use graspmatch_eval::labels::{LabelPair, agreement, markdown};
    out_dir(dir)?;
    let db = Database::open(db_path)?;
    let Some(physics) = db.physics_labels()? else {
        bail!(
            "{}: no physics labels (label kind {:?}); build it with `build-db --labels both`",
            db_path.display(),
            db.metadata().label_kind
        );
    };
    let pairs: Vec<LabelPair> = (0..db.len())
        .map(|i| {
            let e = db.entry(i).unwrap_or_default();
            LabelPair {
                object: e.object,
                quality: e.quality,
                success: physics[i],
            }
        })
        .collect();
    let all = agreement(&pairs);
    let mut md = String::from(
        "# The quality metric against physics trials

",
    );
    md.push_str(&markdown(
        &format!(
            "All objects ({})",
            db_path.file_name().map_or_else(
                || db_path.display().to_string(),
                |n| n.to_string_lossy().into_owned()
            )
        ),
        &all,
    ));
    md.push_str(
        "\n| object | grasps | metric good | held | agreement |\n|---|---:|---:|---:|---:|\n",
    );
    let mut per_object = Vec::new();
    for (o, src) in db.metadata().sources.iter().enumerate() {
        let mine: Vec<LabelPair> = pairs
            .iter()
            .copied()
            .filter(|p| p.object == o as u32)
            .collect();
        let a = agreement(&mine);
        let free = mine.iter().filter(|p| p.quality >= 0.0);
        let good = free.clone().filter(|p| p.metric_good()).count();
        let held = free.filter(|p| p.held()).count();
        md.push_str(&format!(
            "| {} | {} | {} | {} | {:.1}% |\n",
            src.name,
            mine.len(),
            good,
            held,
            100.0 * a.confusion.agreement()
        ));
        per_object.push(serde_json::json!({"object": src.name, "agreement": a}));
    }
    md.push_str("\n![labels](labels.png)\n");
    graspmatch_eval::plots::write_label_figure(
        &dir.join("labels"),
        "Quality metric against physics trials",
        &pairs,
        &all,
    )?;
    let json = serde_json::json!({
        "database": db_path.display().to_string(),
        "physics": db.metadata().build.get("physics"),
        "all": all,
        "per_object": per_object,
    });
    write_atomic(&dir.join("labels.json"), &serde_json::to_vec_pretty(&json)?)?;
    write_atomic(&dir.join("labels.md"), md.as_bytes())?;
    Ok(md)
}

/// A name for the parameters `source` names, for file names and titles: the preset, or the
/// parameter file's stem; empty for the paper's default.
fn setting_label(source: &crate::cli::ParamsSource) -> String {
    match (&source.preset, &source.params) {
        (Some(p), _) if p.name() != "zhang2011" => p.name().to_string(),
        (_, Some(f)) => f
            .file_stem()
            .map_or_else(String::new, |s| s.to_string_lossy().into_owned()),
        _ => String::new(),
    }
}

/// The parameter label, with the label set when it is not the stored one.
fn run_label(source: &crate::cli::ParamsSource, labels: MatchLabelsArg) -> String {
    let p = setting_label(source);
    let l = match labels {
        MatchLabelsArg::Stored => return p,
        MatchLabelsArg::Metric => "metric-labels",
        MatchLabelsArg::Physics => "physics-labels",
    };
    if p.is_empty() {
        l.into()
    } else {
        format!("{p}-{l}")
    }
}

/// `stem` and `name` marked with the parameter label, if any.
fn suffixed(stem: &str, name: &str, label: &str) -> (String, String) {
    if label.is_empty() {
        (stem.into(), name.into())
    } else {
        (format!("{stem}-{label}"), format!("{name} ({label})"))
    }
}

fn ideal(a: &IdealArgs) -> anyhow::Result<Vec<Report>> {
    out_dir(&a.out_dir)?;
    let db = Database::open(&a.db)?;
    let matcher = crate::evaluate::open_matcher(&db, &a.source, a.match_labels.set(), None)?;
    let label = run_label(&a.source, a.match_labels);
    let queries = a.queries.as_deref().map(Database::open).transpose()?;
    let label = match &queries {
        Some(_) if label.is_empty() => "cross".to_string(),
        Some(_) => format!("{label}-cross"),
        None => label,
    };
    let mut reports = Vec::new();
    for (p, name, stem) in [
        (
            Protocol::LeaveOneGraspOut,
            "ideal grids, leave one grasp out",
            "ideal-grasp-out",
        ),
        (
            Protocol::LeaveOneObjectOut,
            "ideal grids, leave one object out",
            "ideal-object-out",
        ),
    ] {
        let (stem, name) = suffixed(stem, name, &label);
        let (stem, name) = (stem.as_str(), name.as_str());
        if !a.protocol.includes(p) {
            continue;
        }
        let t = Instant::now();
        let records = match &queries {
            None => experiments::ideal(&db, &matcher, p, mode(a.mode), a.stride)?,
            Some(q) => experiments::ideal_cross(
                &db,
                &matcher,
                q,
                a.match_labels.set(),
                p,
                mode(a.mode),
                a.stride,
            )?,
        };
        tracing::info!(
            experiment = name,
            grasps = records.len(),
            seconds = t.elapsed().as_secs_f64(),
            "scored"
        );
        reports.push(make_report(&a.out_dir, stem, name, records, false)?);
    }
    write_reports(&a.out_dir, "ideal", &reports, "")?;
    Ok(reports)
}

/// The meshes of `db`'s sources found among `paths` (by file name, checked by digest).
pub fn meshes_for(
    db: &Database,
    paths: &[PathBuf],
    scale: f32,
) -> anyhow::Result<Vec<Option<Mesh>>> {
    let files = crate::build_db::collect_meshes(paths)?;
    let mut out = Vec::new();
    for s in &db.metadata().sources {
        let Some(f) = files
            .iter()
            .find(|f| f.file_name().is_some_and(|n| n.to_string_lossy() == s.name))
        else {
            eprintln!(
                "graspmatch: no mesh file named {} given: its grasps are not scanned",
                s.name
            );
            out.push(None);
            continue;
        };
        let bytes = std::fs::read(f).with_context(|| f.display().to_string())?;
        if format!("{:08x}", crc32fast::hash(&bytes)) != s.digest {
            bail!(
                "{}: not the file the database was built from (digest differs)",
                f.display()
            );
        }
        out.push(Some(Mesh::load(f, scale)?));
    }
    Ok(out)
}

fn single_view(
    db: &Database,
    source: &crate::cli::ParamsSource,
    meshes: &[Option<Mesh>],
    a: &SingleViewArgs,
    dir: &Path,
) -> anyhow::Result<Report> {
    out_dir(dir)?;
    let matcher = crate::evaluate::open_matcher(db, source, a.match_labels.set(), None)?;
    let params = SingleViewParams {
        views: a.views,
        per_class: a.per_class,
        noise: a.noise.model(),
        seed: a.seed,
        protocol: if a.protocol == ProtocolArg::Grasp {
            Protocol::LeaveOneGraspOut
        } else {
            Protocol::LeaveOneObjectOut
        },
        ..SingleViewParams::default()
    };
    let records = experiments::single_view(db, &matcher, meshes, &params)?;
    if records.is_empty() {
        bail!("no grasp was scanned: are the meshes those of the database?");
    }
    let (stem, name) = suffixed(
        "single-view",
        "single-view scans, leave one object out",
        &run_label(source, a.match_labels),
    );
    Ok(make_report(dir, &stem, &name, records, true)?)
}

fn db_size(a: &DbSizeArgs) -> anyhow::Result<()> {
    out_dir(&a.out_dir)?;
    let db = Database::open(&a.db)?;
    let config = crate::params::load_for_db(&a.source, &db)?;
    let mut sizes = a.sizes.clone();
    if !sizes.contains(&db.len()) {
        sizes.push(db.len());
    }
    sizes.sort_unstable();
    let protocols: Vec<Protocol> = [Protocol::LeaveOneGraspOut, Protocol::LeaveOneObjectOut]
        .into_iter()
        .filter(|&p| a.protocol.includes(p))
        .collect();
    let points = experiments::db_size(&db, &config, &sizes, a.queries, a.seed, &protocols)?;
    let short = |p: Protocol| match p {
        Protocol::LeaveOneGraspOut => "grasp out",
        Protocol::LeaveOneObjectOut => "object out",
    };
    let series = |m: MatchMode,
                  pr: Protocol,
                  f: &dyn Fn(&experiments::SizePoint) -> Option<f64>|
     -> Vec<(f64, f64)> {
        points
            .iter()
            .filter(|p| p.mode == m && p.protocol == pr)
            .filter_map(|p| f(p).map(|y| (p.db_grids as f64, y)))
            .collect()
    };
    let mut accuracy = Vec::new();
    let mut speed = Vec::new();
    for &pr in &protocols {
        for (m, name) in [
            (MatchMode::Pruned, "pruned"),
            (MatchMode::Exhaustive, "exhaustive"),
        ] {
            accuracy.push((
                format!("{name}, {}", short(pr)),
                series(m, pr, &|p| p.roc_auc),
            ));
        }
    }
    // Speed does not depend on the protocol: the first one's.
    for (m, name) in [
        (MatchMode::Pruned, "pruned"),
        (MatchMode::Exhaustive, "exhaustive"),
    ] {
        speed.push((
            name.to_string(),
            series(m, protocols[0], &|p| Some(p.queries_per_s)),
        ));
    }
    write_lines(
        &a.out_dir.join("db-size-accuracy"),
        "accuracy against database size (ideal grids)",
        "database grids",
        "ROC AUC",
        true,
        &accuracy,
    )?;
    write_lines(
        &a.out_dir.join("db-size-speed"),
        "query speed against database size (2 threads)",
        "database grids",
        "queries per second",
        true,
        &speed,
    )?;
    let mut md = String::from(
        "| database grids | protocol | mode | ROC AUC | FP@0.9 | FN@0.9 | no match | queries/s |\n|---|---|---|---|---|---|---|---|\n",
    );
    for p in &points {
        md.push_str(&format!(
            "| {} | {} | {:?} | {} | {:.1} % | {:.1} % | {:.1} % | {:.0} |\n",
            p.db_grids,
            short(p.protocol),
            p.mode,
            p.roc_auc.map_or("n/a".into(), |x| format!("{x:.3}")),
            100.0 * p.fp_at_0_9,
            100.0 * p.fn_at_0_9,
            100.0 * p.no_match_fraction,
            p.queries_per_s
        ));
    }
    write_atomic(
        &a.out_dir.join("db-size.json"),
        &serde_json::to_vec_pretty(&points)?,
    )?;
    write_atomic(&a.out_dir.join("db-size.md"), md.as_bytes())?;
    print!("{md}");
    Ok(())
}

fn pruning(a: &PruningArgs) -> anyhow::Result<()> {
    out_dir(&a.out_dir)?;
    let db = Database::open(&a.db)?;
    let config = crate::params::load_for_db(&a.source, &db)?;
    let rows = experiments::pruning(&db, &config, a.stride)?;
    let mut md = String::from(
        "| setting | ROC AUC pruned | ROC AUC exhaustive | mean abs. score difference | no match | queries/s |\n|---|---|---|---|---|---|\n",
    );
    for r in &rows {
        md.push_str(&format!(
            "| {} | {} | {} | {:.3} | {:.1} % | {:.0} |\n",
            r.setting,
            r.roc_auc_pruned.map_or("n/a".into(), |x| format!("{x:.3}")),
            r.roc_auc_exhaustive
                .map_or("n/a".into(), |x| format!("{x:.3}")),
            r.mean_abs_score_difference,
            100.0 * r.no_match_fraction,
            r.queries_per_s
        ));
    }
    write_atomic(
        &a.out_dir.join("pruning.json"),
        &serde_json::to_vec_pretty(&rows)?,
    )?;
    write_atomic(&a.out_dir.join("pruning.md"), md.as_bytes())?;
    print!("{md}");
    Ok(())
}

/// Household shapes the demo generates (full sizes in metres): boxes, cans, a ball, a
/// bottle with a neck, a jar and a brick.
pub fn household_shapes() -> Vec<(&'static str, Mesh)> {
    let bx = |x: f32, y: f32, z: f32| Mesh::cuboid(Vec3::new(0.5 * x, 0.5 * y, 0.5 * z));
    let cyl = |r: f32, h: f32| Mesh::cylinder(r, h, 48);
    let bottle = {
        let body = cyl(0.032, 0.16);
        let neck = cyl(0.014, 0.06).translated(Vec3::new(0.0, 0.0, 0.11));
        let base = body.vertices.len() as u32;
        let mut m = body;
        m.vertices.extend(&neck.vertices);
        m.triangles
            .extend(neck.triangles.iter().map(|t| t.map(|i| i + base)));
        m
    };
    vec![
        ("tea_box", bx(0.065, 0.13, 0.07)),
        ("juice_box", bx(0.05, 0.09, 0.15)),
        ("soup_can", cyl(0.033, 0.10)),
        ("soda_can", cyl(0.033, 0.122)),
        ("ball", Mesh::sphere(0.036, 3)),
        ("bottle", bottle),
        ("jar", cyl(0.042, 0.09)),
        ("brick", bx(0.04, 0.09, 0.18)),
    ]
}

/// Runs `demo`.
pub fn demo(a: DemoArgs) -> anyhow::Result<()> {
    let started = Instant::now();
    let dir = &a.out_dir;
    let objects = dir.join("objects");
    std::fs::create_dir_all(&objects).with_context(|| objects.display().to_string())?;
    eprintln!(
        "graspmatch demo: generating {} household shapes in {}",
        household_shapes().len(),
        objects.display()
    );
    for (name, mesh) in household_shapes() {
        mesh.write_stl(&objects.join(format!("{name}.stl")))?;
    }
    let db_path = dir.join("demo.gmdb");
    eprintln!(
        "graspmatch demo: building the database {}",
        db_path.display()
    );
    let build = graspmatch_pipeline::build_database(
        &graspmatch_pipeline::BuildRequest {
            files: graspmatch_pipeline::build::collect_meshes(std::slice::from_ref(&objects))?,
            out: db_path.clone(),
            gripper: graspmatch_core::Gripper::pr2(),
            config: graspmatch_pipeline::settings::preset(graspmatch_core::DEFAULT_PRESET)?,
            dataset: graspmatch_geometry::dataset::DatasetParams::default(),
            labels: graspmatch_pipeline::Labels::Both,
            physics: Some(graspmatch_physics::PhysicsParams::default()),
            scale: 1.0,
            seed: a.seed,
            score: None,
            shard: None,
        },
        &crate::progress::Bars::default(),
        &crate::build_db::interrupt_flag(),
    )?;
    crate::build_db::print_report(&build, &db_path);
    let db = Database::open(&db_path)?;
    let meshes = meshes_for(&db, std::slice::from_ref(&objects), 1.0)?;
    let mut reports = Vec::new();
    for preset in [
        crate::cli::PresetArg::Zhang2011,
        crate::cli::PresetArg::RelaxedSymmetric,
    ] {
        let source = crate::cli::ParamsSource {
            preset: Some(preset),
            params: None,
        };
        let preset = preset.name();
        eprintln!("graspmatch demo: experiment ideal (both protocols), parameters {preset}");
        reports.extend(ideal(&IdealArgs {
            db: db_path.clone(),
            protocol: ProtocolArg::Both,
            mode: ModeArg::Pruned,
            stride: 1,
            queries: None,
            out_dir: dir.clone(),
            match_labels: MatchLabelsArg::Stored,
            source: source.clone(),
        })?);
        eprintln!(
            "graspmatch demo: experiment single-view (3 scans an object), parameters {preset}"
        );
        let sv = SingleViewArgs {
            db: db_path.clone(),
            objects: vec![objects.clone()],
            scale: 1.0,
            views: 3,
            per_class: 8,
            noise: crate::cli::NoiseArg::Kinect,
            seed: a.seed,
            protocol: ProtocolArg::Object,
            out_dir: dir.clone(),
            match_labels: MatchLabelsArg::Stored,
            source,
        };
        reports.push(single_view(&db, &sv.source, &meshes, &sv, dir)?);
    }
    eprintln!("graspmatch demo: experiment labels (quality metric against physics trials)");
    let label_md = labels(&db_path, dir)?;
    // Real use: objects the database never held (one generated object of each family),
    // one noisy view each, grasps from the planner, perturbed and random, physics as truth.
    let test = dir.join("test-objects");
    eprintln!(
        "graspmatch demo: experiment generalisation (13 new objects, one view each, physics trials)"
    );
    graspmatch_geometry::generate::write_set(
        &test,
        a.seed.wrapping_add(1),
        0,
        13,
        &|| {},
        &std::sync::atomic::AtomicBool::new(false),
    )?;
    let scenes = crate::cli::SceneArgs {
        scale: 1.0,
        views: 1,
        planner: 24,
        perturbed: 8,
        random: 8,
        noise: crate::cli::NoiseArg::Kinect,
        seed: a.seed,
        physics: crate::cli::PhysicsArgs {
            file: None,
            trials: None,
        },
        match_labels: MatchLabelsArg::Stored,
        source: crate::cli::ParamsSource {
            preset: None,
            params: None,
        },
    };
    let outcome = benchmark_scenes(&db, &[test], Held::MustBeNew, &[], &scenes, None, None)?;
    graspmatch_eval::generalisation::write_report(dir, &outcome)?;
    write_reports(
        dir,
        "summary",
        &reports,
        &format!(
            "The objects are generated shapes (`objects/`); the database is `demo.gmdb`, built with `--labels both`.\n\n{}",
            label_md.replace("# The quality metric", "## The quality metric")
        ),
    )?;
    println!();
    print!("{}", markdown(&reports));
    let confusion = label_md
        .lines()
        .skip_while(|l| !l.starts_with("| metric"))
        .take_while(|l| l.starts_with('|'))
        .collect::<Vec<_>>()
        .join("\n");
    println!("\nquality metric against physics trials (labels.md):\n{confusion}");
    println!(
        "\nnew objects, one noisy view, physics as the truth ({} scenes, {} grasps; generalisation.md):\n{}",
        outcome.scenes,
        outcome.trials.len(),
        graspmatch_eval::generalisation::headline(&outcome)
    );
    println!(
        "\ngraspmatch demo: done in {:.0} s; report, plots and summary in {}/ (summary.md, summary.json, *.png, *.svg)",
        started.elapsed().as_secs_f64(),
        dir.display()
    );
    Ok(())
}
