//! Building a feature database from object meshes: the pipeline behind `graspmatch
//! build-db` and the Python package's `build_database`.
//!
//! Every mesh is read and hashed first (a missing file fails before any work); each object
//! then gets its grasps sampled, judged by the quality metric and voxelised in parallel;
//! with physics labels, every grasp is tried in the rapier trial; the database is written
//! atomically. Progress is reported through [`Progress`] and the build stops, writing
//! nothing, when the `stop` flag is raised.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use graspmatch_core::{GridDatabase, Gripper, MatchConfig};
use graspmatch_db::{DbMetadata, EntryMeta, SourceMesh};
use graspmatch_geometry::dataset::{DatasetParams, ObjectDataset, Timings, build_object};
use graspmatch_geometry::{GeometryError, Mesh};
use graspmatch_physics::{PhysicsLabel, PhysicsObject, PhysicsParams, PlacedObject, label_grasp};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::PipelineError;
use crate::progress::{Progress, Stage};
use crate::settings::{SETTINGS_VERSION, ScoreKind};

/// Mesh file extensions a folder is searched for.
pub const MESH_EXTENSIONS: [&str; 3] = ["stl", "obj", "ply"];

/// Every mesh `paths` names: files as given, folders as their mesh files sorted by name;
/// each file once.
pub fn collect_meshes(paths: &[PathBuf]) -> Result<Vec<PathBuf>, PipelineError> {
    let io = |p: &Path, e: std::io::Error| PipelineError::Io {
        path: p.to_path_buf(),
        source: e,
    };
    let mut out = Vec::new();
    for p in paths {
        let meta = std::fs::metadata(p).map_err(|e| io(p, e))?;
        if meta.is_dir() {
            let mut found: Vec<PathBuf> = std::fs::read_dir(p)
                .map_err(|e| io(p, e))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|f| {
                    f.extension().is_some_and(|e| {
                        MESH_EXTENSIONS.contains(&e.to_string_lossy().to_ascii_lowercase().as_str())
                    })
                })
                .collect();
            found.sort();
            if found.is_empty() {
                return Err(PipelineError::Invalid(format!(
                    "{}: no .stl, .obj or .ply file in this folder",
                    p.display()
                )));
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

/// Meshes whose bounding box is longer than this (metres, after `--scale`) are refused: no
/// parallel-jaw gripper grasps a 5 m object; a household object in millimetres is 20-250 m.
pub const MAX_MESH_EXTENT_M: f32 = 5.0;
/// Meshes whose bounding box is shorter than this (metres) are refused (a mesh in metres
/// given `--scale 0.001`).
pub const MIN_MESH_EXTENT_M: f32 = 0.002;

/// Refuses a mesh whose size is implausible for a gripper in metres, naming the file and
/// the likely unit.
fn check_mesh_units(mesh: &Mesh, file: &Path, scale: f32) -> Result<(), PipelineError> {
    let (lo, hi) = mesh.bounds();
    let size = hi - lo;
    let longest = size.max_element();
    let across = format!("{:.3} × {:.3} × {:.3} m", size.x, size.y, size.z);
    if longest > MAX_MESH_EXTENT_M {
        let hint = if scale == 1.0 {
            "is it in millimetres? use --scale 0.001".to_string()
        } else {
            format!("is --scale {scale} right?")
        };
        return Err(PipelineError::Invalid(format!(
            "{}: the mesh is {across} across, too large for a gripper: {hint}",
            file.display()
        )));
    }
    if longest < MIN_MESH_EXTENT_M {
        return Err(PipelineError::Invalid(format!(
            "{}: the mesh is {across} across, too small to grasp (is --scale {scale} right?)",
            file.display()
        )));
    }
    Ok(())
}

/// Refuses an output path that is one of the inputs (the output is written by a rename
/// over it, which would replace the input).
pub fn refuse_overwriting_input(out: &Path, inputs: &[PathBuf]) -> Result<(), PipelineError> {
    let Ok(o) = out.canonicalize() else {
        return Ok(()); // does not exist yet
    };
    for i in inputs {
        if i.canonicalize().is_ok_and(|c| c == o) {
            return Err(PipelineError::Invalid(format!(
                "{}: --out is an input; write to another file",
                out.display()
            )));
        }
    }
    Ok(())
}

/// The seed of one object's grasps and trials: the build's seed and the mesh's digest,
/// never its place in the file list, so that every shard of a build makes what the whole
/// build makes for that object.
pub fn object_seed(seed: u64, src: &SourceMesh) -> u64 {
    let digest = u64::from_str_radix(&src.digest, 16).unwrap_or(0);
    seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ digest
}

/// The digest a database records of a mesh file's bytes (CRC-32, 8 hex digits): how a
/// benchmark knows a mesh is, or is not, one the database was built from.
pub fn mesh_digest(bytes: &[u8]) -> String {
    format!("{:08x}", crc32fast::hash(bytes))
}

/// Which labels a database is built with.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Labels {
    /// The quality metric's verdict (the paper).
    Metric,
    /// The share of physics trials that held, matched with; the metric kept beside.
    Physics,
    /// The metric's, matched with; the physics trials stored beside.
    Both,
}

impl Labels {
    /// Its name in the database (`label_kind`).
    pub fn name(self) -> &'static str {
        match self {
            Labels::Metric => "metric",
            Labels::Physics => "physics",
            Labels::Both => "both",
        }
    }
}

/// What to build.
#[derive(Debug, Clone)]
pub struct BuildRequest {
    /// The mesh files (see [`collect_meshes`]), in order.
    pub files: Vec<PathBuf>,
    /// The database to write.
    pub out: PathBuf,
    /// The gripper.
    pub gripper: Gripper,
    /// The matching parameters recorded (their grid is the database's).
    pub config: MatchConfig,
    /// Grasp sampling, quality and refinement.
    pub dataset: DatasetParams,
    /// Which labels.
    pub labels: Labels,
    /// The physics trial's parameters (needed unless `labels` is `Metric`).
    pub physics: Option<PhysicsParams>,
    /// Scale applied to every mesh (e.g. 0.001 for millimetres).
    pub scale: f32,
    /// Seed of the sampling and the trials.
    pub seed: u64,
    /// The score the database calls for (`None`: matching for physics labels, else the
    /// hybrid).
    pub score: Option<ScoreKind>,
    /// `(index, count)` when this is one shard of a build (recorded, for `db merge`).
    pub shard: Option<(usize, usize)>,
}

/// One object of a built database.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ObjectRow {
    /// Its file name.
    pub name: String,
    /// Grasps the metric calls good.
    pub good: usize,
    /// Grasps the metric calls bad.
    pub bad: usize,
    /// Colliding grasps.
    pub colliding: usize,
    /// Candidates sampled.
    pub candidates: usize,
    /// Sum of the physics trials' shares held (physics labels only).
    pub held: f32,
}

