//! The experiments: each takes an open database (and, for scans, the meshes), returns one
//! record per scored grasp, and leaves the summarising and plotting to [`crate::report`].

use std::ops::Range;

use glam::{Quat, Vec3};
use graspmatch_core::synth::hide_interior;
use graspmatch_core::{Cell, GridSpec, MatchMode, Matcher, Pyramid, Status};
use graspmatch_db::Database;
use graspmatch_geometry::stable::stable_poses;
use graspmatch_geometry::{Mesh, Pose};
use graspmatch_sensor::simulate::{NoiseModel, SimScene};
use graspmatch_sensor::{Intrinsics, Observations, View, look_at};
use rand::seq::SliceRandom;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::metrics::Scored;

/// Errors of the experiments.
#[derive(Debug, thiserror::Error)]
pub enum ExperimentError {
    /// The database cannot be used as it is.
    #[error("{0}")]
    Database(String),
    /// Matching failed (shapes).
    #[error(transparent)]
    Core(#[from] graspmatch_core::CoreError),
    /// Geometry failed (a mesh).
    #[error(transparent)]
    Geometry(#[from] graspmatch_geometry::GeometryError),
    /// Sensing failed.
    #[error(transparent)]
    Sensor(#[from] graspmatch_sensor::SensorError),
    /// The database file.
    #[error(transparent)]
    Db(#[from] graspmatch_db::DbError),
    /// A pipeline (settings, meshes, database build) refused its input.
    #[error(transparent)]
    Pipeline(#[from] graspmatch_pipeline::PipelineError),
    /// The physics trial's parameters cannot be used.
    #[error(transparent)]
    Physics(#[from] graspmatch_physics::PhysicsError),
    /// A plot could not be drawn or written.
    #[error(transparent)]
    Plot(#[from] crate::plots::PlotError),
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: std::path::PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// Anything else, said in full (physics set-up of a named object, ...).
    #[error("{0}")]
    Other(String),
}

impl ExperimentError {
    /// An I/O error on `path`.
    pub fn io(path: &std::path::Path) -> impl FnOnce(std::io::Error) -> Self + '_ {
        move |source| ExperimentError::Io {
            path: path.to_path_buf(),
            source,
        }
    }
}

/// Which grasps are left out of the database when a grasp is scored.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Protocol {
    /// The grasp itself (the paper's protocol).
    LeaveOneGraspOut,
    /// Every grasp of the same object: generalisation to new objects.
    LeaveOneObjectOut,
}

/// One scored database grasp.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Record {
    /// Database entry.
    pub entry: u32,
    /// Its object (index into the database's sources).
    pub object: u32,
    /// Quality metric (energy; −1 colliding).
    pub quality: f32,
    /// The label.
    pub good: bool,
    /// The score.
    pub score: f64,
    /// What the score rests on.
    pub status: Status,
    /// Fraction of the query's finest cells known.
    pub known_fraction: f64,
    /// Which scan (single-view experiment), else 0.
    pub view: u32,
    /// Whether the scan saw the closing region (at least half of its cells known); always
    /// true for ideal grids.
    pub closing_seen: bool,
    /// The database-free baseline's score of the same grid ([`crate::baseline`]).
    pub baseline: f64,
    /// The nearest neighbour's label (true: good); `None` when nothing matched.
    #[serde(default)]
    pub nearest_good: Option<bool>,
    /// Whether the nearest neighbour is a grasp of the query's own object (same mesh);
    /// `None` when nothing matched.
    #[serde(default)]
    pub nearest_same_object: Option<bool>,
}

impl Record {
    /// As a metrics sample.
    pub fn scored(&self) -> Scored {
        Scored {
            score: self.score,
            good: self.good,
            quality: self.quality,
        }
    }

    /// The baseline's score as a metrics sample.
    pub fn baseline_scored(&self) -> Scored {
        Scored {
            score: self.baseline,
            ..self.scored()
        }
    }

    /// The hybrid score (mean of matching and baseline) as a metrics sample.
    pub fn hybrid_scored(&self) -> Scored {
        Scored {
            score: graspmatch_core::hybrid_score(self.score, self.baseline),
            ..self.scored()
        }
    }
}

/// The contiguous entry range of every object of `db`, indexed by object.
pub fn object_ranges(db: &Database) -> Result<Vec<Range<u32>>, ExperimentError> {
    let n = db.metadata().sources.len();
    let mut ranges: Vec<Option<Range<u32>>> = vec![None; n];
    for e in 0..db.len() {
        let o = db.entry(e).map(|m| m.object as usize).unwrap_or(usize::MAX);
        let slot = ranges.get_mut(o).ok_or_else(|| {
            ExperimentError::Database(format!(
                "entry {e} names object {o}, the database lists {n}"
            ))
        })?;
        match slot {
            None => *slot = Some(e as u32..e as u32 + 1),
            Some(r) if r.end == e as u32 => r.end += 1,
            Some(_) => {
                return Err(ExperimentError::Database(format!(
                    "{}: the grasps of object {o} are not contiguous (merge by object, or rebuild)",
                    db.path().display()
                )));
            }
        }
    }
    Ok(ranges.into_iter().map(|r| r.unwrap_or(0..0)).collect())
}

/// The paper's experiment IV.A: every database grasp's ideal grid (surface occupied,
/// interior unknown, outside empty) matched against the rest of the database. `stride`
/// scores every `stride`-th entry (1 = all).
pub fn ideal(
    db: &Database,
    matcher: &Matcher<'_>,
    protocol: Protocol,
    mode: MatchMode,
    stride: usize,
) -> Result<Vec<Record>, ExperimentError> {
    let ranges = object_ranges(db)?;
    // The matcher's view: its labels (stored, metric or physics) are the ground truth.
    let view = matcher.database().clone();
    score_ideal(
        db,
        &view,
        matcher,
        mode,
        stride,
        |e, object| match protocol {
            Protocol::LeaveOneGraspOut => e as u32..e as u32 + 1,
            Protocol::LeaveOneObjectOut => ranges[object as usize].clone(),
        },
        |object| ranges[object as usize].clone(),
    )
}

/// Experiment IV.A with the queries taken from another database (`queries`, ground truth
/// from its `labels`), built from the same meshes or some of them, e.g. without the
/// refinement step: how a database judges grasps it was not built from. Leave one object
/// out leaves out the database's grasps of the query's mesh (matched by file name and
/// digest); leave one grasp out leaves nothing out (the query is not in the database).
pub fn ideal_cross(
    db: &Database,
    matcher: &Matcher<'_>,
    queries: &Database,
    labels: graspmatch_db::LabelSet,
    protocol: Protocol,
    mode: MatchMode,
    stride: usize,
) -> Result<Vec<Record>, ExperimentError> {
    if queries.metadata().spec != db.metadata().spec {
        return Err(ExperimentError::Database(format!(
            "{}: its grid spec differs from {}'s",
            queries.path().display(),
            db.path().display()
        )));
    }
    let ranges = object_ranges(db)?;
    let sources = &db.metadata().sources;
    // For each query object, the database's entries of the same mesh (none if absent).
    let same: Vec<Range<u32>> = queries
        .metadata()
        .sources
        .iter()
        .map(|q| {
            sources
                .iter()
                .position(|s| s.name == q.name && s.digest == q.digest)
                .map_or(0..0, |i| ranges[i].clone())
        })
        .collect();
    let view = queries.view_for(labels)?;
    score_ideal(
        queries,
        &view,
        matcher,
        mode,
        stride,
        |_, object| match protocol {
            Protocol::LeaveOneGraspOut => 0..0,
            Protocol::LeaveOneObjectOut => same.get(object as usize).cloned().unwrap_or(0..0),
        },
        |object| same.get(object as usize).cloned().unwrap_or(0..0),
    )
}

/// Scores every `stride`-th entry of `queries` (ground truth from `view`, its labels)
/// against `matcher`, leaving out the matcher's entries `excluded(entry, object)`;
/// `own(object)` is the matcher's entries of the query's object (by mesh).
fn score_ideal(
    queries: &Database,
    view: &graspmatch_core::DatabaseView<'_>,
    matcher: &Matcher<'_>,
    mode: MatchMode,
    stride: usize,
    excluded: impl Fn(usize, u32) -> Range<u32> + Sync,
    own: impl Fn(u32) -> Range<u32> + Sync,
) -> Result<Vec<Record>, ExperimentError> {
    let spec = view.spec().clone();
    let baseline = crate::baseline::Baseline::new(&spec, &queries.metadata().gripper);
    (0..queries.len())
        .step_by(stride.max(1))
        .collect::<Vec<_>>()
        .par_iter()
        .map(|&e| {
            let meta = queries.entry(e).unwrap_or_default();
            let p = view.pyramid(e)?;
            let q = Pyramid::from_finest(&spec, hide_interior(p.finest()))?;
            let base = baseline.score(q.finest());
            let ev = matcher.evaluate_excluding(&q, mode, excluded(e, meta.object))?;
            let nearest = ev.neighbours.first();
            Ok(Record {
                entry: e as u32,
                object: meta.object,
                quality: meta.quality,
                good: view.label(e) > 0.5,
                score: ev.score,
                status: ev.status,
                known_fraction: ev.known_fraction,
                view: 0,
                closing_seen: true,
                baseline: base,
                nearest_good: nearest.map(|n| n.label > 0.5),
                nearest_same_object: nearest.map(|n| own(meta.object).contains(&n.entry)),
            })
        })
        .collect()
}

/// Parameters of the single-view experiment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SingleViewParams {
    /// Scans per object, at evenly spread azimuths.
    pub views: usize,
    /// Good and bad grasps scored per scan (each).
    pub per_class: usize,
    /// Camera distance from the object, metres.
    pub distance_m: f32,
    /// Camera elevation above the table, degrees.
    pub elevation_deg: f32,
    /// Sensor noise.
    pub noise: NoiseModel,
    /// Seed of the grasp choice and the noise.
    pub seed: u64,
    /// The protocol (the database's own grasps of the scanned object are left out by
    /// default).
    pub protocol: Protocol,
}

impl Default for SingleViewParams {
    fn default() -> Self {
        Self {
            views: 3,
            per_class: 8,
            distance_m: 0.75,
            elevation_deg: 35.0,
            noise: NoiseModel::kinect(),
            seed: 1,
            protocol: Protocol::LeaveOneObjectOut,
        }
    }
}

/// The cells of the closing region at the finest level of `spec`.
fn closing_mask(spec: &GridSpec, gripper: &graspmatch_core::Gripper) -> Vec<usize> {
    let n = spec.finest();
    let b = gripper.boxes().closing_region;
    let mut out = Vec::new();
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                if b.contains(spec.cell_centre(0, [i, j, k])) {
                    out.push(i + n * (j + n * k));
                }
            }
        }
    }
    out
}

