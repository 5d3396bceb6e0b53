//! `graspmatch db info | verify | merge | index | calibrate | default`.

use anyhow::bail;
use graspmatch_db::Database;

use crate::cli::{DbCommand, DbMergeArgs};

/// Runs a `db` subcommand.
pub fn run(cmd: DbCommand) -> anyhow::Result<()> {
    match cmd {
        DbCommand::Info { db } => info(&Database::open(&db)?),
        DbCommand::Verify { db } => {
            let d = Database::open(&db)?;
            let n = d.verify_grids()?;
            if let Some(problem) = d.index_problem() {
                bail!("{problem}");
            }
            let index = match d.index() {
                Some(_) => format!(
                    "; its index {} is valid",
                    graspmatch_db::index::index_path(&db).display()
                ),
                None => String::new(),
            };
            println!(
                "{}: ok: {n} entries, {} bytes; every checksum and every grid is valid{index}",
                db.display(),
                d.file_len()
            );
            Ok(())
        }
        DbCommand::Index { db } => {
            let d = Database::open(&db)?;
            let (path, index) = graspmatch_db::index::write_index(&d)?;
            println!(
                "wrote {}: {} entries in {} nodes, {:.1} MB in memory",
                path.display(),
                index.len(),
                index.nodes().len(),
                index.bytes() as f64 / 1e6
            );
            if index.len() < graspmatch_db::index::INDEX_MIN_ENTRIES {
                println!(
                    "note: below {} grids the index seldom pays (same results; measured 0.86-1.28x, docs/matching.md); delete {} to match without it",
                    graspmatch_db::index::INDEX_MIN_ENTRIES,
                    path.display()
                );
            }
            Ok(())
        }
        DbCommand::Merge(args) => merge(args),
        DbCommand::Calibrate(args) => {
            crate::experiment::calibrate(&crate::experiment::calibrate_request(&args)?)
        }
        DbCommand::Default(args) => default_db(&args),
    }
}

fn info(db: &Database) -> anyhow::Result<()> {
    let m = db.metadata();
    let view = db.view()?;
    println!("file          {}", db.path().display());
    println!("format        graspmatch database v{}", db.format_version());
    println!("written by    {}", m.written_by);
    match (db.index(), db.index_problem()) {
        (Some(ix), _) => println!(
            "index         {} ({} nodes, {:.1} MB)",
            graspmatch_db::index::index_path(db.path()).display(),
            ix.nodes().len(),
            ix.bytes() as f64 / 1e6
        ),
        (None, Some(problem)) => println!("index         not used: {problem}"),
        (None, None) => println!("index         none (`graspmatch db index` writes one)"),
    }
    println!(
        "entries       {} ({} bytes, {:.0} bytes/entry)",
        db.len(),
        db.file_len(),
        db.file_len() as f64 / db.len().max(1) as f64
    );
    println!(
        "grid          {} m cube, levels {:?}",
        m.spec.side_m(),
        m.spec.levels()
    );
    println!(
        "gripper       {} (opening {} m, finger length {} m)",
        m.gripper.name, m.gripper.max_opening_m, m.gripper.finger_length_m
    );
    let physics = db.physics_labels()?;
    println!(
        "labels        {}{}",
        m.label_kind,
        match (m.label_kind.as_str(), physics.is_some()) {
            ("physics", _) => " (share of physics trials held)",
            (_, true) => " (the metric's for matching; physics trials stored beside)",
            _ => " (quality metric: energy in [0, 10] is good)",
        }
    );
    let preset = |c: &graspmatch_core::MatchConfig| {
        graspmatch_core::MatchConfig::preset_names()
            .iter()
            .find(|n| graspmatch_core::MatchConfig::preset(n).as_ref() == Some(c))
            .map_or_else(
                || "its own parameters".to_string(),
                |n| format!("preset {n}"),
            )
    };
    match crate::params::load_for_db(
        &crate::cli::ParamsSource {
            preset: None,
            params: None,
        },
        db,
    ) {
        Ok(c) => {
            let tuned = m.build.get("tuning").map_or_else(String::new, |t| {
                format!(
                    " (tuned: {})",
                    t.get("setting").and_then(|v| v.as_str()).unwrap_or("?")
                )
            });
            println!("matching      {}{tuned}", preset(&c));
        }
        Err(e) => println!("matching      unreadable: {e}"),
    }
    match crate::params::calibration_for_db(db) {
        Ok(Some(c)) => {
            println!("calibration   fitted on {} grasps: p = {c}", c.fitted_on);
            if let Some(s) = c.screen.as_deref().filter(|_| c.needs_nearby()) {
                println!("  plan ranks  by p = {s}");
            }
            if let Some(m) = c.selected {
                println!(
                    "  plan reports {m} (fitted on {} first grasps)",
                    m.fitted_on
                );
            }
        }
        Ok(None) => {
            let newer = graspmatch_pipeline::settings::newer_calibration_features(db);
            if newer.is_empty() {
                println!("calibration   none (graspmatch db calibrate)");
            } else {
                println!(
                    "calibration   by a newer version (reads {}): not used by this one",
                    newer.join(", ")
                );
            }
        }
        Err(e) => println!("calibration   unreadable: {e}"),
    }
    let mut held = vec![0usize; m.sources.len()];
    let mut rows = vec![(0usize, 0usize, 0usize); m.sources.len()];
    for e in 0..db.len() {
        let Some(rec) = db.entry(e) else { continue };
        let Some(row) = rows.get_mut(rec.object as usize) else {
            continue;
        };
        if let Some(p) = physics
            && p[e] > 0.5
        {
            held[rec.object as usize] += 1;
        }
        if rec.quality < 0.0 {
            row.2 += 1;
        } else if view.label(e) > 0.5 {
            row.0 += 1;
        } else {
            row.1 += 1;
        }
    }
    let held_col = |n: usize| {
        if physics.is_some() {
            format!(" {n:>6}")
        } else {
            String::new()
        }
    };
    println!(
        "{:<34} {:>6} {:>6} {:>9}{}  digest",
        "object",
        "good",
        "bad",
        "colliding",
        if physics.is_some() { "   held" } else { "" }
    );
    let mut total = (0, 0, 0, 0);
    for ((s, r), h) in m.sources.iter().zip(&rows).zip(&held) {
        println!(
            "{:<34} {:>6} {:>6} {:>9}{}  {}:{}",
            s.name,
            r.0,
            r.1,
            r.2,
            held_col(*h),
            s.hash,
            s.digest
        );
        total = (total.0 + r.0, total.1 + r.1, total.2 + r.2, total.3 + h);
    }
    println!(
        "{:<34} {:>6} {:>6} {:>9}{}",
        "total",
        total.0,
        total.1,
        total.2,
        held_col(total.3)
    );
    if physics.is_some() {
        println!("(good/bad: the stored labels; held: more than half the physics trials held)");
    }
    Ok(())
}

