//! `graspmatch build-db`: object meshes to a feature database.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use anyhow::{Context, bail};
use graspmatch_core::GridDatabase;
use graspmatch_db::{DbMetadata, EntryMeta, SourceMesh};
use graspmatch_geometry::dataset::{DatasetParams, ObjectDataset, Timings, build_object};
use graspmatch_geometry::{GeometryError, Mesh};
use rayon::prelude::*;

use crate::cli::{BuildDbArgs, LabelsArg};
use crate::physics_labels::{PhysicsTimings, label_datasets, load_params};
use crate::progress;

/// Mesh file extensions a folder is searched for.
const MESH_EXTENSIONS: [&str; 3] = ["stl", "obj", "ply"];

/// Every mesh `paths` names: files as given, folders as their mesh files sorted by name.
pub fn collect_meshes(paths: &[PathBuf]) -> anyhow::Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    for p in paths {
        let meta = std::fs::metadata(p).with_context(|| p.display().to_string())?;
        if meta.is_dir() {
            let mut found: Vec<PathBuf> = std::fs::read_dir(p)
                .with_context(|| p.display().to_string())?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|f| {
                    f.extension().is_some_and(|e| {
                        MESH_EXTENSIONS.contains(&e.to_string_lossy().to_ascii_lowercase().as_str())
                    })
                })
                .collect();
            found.sort();
            if found.is_empty() {
                bail!("{}: no .stl, .obj or .ply file in this folder", p.display());
            }
            out.extend(found);
        } else {
            out.push(p.clone());
        }
    }
    let mut seen = std::collections::HashSet::new();
    out.retain(|p| seen.insert(p.canonicalize().unwrap_or_else(|_| p.clone())));
    Ok(out)
}

/// A Ctrl-C flag, set by the first interrupt; later interrupts end the process at once.
pub fn interrupt_flag() -> Arc<AtomicBool> {
    let flag = Arc::new(AtomicBool::new(false));
    let f = flag.clone();
    let _ = ctrlc::set_handler(move || {
        if f.swap(true, Ordering::SeqCst) {
            std::process::exit(130);
        }
        eprintln!("graspmatch: interrupted, stopping (nothing will be written)");
    });
    flag
}

fn dataset_params(args: &BuildDbArgs) -> anyhow::Result<DatasetParams> {
    let mut p = match &args.dataset {
        Some(path) => crate::params::read_toml(path, "dataset parameters")?,
        None => DatasetParams::default(),
    };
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
    Ok(p)
}

enum Outcome {
    Built(ObjectDataset),
    Skipped(String),
}