/// The paper's experiment IV.B: simulated single-view scans of each object in its most
/// probable resting pose, from `views` directions; for each scan `per_class` good and bad
/// grasps of that object, their grids extracted from the scan and matched.
///
/// `meshes[o]` is object `o`'s mesh (in the database's source order), `None` to skip it.
/// The resting pose is recomputed exactly as `build-db` did (same function, same
/// parameters recorded in the database).
pub fn single_view(
    db: &Database,
    matcher: &Matcher<'_>,
    meshes: &[Option<Mesh>],
    params: &SingleViewParams,
) -> Result<Vec<Record>, ExperimentError> {
    let ranges = object_ranges(db)?;
    let view = matcher.database().clone();
    let spec = view.spec().clone();
    let meta = db.metadata();
    let build = &meta.build["dataset"];
    let support = build["support_plane"].as_bool().unwrap_or(true);
    let max_poses = build["max_stable_poses"].as_u64().unwrap_or(3) as usize;
    let min_p = build["min_pose_probability"].as_f64().unwrap_or(0.05) as f32;
    let closing = closing_mask(&spec, &meta.gripper);
    let baseline = crate::baseline::Baseline::new(&spec, &meta.gripper);
    let mut out = Vec::new();
    for (o, mesh) in meshes.iter().enumerate() {
        let Some(mesh) = mesh else { continue };
        let Some(range) = ranges.get(o).cloned() else {
            continue;
        };
        let table_from_object = if support {
            match stable_poses(mesh, max_poses, min_p)?.first() {
                Some(p) => p.table_from_object,
                None => continue,
            }
        } else {
            Pose::identity()
        };
        let placed = mesh.transformed(|v| table_from_object.transform_point(v));
        let (lo, hi) = placed.bounds();
        let target = 0.5 * (lo + hi);
        let sim = SimScene::new(&[placed], support.then_some(0.0))?;
        // This object's grasps in the scanned pose.
        let mut good = Vec::new();
        let mut bad = Vec::new();
        for e in range.clone() {
            let m = db.entry(e as usize).unwrap_or_default();
            if m.stable_pose == 0 {
                if view.label(e as usize) > 0.5 {
                    good.push(e)
                } else {
                    bad.push(e)
                }
            }
        }
        for v in 0..params.views.max(1) {
            let mut rng = ChaCha8Rng::seed_from_u64(params.seed ^ ((o as u64) << 20) ^ v as u64);
            let az = std::f32::consts::TAU * (v as f32 + 0.25) / params.views.max(1) as f32;
            let el = params.elevation_deg.to_radians();
            let eye = target
                + params.distance_m * Vec3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin());
            let camera = look_at(eye, target);
            let image = sim.render(
                &Intrinsics::vga(),
                &camera,
                &params.noise,
                rng.random::<u64>(),
            );
            let obs = Observations::new(vec![View::Depth {
                image,
                world_from_camera: camera,
            }])?;
            good.shuffle(&mut rng);
            bad.shuffle(&mut rng);
            let chosen: Vec<u32> = good
                .iter()
                .take(params.per_class)
                .chain(bad.iter().take(params.per_class))
                .copied()
                .collect();
            let records: Vec<Record> = chosen
                .par_iter()
                .map(|&e| {
                    let m = db.entry(e as usize).unwrap_or_default();
                    let object_from_gripper = Pose::from_parts(
                        Vec3::from(m.position),
                        Quat::from_array(m.orientation).normalize(),
                    );
                    let world = table_from_object * object_from_gripper;
                    let grid = obs.extract(&world, &spec);
                    let seen = closing
                        .iter()
                        .filter(|&&i| grid.get_linear(i) != Cell::Unknown)
                        .count();
                    let base = baseline.score(&grid);
                    let q = Pyramid::from_finest(&spec, grid)?;
                    let excluded = match params.protocol {
                        Protocol::LeaveOneGraspOut => e..e + 1,
                        Protocol::LeaveOneObjectOut => range.clone(),
                    };
                    let ev = matcher.evaluate_excluding(&q, MatchMode::Pruned, excluded)?;
                    let nearest = ev.neighbours.first();
                    Ok(Record {
                        entry: e,
                        object: o as u32,
                        quality: m.quality,
                        good: view.label(e as usize) > 0.5,
                        score: ev.score,
                        status: ev.status,
                        known_fraction: ev.known_fraction,
                        view: v as u32,
                        closing_seen: 2 * seen >= closing.len(),
                        baseline: base,
                        nearest_good: nearest.map(|n| n.label > 0.5),
                        nearest_same_object: nearest.map(|n| {
                            db.entry(n.entry as usize)
                                .is_some_and(|m| m.object == o as u32)
                        }),
                    })
                })
                .collect::<Result<_, ExperimentError>>()?;
            out.extend(records);
        }
    }
    Ok(out)
}