fn merge(args: DbMergeArgs) -> anyhow::Result<()> {
    if args.inputs.is_empty() {
        bail!("db merge needs at least one input database");
    }
    crate::sensor_args::refuse_outputs_over_inputs(&[Some(args.out.as_path())], &args.inputs)?;
    let dbs = args
        .inputs
        .iter()
        .map(|p| Database::open(p))
        .collect::<Result<Vec<_>, _>>()?;
    graspmatch_db::merge(&dbs, &args.out)?;
    let total: usize = dbs.iter().map(Database::len).sum();
    println!(
        "wrote {total} entries from {} databases to {}",
        dbs.len(),
        args.out.display()
    );
    Ok(())
}

/// The cache folder of default databases: `explicit`, else `$GRASPMATCH_CACHE`, else
/// `$XDG_CACHE_HOME/graspmatch`, else `~/.cache/graspmatch`.
pub fn cache_dir(explicit: Option<&std::path::Path>) -> anyhow::Result<std::path::PathBuf> {
    use std::path::PathBuf;
    if let Some(p) = explicit {
        return Ok(p.to_path_buf());
    }
    let env = |k: &str| {
        std::env::var_os(k)
            .filter(|v| !v.is_empty())
            .map(PathBuf::from)
    };
    if let Some(p) = env("GRASPMATCH_CACHE") {
        return Ok(p);
    }
    if let Some(p) = env("XDG_CACHE_HOME") {
        return Ok(p.join("graspmatch"));
    }
    match env("HOME") {
        Some(h) => Ok(h.join(".cache").join("graspmatch")),
        None => bail!("no cache folder: set GRASPMATCH_CACHE or pass --cache"),
    }
}

/// File name of the default database of `gripper` built from `objects` generated objects.
fn default_name(gripper: &str, objects: u64) -> String {
    let safe: String = gripper
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' {
                c
            } else {
                '_'
            }
        })
        .collect();
    format!("default-{safe}-{objects}.gmdb")
}