/// What the physics trials cost.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PhysicsTimings {
    /// Convex decompositions, summed over threads.
    pub decomposition: Duration,
    /// Trials, summed over threads.
    pub trials: Duration,
    /// Trials simulated (grasps not run count none).
    pub trial_count: u64,
    /// Wall-clock time of the whole labelling.
    pub wall: Duration,
}

/// What a build made.
#[derive(Debug, Clone)]
pub struct BuildReport {
    /// The objects kept, in the database's order.
    pub objects: Vec<ObjectRow>,
    /// The objects skipped and why (no grasp, a broken mesh).
    pub skipped: Vec<(String, String)>,
    /// Grids written.
    pub grids: usize,
    /// Wall-clock time.
    pub total: Duration,
    /// Time of each step, summed over threads.
    pub timings: Timings,
    /// The physics trials' cost (physics labels only).
    pub physics: Option<PhysicsTimings>,
    /// Time spent writing the file.
    pub writing: Duration,
}

enum Outcome {
    Built(ObjectDataset),
    Skipped(String),
}

/// Builds the database `req` describes and writes it to `req.out` (atomically; nothing is
/// written on an error or when `stop` is raised).
pub fn build_database(
    req: &BuildRequest,
    progress: &dyn Progress,
    stop: &AtomicBool,
) -> Result<BuildReport, PipelineError> {
    let invalid = |m: String| Err(PipelineError::Invalid(m));
    if req.score == Some(ScoreKind::Probability) {
        return invalid(
            "--score probability: a calibration is fitted after the build (graspmatch db calibrate)"
                .into(),
        );
    }
    if req.labels != Labels::Metric && req.physics.is_none() {
        return invalid("physics labels need the physics trial's parameters".into());
    }
    if req.physics.is_some() && req.labels != Labels::Metric && !req.dataset.support_plane {
        return invalid(
            "--labels physics and both need the support plane: the trials lift the object off it (drop --no-support-plane)"
                .into(),
        );
    }
    if !(req.scale.is_finite() && req.scale > 0.0) {
        return invalid(format!(
            "--scale must be a positive number, got {}",
            req.scale
        ));
    }
    if req.files.is_empty() {
        return invalid("no mesh to build from".into());
    }
    let config = req.config.clone().validated()?;
    let dataset = req.dataset.clone().validated()?;
    let spec = config.spec()?;
    req.gripper.validate()?;
    refuse_overwriting_input(&req.out, &req.files)?;
    let physics = req
        .physics
        .as_ref()
        .filter(|_| req.labels != Labels::Metric);
    let started = Instant::now();

    // Read and hash every file first: a missing or unreadable file fails before any work.
    let mut sources = Vec::with_capacity(req.files.len());
    for f in &req.files {
        let bytes = std::fs::read(f).map_err(|e| PipelineError::Io {
            path: f.clone(),
            source: e,
        })?;
        sources.push(SourceMesh {
            name: f.file_name().map_or_else(
                || f.display().to_string(),
                |n| n.to_string_lossy().into_owned(),
            ),
            digest: mesh_digest(&bytes),
            hash: "crc32".into(),
        });
    }
    let meshes: Vec<Mesh> = req
        .files
        .par_iter()
        .map(|f| Mesh::load(f, req.scale))
        .collect::<Result<_, GeometryError>>()?;
    for (mesh, file) in meshes.iter().zip(&req.files) {
        check_mesh_units(mesh, file, req.scale)?;
    }

    progress.begin(Stage::Objects, req.files.len() as u64);
    let outcomes: Vec<Outcome> = meshes
        .par_iter()
        .zip(&sources)
        .map(|(mesh, src)| {
            if stop.load(Ordering::SeqCst) {
                return Ok(Outcome::Skipped("interrupted".into()));
            }
            let seed = object_seed(req.seed, src);
            let r = build_object(mesh, &req.gripper, &spec, &dataset, seed, stop);
            progress.step(Stage::Objects, Some(&src.name));
            Ok(match r {
                Ok(d) if d.samples.is_empty() => Outcome::Skipped("no grasp found".into()),
                Ok(d) => Outcome::Built(d),
                Err(GeometryError::InvalidMesh(why)) => Outcome::Skipped(why),
                Err(GeometryError::Interrupted) => Outcome::Skipped("interrupted".into()),
                Err(e) => return Err(e),
            })
        })
        .collect::<Result<_, GeometryError>>()?;
    progress.end(Stage::Objects);
    if stop.load(Ordering::SeqCst) {
        return Err(PipelineError::Interrupted(format!(
            "interrupted: {} was not written",
            req.out.display()
        )));
    }

    // Physics trials over every kept grasp of every built object.
    let mut physics_labels = None;
    let mut physics_timings = None;
    if let Some(pp) = physics {
        // Generated objects' densities from their folder's manifest (objects.json).
        let mut manifests = std::collections::HashMap::new();
        let mut densities = Vec::new();
        let mut seeds = Vec::new();
        let built: Vec<(&Mesh, &ObjectDataset)> = outcomes
            .iter()
            .zip(&meshes)
            .zip(&req.files)
            .zip(&sources)
            .filter_map(|(((o, m), f), src)| match o {
                Outcome::Built(d) => Some((m, d, f, src)),
                Outcome::Skipped(_) => None,
            })
            .map(|(m, d, f, src)| {
                seeds.push(object_seed(req.seed, src));
                let folder = f.parent().map(Path::to_path_buf).unwrap_or_default();
                let manifest = manifests.entry(folder.clone()).or_insert_with(|| {
                    graspmatch_geometry::generate::read_manifest(&folder).unwrap_or_default()
                });
                let name = f.file_name().map(|n| n.to_string_lossy().into_owned());
                densities.push(name.and_then(|n| manifest.get(&n)).map(|e| e.density_kg_m3));
                (m, d)
            })
            .collect();
        let (labels, t) =
            label_datasets(&built, &densities, &seeds, &req.gripper, pp, progress, stop)?;
        physics_labels = Some(labels.into_iter());
        physics_timings = Some(t);
    }

    let mut grids = GridDatabase::new(spec.clone());
    let mut entries = Vec::new();
    let mut physics_values: Vec<f32> = Vec::new();
    let mut kept_sources = Vec::new();
    let mut timings = Timings::default();
    let mut rows = Vec::new();
    let mut skipped = Vec::new();
    for (outcome, src) in outcomes.into_iter().zip(sources) {
        match outcome {
            Outcome::Skipped(why) => skipped.push((src.name.clone(), why)),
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
                    let label = match (req.labels, success) {
                        (Labels::Physics, Some(v)) => v,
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
                rows.push(ObjectRow {
                    name: src.name.clone(),
                    good,
                    bad,
                    colliding: col,
                    candidates: d.candidates,
                    held,
                });
                kept_sources.push(src);
            }
        }
    }
    if grids.is_empty() {
        return invalid("no object gave a grasp: nothing to write".into());
    }
    let mut meta = DbMetadata::new(spec, req.gripper.clone());
    meta.label_kind = req.labels.name().into();
    meta.sources = kept_sources;
    meta.written_by = format!("graspmatch {}", env!("CARGO_PKG_VERSION"));
    meta.build = serde_json::json!({
        "seed": req.seed,
        "scale": req.scale,
        "dataset": dataset,
        "matching": config,
        "score": match (req.score, req.labels) {
            (Some(ScoreKind::Matching), _) | (None, Labels::Physics) => "matching",
            _ => "hybrid",
        },
        "settings_version": SETTINGS_VERSION,
        "physics": physics,
    });
    if let Some((index, count)) = req.shard {
        // `db merge` of every shard, in order, drops this and writes the whole build's file.
        meta.build["shard"] = serde_json::json!({ "index": index, "count": count });
    }
    let t = Instant::now();
    graspmatch_db::write_with_physics(
        &req.out,
        &grids,
        &entries,
        &meta,
        physics.is_some().then_some(&physics_values[..]),
    )?;
    Ok(BuildReport {
        objects: rows,
        skipped,
        grids: grids.len(),
        writing: t.elapsed(),
        total: started.elapsed(),
        timings,
        physics: physics_timings,
    })
}