/// One database size of the database-size experiment.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SizePoint {
    /// Entries in the sub-database.
    pub db_grids: usize,
    /// Matching mode.
    pub mode: MatchMode,
    /// What was left out of the sub-database for each query.
    pub protocol: Protocol,
    /// ROC AUC of the ideal queries.
    pub roc_auc: Option<f64>,
    /// Share of bad grasps scoring at least 0.9 (the paper's operating point).
    pub fp_at_0_9: f64,
    /// Share of good grasps scoring below 0.9.
    pub fn_at_0_9: f64,
    /// Share of queries with no match.
    pub no_match_fraction: f64,
    /// Queries per second, all threads.
    pub queries_per_s: f64,
}

/// A sub-database of about `size` entries of `db`, the same share of each object (so the
/// objects' entries stay contiguous), and the entries it took.
pub fn subset(
    db: &Database,
    size: usize,
    seed: u64,
) -> Result<(graspmatch_core::GridDatabase, Vec<u32>, Vec<u32>), ExperimentError> {
    let view = db.view()?;
    let ranges = object_ranges(db)?;
    let keep = (size as f64 / db.len().max(1) as f64).min(1.0);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut grids = graspmatch_core::GridDatabase::new(view.spec().clone());
    let (mut taken, mut objects) = (Vec::new(), Vec::new());
    for (o, r) in ranges.iter().enumerate() {
        let mut ids: Vec<u32> = r.clone().collect();
        ids.shuffle(&mut rng);
        let k = ((ids.len() as f64 * keep).round() as usize).min(ids.len());
        let mut ids: Vec<u32> = ids.into_iter().take(k).collect();
        ids.sort_unstable();
        for e in ids {
            grids.push(&view.pyramid(e as usize)?, view.label(e as usize))?;
            taken.push(e);
            objects.push(o as u32);
        }
    }
    Ok((grids, taken, objects))
}