/// The database `evaluate` and `plan` use: `given`, else the largest default database of
/// the `pr2` gripper in the cache; without either, an error that says how to get one.
pub fn resolve_db(given: Option<&std::path::Path>) -> anyhow::Result<std::path::PathBuf> {
    if let Some(p) = given {
        return Ok(p.to_path_buf());
    }
    let dir = cache_dir(None)?;
    // Physics-labelled before metric-labelled (they measure better), then the largest.
    let best = std::fs::read_dir(&dir)
        .into_iter()
        .flatten()
        .flatten()
        .filter_map(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            let rest = name.strip_prefix("default-pr2-")?.strip_suffix(".gmdb")?;
            let (labels, n) = rest.rsplit_once('-')?;
            let n: u64 = n.parse().ok()?;
            Some(((labels == "physics", n), e.path()))
        })
        .max();
    match best {
        Some((_, p)) => Ok(p),
        None => bail!(
            "no --db given and no default database in {}: build one with `graspmatch db default` \
             (about 25 minutes on 2 cores), or pass --db",
            dir.display()
        ),
    }
}

/// `db default`: builds (or finds) the cached general-purpose database of a gripper.
pub fn default_db(a: &crate::cli::DefaultDbArgs) -> anyhow::Result<()> {
    use crate::cli::LabelsArg;
    if a.objects < 13 || a.objects > 100_000 {
        bail!(
            "--objects must be 13 to 100000 (one of each family at least), got {}",
            a.objects
        );
    }
    crate::gripper_arg::load(&a.gripper)?;
    let dir = cache_dir(a.cache.as_deref())?;
    let mut physics = graspmatch_physics::PhysicsParams::default();
    let mut labels = match a.labels {
        LabelsArg::Metric => "metric",
        _ => "physics",
    }
    .to_string();
    if let Some(n) = a.trials {
        physics.trial.trials = n;
        physics.validate()?;
        // Not the default database: its own name (ranked after the default ones).
        if n != graspmatch_physics::PhysicsParams::default().trial.trials {
            labels.push_str(&format!("-t{n}"));
        }
    }
    let dataset = crate::build_db::read_dataset(a.dataset.as_deref())?;
    if dataset != graspmatch_geometry::dataset::DatasetParams::default() {
        let json = serde_json::to_vec(&dataset)?;
        labels.push_str(&format!(
            "-d{}",
            graspmatch_pipeline::build::mesh_digest(&json)
        ));
    }
    const VIEWS: usize = 2;
    let views = a.views.unwrap_or(VIEWS);
    if !(1..=100).contains(&views) {
        bail!("--views must be 1 to 100, got {views}");
    }
    if views != VIEWS {
        labels.push_str(&format!("-v{views}"));
    }
    let path = dir.join(default_name(&format!("{}-{labels}", a.gripper), a.objects));
    let objects = dir.join(format!("objects-seed1-{}", a.objects));
    if path.exists() && !a.rebuild {
        let db = Database::open(&path)?;
        // Current: the model reads every feature the current fit does, its screen (what
        // `plan` ranks by) every one of them the screen keeps, and the calibration tried to
        // fit what the probability of plan's returned grasps is worth (since stop 38).
        let current = crate::params::calibration_for_db(&db)?.is_some_and(|c| {
            use graspmatch_eval::generalisation::{CALIBRATION_FEATURES, NOT_SCREENED};
            CALIBRATION_FEATURES.iter().all(|f| {
                c.features.contains(f)
                    && (NOT_SCREENED.contains(f) || c.screening().features.contains(f))
            })
        }) && db
            .metadata()
            .build
            .get("calibration_first_grasps")
            .is_some();
        if a.recalibrate {
            drop(db);
            if !objects.is_dir() {
                generate_default_objects(a.objects, &objects)?;
            }
            let fresh = dir.join(format!(
                ".recalibrated-{}",
                default_name(&a.gripper, a.objects)
            ));
            calibrate_default(&path, &objects, a, views, physics, &fresh)?;
            // The index (from 50,000 grids) goes with its database; the grids are the same.
            let fresh_index = graspmatch_db::index::index_path(&fresh);
            if fresh_index.exists() {
                std::fs::rename(&fresh_index, graspmatch_db::index::index_path(&path))
                    .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
            }
            std::fs::rename(&fresh, &path)
                .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
            println!("{}", path.display());
            return Ok(());
        }
        // A database cached by an earlier version keeps its model, which does not read all
        // that the current one does: valid, but it ranks and calibrates worse.
        if !current && graspmatch_pipeline::settings::newer_calibration_features(&db).is_empty() {
            eprintln!(
                "graspmatch db default: {}: calibrated by an earlier version (its model does \
                 not read all the current one does: the object's lever, the score at nearby \
                 poses, the contacts' alignment, the observed width, or its screen that \
                 `plan` ranks by does not read the alignment, or it has no map of what the \
                 probability of `plan`'s returned grasps is worth); --recalibrate fits \
                 the current model in a few minutes (docs/generalisation.md)",
                path.display()
            );
        }
        // The path alone on standard output, so that `--db "$(graspmatch db default)"` works.
        eprintln!("graspmatch db default: {} grids, cached", db.len());
        println!("{}", path.display());
        return Ok(());
    }
    if a.recalibrate {
        bail!(
            "--recalibrate: no cached database {} to calibrate again; run `graspmatch db default` to build it",
            path.display()
        );
    }
    std::fs::create_dir_all(&dir).map_err(|e| anyhow::anyhow!("{}: {e}", dir.display()))?;
    generate_default_objects(a.objects, &objects)?;
    let raw = dir.join(format!(
        ".uncalibrated-{}",
        default_name(&a.gripper, a.objects)
    ));
    eprintln!("graspmatch db default: building {}", raw.display());
    let build = graspmatch_pipeline::build_database(
        &graspmatch_pipeline::BuildRequest {
            files: graspmatch_pipeline::build::collect_meshes(std::slice::from_ref(&objects))?,
            out: raw.clone(),
            gripper: crate::gripper_arg::load(&a.gripper)?,
            config: graspmatch_pipeline::settings::preset(graspmatch_core::DEFAULT_PRESET)?,
            dataset,
            labels: match a.labels {
                LabelsArg::Metric => graspmatch_pipeline::Labels::Metric,
                // Stored first, so that matching uses them.
                _ => graspmatch_pipeline::Labels::Physics,
            },
            physics: Some(physics.clone()),
            scale: 1.0,
            seed: 1,
            score: None,
            shard: None,
        },
        &crate::progress::Bars::default(),
        &crate::build_db::interrupt_flag(),
    )?;
    crate::build_db::print_report(&build, &raw);
    let r = calibrate_default(&raw, &objects, a, views, physics, &path);
    let _ = std::fs::remove_file(&raw);
    r?;
    println!("{}", path.display());
    Ok(())
}