/// Runs `build-db`.
pub fn run(args: BuildDbArgs) -> anyhow::Result<()> {
    if args.score == Some(crate::cli::ScoreArg::Probability) {
        bail!(
            "--score probability: a calibration is fitted after the build (graspmatch db calibrate)"
        );
    }
    let config = crate::params::load(&args.source)?;
    let spec = config.spec()?;
    let gripper = crate::gripper_arg::load(&args.gripper)?;
    let params = dataset_params(&args)?;
    let physics = (args.labels != LabelsArg::Metric)
        .then(|| load_params(&args.physics))
        .transpose()?;
    if physics.is_some() && !params.support_plane {
        bail!(
            "--labels physics and both need the support plane: the trials lift the object off it (drop --no-support-plane)"
        );
    }
    if !(args.scale.is_finite() && args.scale > 0.0) {
        bail!("--scale must be a positive number, got {}", args.scale);
    }
    let mut files = collect_meshes(&args.objects)?;
    refuse_overwriting_input(&args.out, &files)?;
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
    let interrupted = interrupt_flag();
    let started = Instant::now();

    // Read and hash every file first: a missing or unreadable file fails before any work.
    let mut sources = Vec::with_capacity(files.len());
    for f in &files {
        let bytes = std::fs::read(f).with_context(|| f.display().to_string())?;
        sources.push(SourceMesh {
            name: f.file_name().map_or_else(
                || f.display().to_string(),
                |n| n.to_string_lossy().into_owned(),
            ),
            digest: format!("{:08x}", crc32fast::hash(&bytes)),
            hash: "crc32".into(),
        });
    }
    let meshes: Vec<Mesh> = files
        .par_iter()
        .map(|f| Mesh::load(f, args.scale))
        .collect::<Result<_, GeometryError>>()?;

    let pb = progress::bar(files.len() as u64, "objects");
    let outcomes: Vec<Outcome> = meshes
        .par_iter()
        .zip(&sources)
        .map(|(mesh, src)| {
            if interrupted.load(Ordering::SeqCst) {
                return Ok(Outcome::Skipped("interrupted".into()));
            }
            let seed = object_seed(args.seed, src);
            let r = build_object(mesh, &gripper, &spec, &params, seed, &interrupted);
            pb.inc(1);
            pb.set_message(src.name.clone());
            Ok(match r {
                Ok(d) if d.samples.is_empty() => Outcome::Skipped("no grasp found".into()),
                Ok(d) => Outcome::Built(d),
                Err(GeometryError::InvalidMesh(why)) => Outcome::Skipped(why),
                Err(GeometryError::Interrupted) => Outcome::Skipped("interrupted".into()),
                Err(e) => return Err(e),
            })
        })
        .collect::<Result<_, GeometryError>>()?;
    pb.finish_and_clear();
    if interrupted.load(Ordering::SeqCst) {
        bail!("interrupted: {} was not written", args.out.display());
    }

    // Physics trials over every kept grasp of every built object.
    let mut physics_labels = None;
    let mut physics_timings = PhysicsTimings::default();
    if let Some(pp) = &physics {
        // Generated objects' densities from their folder's manifest (objects.json).
        let mut manifests = std::collections::HashMap::new();
        let mut densities = Vec::new();
        let mut seeds = Vec::new();
        let built: Vec<(&Mesh, &ObjectDataset)> = outcomes
            .iter()
            .zip(&meshes)
            .zip(&files)
            .zip(&sources)
            .filter_map(|(((o, m), f), src)| match o {
                Outcome::Built(d) => Some((m, d, f, src)),
                Outcome::Skipped(_) => None,
            })
            .map(|(m, d, f, src)| {
                seeds.push(object_seed(args.seed, src));
                let folder = f.parent().map(Path::to_path_buf).unwrap_or_default();
                let manifest = manifests.entry(folder.clone()).or_insert_with(|| {
                    graspmatch_geometry::generate::read_manifest(&folder).unwrap_or_default()
                });
                let name = f.file_name().map(|n| n.to_string_lossy().into_owned());
                densities.push(name.and_then(|n| manifest.get(&n)).map(|e| e.density_kg_m3));
                (m, d)
            })
            .collect();
        let (labels, t) = label_datasets(&built, &densities, &seeds, &gripper, pp, &interrupted)?;
        physics_labels = Some(labels.into_iter());
        physics_timings = t;
    }

    let mut grids = GridDatabase::new(spec.clone());
    let mut entries = Vec::new();
    let mut physics_values: Vec<f32> = Vec::new();
    let mut kept_sources = Vec::new();
    let mut timings = Timings::default();
    let mut rows = Vec::new();
    for (outcome, src) in outcomes.into_iter().zip(sources) {
        match outcome {
            Outcome::Skipped(why) => {
                eprintln!("graspmatch: skipped {}: {why}", src.name);
            }
            Outcome::Built(d) => {
                let object = kept_sources.len() as u32;
                timings += d.timings;
                let (mut good, mut bad, mut col) = (0, 0, 0);
                let object_physics = physics_labels.as_mut().and_then(|it| it.next());
                let mut held = 0.0f32;
                for (i, s) in d.samples.iter().enumerate() {
                    let metric = if s.quality.is_good() { 1.0 } else { 0.0 };
                    let success = object_physics.as_ref().map(|p| p[i].success());
                    if let Some(v) = success {
                        physics_values.push(v);
                        held += v;
                    }
                    let label = match (args.labels, success) {
                        (LabelsArg::Physics, Some(v)) => v,
                        _ => metric,
                    };
                    match (s.quality.energy < 0.0, s.quality.is_good()) {
                        (true, _) => col += 1,
                        (false, true) => good += 1,
                        (false, false) => bad += 1,
                    }
                    grids.push(&s.pyramid, label)?;
                    let p = s.object_from_gripper;
                    entries.push(EntryMeta {
                        object,
                        stable_pose: s.stable_pose,
                        position: p.translation.to_array(),
                        orientation: p.rotation.to_array(),
                        quality: s.quality.energy,
                    });
                }
                rows.push((src.name.clone(), good, bad, col, d.candidates, held));
                kept_sources.push(src);
            }
        }
    }
    if grids.is_empty() {
        bail!("no object gave a grasp: nothing to write");
    }
    let mut meta = DbMetadata::new(spec, gripper);
    meta.label_kind = match args.labels {
        LabelsArg::Metric => "metric",
        LabelsArg::Physics => "physics",
        LabelsArg::Both => "both",
    }
    .into();
    meta.sources = kept_sources;
    meta.written_by = format!("graspmatch {}", env!("CARGO_PKG_VERSION"));
    meta.build = serde_json::json!({
        "seed": args.seed,
        "scale": args.scale,
        "dataset": params,
        "matching": config,
        "score": match (args.score, args.labels) {
            (Some(crate::cli::ScoreArg::Matching), _) | (None, LabelsArg::Physics) => "matching",
            _ => "hybrid",
        },
        "settings_version": crate::params::SETTINGS_VERSION,
        "physics": physics,
    });
    if let Some(shard) = args.shard {
        // `db merge` of every shard, in order, drops this and writes the whole build's file.
        meta.build["shard"] = serde_json::json!({ "index": shard.index, "count": shard.count });
    }
    let t = Instant::now();
    graspmatch_db::write_with_physics(
        &args.out,
        &grids,
        &entries,
        &meta,
        physics.is_some().then_some(&physics_values[..]),
    )?;
    let writing = t.elapsed();
    let total = started.elapsed();

    if physics.is_some() {
        println!(
            "{:<34} {:>6} {:>6} {:>9} {:>10} {:>7}",
            "object", "good", "bad", "colliding", "candidates", "held"
        );
        for (name, g, b, c, n, h) in &rows {
            println!("{name:<34} {g:>6} {b:>6} {c:>9} {n:>10} {h:>7.1}");
        }
    } else {
        println!(
            "{:<34} {:>6} {:>6} {:>9} {:>10}",
            "object", "good", "bad", "colliding", "candidates"
        );
        for (name, g, b, c, n, _) in &rows {
            println!("{name:<34} {g:>6} {b:>6} {c:>9} {n:>10}");
        }
    }
    let threads = rayon::current_num_threads() as f64;
    println!(
        "wrote {} grids from {} objects to {} in {:.1} s: {:.0} grids/s on {} threads",
        grids.len(),
        rows.len(),
        args.out.display(),
        total.as_secs_f64(),
        grids.len() as f64 / total.as_secs_f64(),
        threads
    );
    println!(
        "time (summed over threads): setup {:.1} s, sampling {:.1} s, quality {:.1} s, voxelisation {:.1} s; writing {:.2} s",
        timings.setup.as_secs_f64(),
        timings.sampling.as_secs_f64(),
        timings.quality.as_secs_f64(),
        timings.voxelisation.as_secs_f64(),
        writing.as_secs_f64()
    );
    if physics.is_some() {
        let t = &physics_timings;
        println!(
            "physics: {} trials in {:.1} s ({:.1} ms a trial on one thread, {:.0} trials/s); decompositions {:.1} s",
            t.trial_count,
            t.wall.as_secs_f64(),
            1e3 * t.trials.as_secs_f64() / t.trial_count.max(1) as f64,
            t.trial_count as f64 / t.wall.as_secs_f64().max(1e-9),
            t.decomposition.as_secs_f64()
        );
    }
    Ok(())
}

/// The seed of one object's grasps and trials: the build's seed and the mesh's digest,
/// never its place in the file list, so that every shard of a build makes what the whole
/// build makes for that object.
fn object_seed(seed: u64, src: &SourceMesh) -> u64 {
    let digest = u64::from_str_radix(&src.digest, 16).unwrap_or(0);
    seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ digest
}

/// Refuses an output path that is one of the inputs (the output is written by a rename
/// over it, which would replace the input).
pub fn refuse_overwriting_input(out: &Path, inputs: &[PathBuf]) -> anyhow::Result<()> {
    let Ok(o) = out.canonicalize() else {
        return Ok(()); // does not exist yet
    };
    for i in inputs {
        if i.canonicalize().is_ok_and(|c| c == o) {
            bail!(
                "{}: --out is an input; write to another file",
                out.display()
            );
        }
    }
    Ok(())
}