/// Accuracy and speed as the database grows: for each size, a sub-database (same share of
/// every object), and `queries` ideal queries drawn once from the full database, matched
/// pruned and exhaustive under each protocol of `protocols` (leaving the grasp itself out
/// of the sub-database when it is there, or its whole object).
pub fn db_size(
    db: &Database,
    config: &graspmatch_core::MatchConfig,
    sizes: &[usize],
    queries: usize,
    seed: u64,
    protocols: &[Protocol],
) -> Result<Vec<SizePoint>, ExperimentError> {
    let view = db.view()?;
    let spec = view.spec().clone();
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x51);
    let mut picks: Vec<usize> = (0..db.len()).collect();
    picks.shuffle(&mut rng);
    picks.truncate(queries.min(db.len()));
    let qs: Vec<(Pyramid, u32, bool, f32)> = picks
        .iter()
        .map(|&e| {
            let m = db.entry(e).unwrap_or_default();
            let p = view.pyramid(e)?;
            Ok((
                Pyramid::from_finest(&spec, hide_interior(p.finest()))?,
                m.object,
                view.label(e) > 0.5,
                m.quality,
            ))
        })
        .collect::<Result<_, ExperimentError>>()?;
    let mut out = Vec::new();
    for &size in sizes {
        if size > db.len() {
            continue;
        }
        let (grids, taken, objects) = subset(db, size, seed)?;
        // The sub-database's range of each object.
        let mut ranges: Vec<Range<u32>> = vec![0..0; db.metadata().sources.len()];
        for (i, &o) in objects.iter().enumerate() {
            let r = &mut ranges[o as usize];
            if r.start == r.end {
                *r = i as u32..i as u32 + 1;
            } else {
                r.end = i as u32 + 1;
            }
        }
        let m = Matcher::new(grids.view(), config.clone(), &db.metadata().gripper)?;
        for &protocol in protocols {
            // What each query leaves out of this sub-database.
            let excluded: Vec<Range<u32>> = qs
                .iter()
                .zip(&picks)
                .map(|((_, o, _, _), &e)| match protocol {
                    Protocol::LeaveOneObjectOut => ranges[*o as usize].clone(),
                    // `taken` is sorted: objects in order, entries sorted within each.
                    Protocol::LeaveOneGraspOut => match taken.binary_search(&(e as u32)) {
                        Ok(i) => i as u32..i as u32 + 1,
                        Err(_) => 0..0,
                    },
                })
                .collect();
            for mode in [MatchMode::Pruned, MatchMode::Exhaustive] {
                let t = std::time::Instant::now();
                let evals: Vec<(f64, Status)> = qs
                    .par_iter()
                    .zip(excluded.par_iter())
                    .map(|((q, _, _, _), ex)| {
                        m.evaluate_excluding(q, mode, ex.clone())
                            .map(|e| (e.score, e.status))
                    })
                    .collect::<Result<_, _>>()?;
                let secs = t.elapsed().as_secs_f64();
                let scored: Vec<Scored> = evals
                    .iter()
                    .zip(&qs)
                    .map(|(&(score, _), (_, _, good, quality))| Scored {
                        score,
                        good: *good,
                        quality: *quality,
                    })
                    .collect();
                let at = crate::metrics::at_threshold(&scored, 0.9);
                out.push(SizePoint {
                    db_grids: grids.len(),
                    mode,
                    protocol,
                    roc_auc: crate::metrics::roc_auc(&scored),
                    fp_at_0_9: at.false_positive_rate,
                    fn_at_0_9: at.false_negative_rate,
                    no_match_fraction: evals.iter().filter(|e| e.1 == Status::NoMatch).count()
                        as f64
                        / evals.len().max(1) as f64,
                    queries_per_s: qs.len() as f64 / secs.max(1e-9),
                });
            }
        }
    }
    Ok(out)
}