/// Generates `db default`'s `count` objects (seed 1) into `objects`.
fn generate_default_objects(count: u64, objects: &std::path::Path) -> anyhow::Result<()> {
    eprintln!(
        "graspmatch db default: generating {count} objects in {}",
        objects.display()
    );
    crate::objects_cmd::generate(crate::cli::GenerateArgs {
        count,
        first: 0,
        seed: 1,
        out: objects.to_path_buf(),
    })
}

/// Calibrates `db` (built from the generated `objects`) on two objects of each family that
/// it holds (the builder skips objects with no grasp at all), `views` noisy views each, and
/// writes the calibrated database to `out`.
/// Objects of each shape family `db default` fits its calibration on (the first it holds
/// of each): 4 (52 objects, 5,824 grasps) against 2 gave the same ROC AUC on the
/// new-object benchmark (0.935) and a reliability curve twice as close to the diagonal
/// (largest bin gap 0.104 -> 0.048), for about three more minutes of physics once
/// (docs/generalisation.md, "Calibration objects").
const CALIBRATION_OBJECTS_PER_FAMILY: usize = 4;

fn calibrate_default(
    db: &std::path::Path,
    objects: &std::path::Path,
    a: &crate::cli::DefaultDbArgs,
    views: usize,
    physics: graspmatch_physics::PhysicsParams,
    out: &std::path::Path,
) -> anyhow::Result<()> {
    let held: std::collections::HashSet<String> = Database::open(db)?
        .metadata()
        .sources
        .iter()
        .map(|s| s.name.clone())
        .collect();
    let mut per_family: std::collections::HashMap<&str, usize> = Default::default();
    let mut calibration_objects = Vec::new();
    for i in 0..a.objects {
        let family = graspmatch_geometry::generate::Family::ALL[(i % 13) as usize].name();
        let name = format!("gen_{i:05}_{family}.stl");
        let n = per_family.entry(family).or_default();
        if *n < CALIBRATION_OBJECTS_PER_FAMILY && held.contains(&name) {
            *n += 1;
            calibration_objects.push(objects.join(name));
        }
    }
    eprintln!(
        "graspmatch db default: calibrating on {} of its objects (one noisy view each, physics trials)",
        calibration_objects.len()
    );
    crate::experiment::calibrate(&graspmatch_eval::runs::calibrate::CalibrateRequest {
        db: db.to_path_buf(),
        objects: calibration_objects,
        scenes: graspmatch_eval::runs::benchmark::SceneRequest {
            params: graspmatch_eval::generalisation::GeneralisationParams {
                views,
                object_counts: Vec::new(),
                ..Default::default()
            },
            physics,
            ..Default::default()
        },
        tune: a.tune,
        tune_report: None,
        truth_from: None,
        report_dir: None,
        out: out.to_path_buf(),
    })?;
    Ok(())
}