/// Labels every grasp of every `(mesh, dataset)` pair, object `o` at density
/// `densities[o]` when given (else the parameters'). Returns, per object, one label per
/// sample in order. `seeds[o]` makes object `o`'s perturbations reproducible: a seed of the
/// object's own (not of its place in the list), so that a build split into shards labels
/// each object as the whole build does.
pub fn label_datasets(
    objects: &[(&Mesh, &ObjectDataset)],
    densities: &[Option<f32>],
    seeds: &[u64],
    gripper: &Gripper,
    params: &PhysicsParams,
    progress: &dyn Progress,
    stop: &AtomicBool,
) -> Result<(Vec<Vec<PhysicsLabel>>, PhysicsTimings), PipelineError> {
    let started = Instant::now();
    let built: Vec<(Vec<PlacedObject>, Duration)> = objects
        .par_iter()
        .enumerate()
        .map(|(o, (mesh, d))| {
            let t = Instant::now();
            let mut object_params = params.object.clone();
            if let Some(density) = densities.get(o).copied().flatten().filter(|x| *x > 0.0) {
                object_params.density_kg_m3 = density;
            }
            let object = PhysicsObject::new(mesh, &object_params)?;
            let placed = d
                .stable_poses
                .iter()
                .map(|&pose| object.place(pose))
                .collect::<Result<Vec<_>, _>>()?;
            Ok((placed, t.elapsed()))
        })
        .collect::<Result<_, graspmatch_physics::PhysicsError>>()?;
    let decomposition = built.iter().map(|b| b.1).sum();
    let placed: Vec<Vec<PlacedObject>> = built.into_iter().map(|b| b.0).collect();

    let jobs: Vec<(usize, usize)> = objects
        .iter()
        .enumerate()
        .flat_map(|(o, (_, d))| (0..d.samples.len()).map(move |s| (o, s)))
        .collect();
    progress.begin(Stage::PhysicsTrials, jobs.len() as u64);
    let labels: Vec<(PhysicsLabel, Duration)> = jobs
        .par_iter()
        .map(|&(o, s)| {
            if stop.load(Ordering::Relaxed) {
                return None;
            }
            let d = objects[o].1;
            let sample = &d.samples[s];
            let pi = sample.stable_pose as usize;
            let world_from_gripper = d.stable_poses[pi] * sample.object_from_gripper;
            let grasp_seed = seeds
                .get(o)
                .copied()
                .unwrap_or(0)
                .wrapping_mul(0x9E37_79B9_7F4A_7C15)
                .wrapping_add(s as u64);
            let t = Instant::now();
            let label = label_grasp(
                &placed[o][pi],
                gripper,
                &world_from_gripper,
                &params.trial,
                grasp_seed,
            );
            progress.step(Stage::PhysicsTrials, None);
            Some((label, t.elapsed()))
        })
        .collect::<Option<_>>()
        .unwrap_or_default();
    progress.end(Stage::PhysicsTrials);
    if stop.load(Ordering::Relaxed) {
        return Err(PipelineError::Interrupted(
            "interrupted during the physics trials".into(),
        ));
    }
    let trials = labels.iter().map(|l| l.1).sum();
    let trial_count = labels.iter().map(|l| l.0.trials as u64).sum();
    let mut it = labels.into_iter().map(|l| l.0);
    let per_object = objects
        .iter()
        .map(|(_, d)| it.by_ref().take(d.samples.len()).collect())
        .collect();
    Ok((
        per_object,
        PhysicsTimings {
            decomposition,
            trials,
            trial_count,
            wall: started.elapsed(),
        },
    ))
}