/// One pruning setting against the exhaustive k nearest neighbours.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PruningRow {
    /// The setting's name.
    pub setting: String,
    /// ROC AUC with pruning.
    pub roc_auc_pruned: Option<f64>,
    /// ROC AUC of the exhaustive k nearest neighbours (the same for every setting).
    pub roc_auc_exhaustive: Option<f64>,
    /// Mean absolute score difference, pruned against exhaustive.
    pub mean_abs_score_difference: f64,
    /// Share of queries with no match under pruning.
    pub no_match_fraction: f64,
    /// Pruned queries per second, all threads.
    pub queries_per_s: f64,
}

/// What the pruning schedule costs: ideal leave-one-object-out queries (every `stride`-th
/// entry) scored exhaustively and under each setting: the paper's schedule, its limits
/// relaxed 2× and 4×, and the keep counts without limits.
pub fn pruning(
    db: &Database,
    config: &graspmatch_core::MatchConfig,
    stride: usize,
) -> Result<Vec<PruningRow>, ExperimentError> {
    let gripper = db.metadata().gripper.clone();
    let base = Matcher::new(db.view()?, config.clone(), &gripper)?;
    let exhaustive = ideal(
        db,
        &base,
        Protocol::LeaveOneObjectOut,
        MatchMode::Exhaustive,
        stride,
    )?;
    let ex_scored: Vec<Scored> = exhaustive.iter().map(Record::scored).collect();
    let auc_ex = crate::metrics::roc_auc(&ex_scored);
    let mut settings: Vec<(String, graspmatch_core::MatchConfig)> =
        vec![("paper (zhang2011)".into(), config.clone())];
    for f in [2.0, 4.0] {
        let mut c = config.clone();
        c.levels.iter_mut().for_each(|l| l.limit *= f);
        settings.push((format!("limits x{f}"), c));
    }
    let mut c = config.clone();
    c.levels.iter_mut().for_each(|l| l.limit = f64::INFINITY);
    settings.push(("keep counts only, no limits".into(), c));
    let mut rows = Vec::new();
    for (name, c) in settings {
        let m = Matcher::new(db.view()?, c, &gripper)?;
        let t = std::time::Instant::now();
        let pruned = ideal(
            db,
            &m,
            Protocol::LeaveOneObjectOut,
            MatchMode::Pruned,
            stride,
        )?;
        let qps = pruned.len() as f64 / t.elapsed().as_secs_f64().max(1e-9);
        let scored: Vec<Scored> = pruned.iter().map(Record::scored).collect();
        let diff = pruned
            .iter()
            .zip(&exhaustive)
            .map(|(a, b)| (a.score - b.score).abs())
            .sum::<f64>()
            / pruned.len().max(1) as f64;
        rows.push(PruningRow {
            setting: name,
            roc_auc_pruned: crate::metrics::roc_auc(&scored),
            roc_auc_exhaustive: auc_ex,
            mean_abs_score_difference: diff,
            no_match_fraction: pruned
                .iter()
                .filter(|r| r.status == Status::NoMatch)
                .count() as f64
                / pruned.len().max(1) as f64,
            queries_per_s: qps,
        });
    }
    Ok(rows)
}
