//! `graspmatch build-db`: object meshes to a feature database.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::bail;
use graspmatch_geometry::dataset::DatasetParams;

use crate::cli::{BuildDbArgs, LabelsArg};
use crate::physics_labels::load_params;
use crate::progress;

/// Every mesh `paths` names: files as given, folders as their mesh files sorted by name.
pub fn collect_meshes(paths: &[PathBuf]) -> anyhow::Result<Vec<PathBuf>> {
    Ok(graspmatch_pipeline::build::collect_meshes(paths)?)
}

/// The process's Ctrl-C flag, set by the first interrupt (the handler is installed once,
/// at the first call; later calls share the flag); a second interrupt ends the process at
/// once with status 130. Pipelines stop when it is raised and write nothing; `main` then
/// exits with status 130.
pub fn interrupt_flag() -> Arc<AtomicBool> {
    static FLAG: std::sync::OnceLock<Arc<AtomicBool>> = std::sync::OnceLock::new();
    FLAG.get_or_init(|| {
        let flag = Arc::new(AtomicBool::new(false));
        let f = flag.clone();
        let _ = ctrlc::set_handler(move || {
            if f.swap(true, Ordering::SeqCst) {
                std::process::exit(130);
            }
        });
        flag
    })
    .clone()
}

/// Whether Ctrl-C was pressed (with the handler of [`interrupt_flag`] installed).
pub fn was_interrupted() -> bool {
    interrupt_flag().load(Ordering::SeqCst)
}

/// The dataset parameters of `path` (validated, errors naming the file), else the defaults.
pub fn read_dataset(path: Option<&std::path::Path>) -> anyhow::Result<DatasetParams> {
    match path {
        Some(path) => crate::params::read_toml::<DatasetParams>(path, "dataset parameters")?
            .validated()
            .map_err(|e| anyhow::anyhow!("{}: {e}", path.display())),
        None => Ok(DatasetParams::default()),
    }
}

fn dataset_params(args: &BuildDbArgs) -> anyhow::Result<DatasetParams> {
    let mut p = read_dataset(args.dataset.as_deref())?;
    if args.no_support_plane {
        p.support_plane = false;
    }
    if let Some(n) = args.good {
        p.good_per_object = n;
    }
    if let Some(n) = args.bad {
        p.bad_per_object = n;
    }
    if let Some(n) = args.colliding {
        p.colliding_per_object = n;
    }
    if let Some(n) = args.max_candidates {
        p.max_candidates = n;
    }
    if let Some(n) = args.refine_steps {
        p.refine.steps = n;
    }
    p.validated().map_err(|e| match &args.dataset {
        Some(path) => anyhow::anyhow!("{}: {e}", path.display()),
        None => anyhow::anyhow!("{e}"),
    })
}

/// Runs `build-db`: the pipeline's [`graspmatch_pipeline::build_database`] with progress
/// bars and Ctrl-C, then the table of objects.
pub fn run(args: BuildDbArgs) -> anyhow::Result<()> {
    use graspmatch_pipeline::{BuildRequest, Labels};
    let config = crate::params::load(&args.source)?;
    let gripper = crate::gripper_arg::load(&args.gripper)?;
    let dataset = dataset_params(&args)?;
    let physics = (args.labels != LabelsArg::Metric)
        .then(|| load_params(&args.physics))
        .transpose()?;
    let mut files = collect_meshes(&args.objects)?;
    if let Some(shard) = args.shard {
        let range = shard.range(files.len());
        if range.is_empty() {
            bail!(
                "--shard {shard}: {} mesh files make fewer than {} shards; this one has none",
                files.len(),
                shard.count
            );
        }
        files = files[range].to_vec();
    }
    let req = BuildRequest {
        files,
        out: args.out.clone(),
        gripper,
        config,
        dataset,
        labels: match args.labels {
            LabelsArg::Metric => Labels::Metric,
            LabelsArg::Physics => Labels::Physics,
            LabelsArg::Both => Labels::Both,
        },
        physics,
        scale: args.scale,
        seed: args.seed,
        score: args.score.map(Into::into),
        shard: args.shard.map(|s| (s.index, s.count)),
    };
    let interrupted = interrupt_flag();
    let r = graspmatch_pipeline::build_database(&req, &progress::Bars::default(), &interrupted)?;
    print_report(&r, &args.out);
    Ok(())
}

/// Prints what a build made: skipped objects (standard error), the table of objects and
/// the time it took.
pub fn print_report(r: &graspmatch_pipeline::BuildReport, out: &Path) {
    for (name, why) in &r.skipped {
        eprintln!("graspmatch: skipped {name}: {why}");
    }
    if r.physics.is_some() {
        println!(
            "{:<34} {:>6} {:>6} {:>9} {:>10} {:>7}",
            "object", "good", "bad", "colliding", "candidates", "held"
        );
        for o in &r.objects {
            println!(
                "{:<34} {:>6} {:>6} {:>9} {:>10} {:>7.1}",
                o.name, o.good, o.bad, o.colliding, o.candidates, o.held
            );
        }
    } else {
        println!(
            "{:<34} {:>6} {:>6} {:>9} {:>10}",
            "object", "good", "bad", "colliding", "candidates"
        );
        for o in &r.objects {
            println!(
                "{:<34} {:>6} {:>6} {:>9} {:>10}",
                o.name, o.good, o.bad, o.colliding, o.candidates
            );
        }
    }
    let threads = rayon::current_num_threads() as f64;
    println!(
        "wrote {} grids from {} objects to {} in {:.1} s: {:.0} grids/s on {} threads",
        r.grids,
        r.objects.len(),
        out.display(),
        r.total.as_secs_f64(),
        r.grids as f64 / r.total.as_secs_f64(),
        threads
    );
    let t = r.timings;
    println!(
        "time (summed over threads): setup {:.1} s, sampling {:.1} s, quality {:.1} s, voxelisation {:.1} s; writing {:.2} s",
        t.setup.as_secs_f64(),
        t.sampling.as_secs_f64(),
        t.quality.as_secs_f64(),
        t.voxelisation.as_secs_f64(),
        r.writing.as_secs_f64()
    );
    if let Some(t) = &r.physics {
        println!(
            "physics: {} trials in {:.1} s ({:.1} ms a trial on one thread, {:.0} trials/s); decompositions {:.1} s",
            t.trial_count,
            t.wall.as_secs_f64(),
            1e3 * t.trials.as_secs_f64() / t.trial_count.max(1) as f64,
            t.trial_count as f64 / t.wall.as_secs_f64().max(1e-9),
            t.decomposition.as_secs_f64()
        );
    }
}
