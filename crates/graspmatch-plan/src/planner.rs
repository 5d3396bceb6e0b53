//! From registered views to the best grasps: segment the scene, sample candidates on the
//! observed surfaces, drop those whose open gripper hits observed points or the table or
//! that come from below it, score the rest by matching, suppress near-duplicates.

use std::time::{Duration, Instant};

use glam::{Quat, Vec3};
use graspmatch_core::{Evaluation, Gripper, MatchMode, Matcher, Pyramid};
use graspmatch_geometry::Pose;
use graspmatch_geometry::sampling::gripper_pose;
use graspmatch_sensor::Observations;
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::index::PointIndex;
use crate::scene::{Plane, clusters, fit_plane, normals};

/// Parameters of planning.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PlanParams {
    /// Grasps returned, best first.
    pub top_k: usize,
    /// Candidates scored, at most: generation goes on until this many are free of observed
    /// points, of the table, and of unseen space next to an observed surface (or the
    /// observed surfaces are exhausted).
    pub candidates: usize,
    /// Seed of every random choice.
    pub seed: u64,
    /// Only points inside this box (world frame, `[min, max]`) are considered.
    pub region: Option<[[f32; 3]; 2]>,
    /// Only this cluster (0 = the largest) is grasped.
    pub cluster: Option<usize>,
    /// Inlier distance of the support plane, metres.
    pub plane_threshold_m: f32,
    /// Points closer than this belong to the same object, metres.
    pub cluster_radius_m: f32,
    /// Smallest object, points.
    pub min_cluster_points: usize,
    /// Neighbourhood of a normal estimate, metres.
    pub normal_radius_m: f32,
    /// Depths of the closing region's centre past the sampled surface point, metres.
    pub depths_m: Vec<f32>,
    /// Closing-axis rotations tried about each approach (evenly over 180°).
    pub rotations: usize,
    /// Points the closing region must hold (no grasping of air).
    pub min_closing_points: usize,
    /// Two returned grasps are duplicates when their centres are closer than this...
    pub nms_distance_m: f32,
    /// ...and their orientations differ by less than this, radians.
    pub nms_angle_rad: f32,
    /// The score candidates are ranked by.
    pub score: PlanScore,
    /// Least clearance between the open gripper (fingers, palm) and an observed surface,
    /// metres: the grid test sees surfaces at cell resolution (3 mm at the paper's size),
    /// and a grasp that grazes the object within a cell would collide through sensor noise.
    pub clearance_m: f32,
    /// The calibration [`PlanScore::Probability`] ranks by.
    pub calibration: Option<graspmatch_core::Calibration>,
}

/// The score [`plan`] ranks candidates by.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PlanScore {
    /// The graspable feature score (the paper's).
    Matching,
    /// The mean of the graspable feature score and the database-free baseline's
    /// ([`graspmatch_core::hybrid_score`]): the default, which ranks grasps best on the
    /// new-object benchmark.
    #[default]
    Hybrid,
    /// The calibrated probability of holding ([`PlanParams::calibration`]; the hybrid when
    /// there is none).
    Probability,
}

impl Default for PlanParams {
    fn default() -> Self {
        Self {
            top_k: 10,
            candidates: 500,
            seed: 1,
            region: None,
            cluster: None,
            plane_threshold_m: 0.008,
            cluster_radius_m: 0.01,
            min_cluster_points: 80,
            normal_radius_m: 0.012,
            depths_m: vec![-0.005, 0.005, 0.015],
            rotations: 2,
            min_closing_points: 15,
            nms_distance_m: 0.01,
            nms_angle_rad: 0.35,
            score: PlanScore::Hybrid,
            clearance_m: 0.001,
            calibration: None,
        }
    }
}

/// One planned grasp.
#[derive(Debug, Clone, PartialEq)]
pub struct PlannedGrasp {
    /// `world_from_gripper`.
    pub pose: Pose,
    /// The object cluster it is on (0 = largest).
    pub cluster: usize,
    /// Its evaluation (graspable feature score, status, neighbours).
    pub evaluation: Evaluation,
    /// The database-free baseline's score of its grid, in [0, 1].
    pub baseline: f64,
    /// The score it was ranked by ([`PlanParams::score`]), in [0, 1].
    pub score: f64,
}

/// Where the time went.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct PlanTimings {
    /// Plane, clusters.
    pub segmentation: Duration,
    /// Normals, candidates, collision checks.
    pub sampling: Duration,
    /// Grid extraction.
    pub extraction: Duration,
    /// Matching.
    pub matching: Duration,
}

/// The result of planning.
#[derive(Debug, Clone)]
pub struct Plan {
    /// The best grasps, best first.
    pub grasps: Vec<PlannedGrasp>,
    /// The support plane, if one was found.
    pub plane: Option<Plane>,
    /// Object clusters found (point counts, largest first).
    pub clusters: Vec<usize>,
    /// Candidates scored.
    pub scored: usize,
    /// Where the time went.
    pub timings: PlanTimings,
}

/// Errors of planning.
#[derive(Debug, thiserror::Error)]
pub enum PlanError {
    /// Nothing to grasp.
    #[error("{0}")]
    Nothing(String),
    /// Matching failed.
    #[error(transparent)]
    Core(#[from] graspmatch_core::CoreError),
}

/// Whether the open gripper at `pose` touches an observed point (fingers, palm), goes below
/// the plane, or holds fewer than `min_closing` points in its closing region.
pub fn rejected(
    points: &[Vec3],
    index: &PointIndex,
    plane: Option<&Plane>,
    gripper: &Gripper,
    pose: &Pose,
    min_closing: usize,
) -> bool {
    let boxes = gripper.boxes();
    if let Some(pl) = plane {
        for b in [boxes.fingers[0], boxes.fingers[1], boxes.palm] {
            for i in 0..8 {
                let c = Vec3::new(
                    if i & 1 == 0 { b.min[0] } else { b.max[0] },
                    if i & 2 == 0 { b.min[1] } else { b.max[1] },
                    if i & 4 == 0 { b.min[2] } else { b.max[2] },
                );
                if pl.distance(pose.transform_point(c)) < -0.004 {
                    return true;
                }
            }
        }
    }
    let reach = 0.5
        * (gripper.finger_length_m
            + 2.0 * gripper.palm_depth_m
            + gripper.palm_width_m
            + gripper.max_opening_m);
    let (mut hit, mut inside) = (false, 0usize);
    // Points within 2 mm of a box face are not counted as inside it (noise on a surface the
    // fingers just touch); the grid test after extraction catches hidden surfaces.
    let shrink = 0.002;
    let within = |b: &graspmatch_core::Aabb, p: Vec3| {
        (0..3).all(|a| p[a] > b.min[a] + shrink && p[a] < b.max[a] - shrink)
    };
    index.near(pose.translation, reach, |i| {
        if hit {
            return;
        }
        let p = pose.inverse_transform_point(points[i as usize]);
        if within(&boxes.fingers[0], p) || within(&boxes.fingers[1], p) || within(&boxes.palm, p) {
            hit = true;
        } else if boxes.closing_region.contains(p.to_array()) {
            inside += 1;
        }
    });
    hit || inside < min_closing
}

/// The candidates the planner scores: collision-free grasps on the observed objects,
/// with their grids.
#[derive(Debug, Clone)]
pub struct Candidates {
    /// Each candidate's object cluster (0 = largest) and `world_from_gripper`.
    pub grasps: Vec<(usize, Pose)>,
    /// Each candidate's grid pyramid, extracted from the observations.
    pub pyramids: Vec<Pyramid>,
    /// The support plane, if one was found.
    pub plane: Option<Plane>,
    /// Object clusters found (point counts, largest first).
    pub clusters: Vec<usize>,
    /// Segmentation, sampling and extraction times (matching is zero).
    pub timings: PlanTimings,
}

/// Plans grasps from `obs` with `matcher` (whose gripper is `gripper`): [`candidates`],
/// scored, ranked and with near-duplicates suppressed.
pub fn plan(
    obs: &Observations,
    matcher: &Matcher<'_>,
    gripper: &Gripper,
    params: &PlanParams,
) -> Result<Plan, PlanError> {
    let spec = matcher.database().spec().clone();
    let Candidates {
        grasps: cands,
        pyramids,
        plane,
        clusters: objs,
        mut timings,
    } = candidates(obs, &spec, gripper, params)?;
    let t = Instant::now();
    let evals = matcher.evaluate_many(&pyramids, MatchMode::Pruned)?;
    let baseline = graspmatch_core::Baseline::new(&spec, gripper);
    let base: Vec<f64> = pyramids
        .iter()
        .map(|p| baseline.score(p.finest()))
        .collect();
    let ranked: Vec<f64> = evals
        .iter()
        .zip(&base)
        .map(|(e, &b)| match (params.score, &params.calibration) {
            (PlanScore::Matching, _) => e.score,
            (PlanScore::Probability, Some(c)) => c.probability(&graspmatch_core::Features {
                matching: e.score,
                baseline: b,
                known_fraction: e.known_fraction,
            }),
            _ => graspmatch_core::hybrid_score(e.score, b),
        })
        .collect();
    timings.matching = t.elapsed();

    let mut order: Vec<usize> = (0..cands.len()).collect();
    order.sort_by(|&a, &b| {
        ranked[b]
            .total_cmp(&ranked[a])
            .then(evals[b].neighbours.len().cmp(&evals[a].neighbours.len()))
            .then(a.cmp(&b))
    });
    let mut kept: Vec<PlannedGrasp> = Vec::new();
    for i in order {
        if kept.len() >= params.top_k {
            break;
        }
        let (c, pose) = cands[i];
        let duplicate = kept.iter().any(|k| {
            k.pose.translation.distance(pose.translation) < params.nms_distance_m
                && k.pose.rotation.angle_between(pose.rotation) < params.nms_angle_rad
        });
        if !duplicate {
            kept.push(PlannedGrasp {
                pose,
                cluster: c,
                evaluation: evals[i].clone(),
                baseline: base[i],
                score: ranked[i],
            });
        }
    }
    Ok(Plan {
        grasps: kept,
        plane,
        clusters: objs,
        scored: cands.len(),
        timings,
    })
}

/// The planner's candidates on `obs` for grids of `spec`: segment the scene, sample grasps
/// on the observed surfaces, drop those whose open gripper hits observed points or the
/// table, comes from below it, or reaches into unseen space next to a surface; stop at
/// `params.candidates`.
pub fn candidates(
    obs: &Observations,
    spec: &graspmatch_core::GridSpec,
    gripper: &Gripper,
    params: &PlanParams,
) -> Result<Candidates, PlanError> {
    let mut timings = PlanTimings::default();
    let t = Instant::now();
    let sensor = obs.origins().next().unwrap_or(Vec3::ZERO);
    let points: Vec<Vec3> = obs.points().collect();
    let plane = fit_plane(&points, sensor, params.plane_threshold_m, 300, params.seed);
    let in_region = |p: Vec3| {
        params
            .region
            .is_none_or(|[lo, hi]| (0..3).all(|a| p[a] >= lo[a] && p[a] <= hi[a]))
    };
    let above: Vec<u32> = (0..points.len() as u32)
        .filter(|&i| {
            let p = points[i as usize];
            in_region(p) && plane.is_none_or(|pl| pl.distance(p) > params.plane_threshold_m)
        })
        .collect();
    let objs = clusters(
        &points,
        &above,
        params.cluster_radius_m,
        params.min_cluster_points,
    );
    if objs.is_empty() {
        return Err(PlanError::Nothing(
            "no object found on the support plane (or in the region)".into(),
        ));
    }
    let chosen: Vec<(usize, &Vec<u32>)> = match params.cluster {
        Some(c) => match objs.get(c) {
            Some(o) => vec![(c, o)],
            None => {
                return Err(PlanError::Nothing(format!(
                    "no cluster {c}: {} found",
                    objs.len()
                )));
            }
        },
        None => objs.iter().enumerate().collect(),
    };
    // Each object's long axis: grasps close across it.
    let axes: Vec<Vec3> = objs
        .iter()
        .map(|ids| {
            let pts: Vec<Vec3> = ids.iter().map(|&i| points[i as usize]).collect();
            crate::scene::pca(&pts).1.x_axis
        })
        .collect();
    timings.segmentation = t.elapsed();

    let t = Instant::now();
    // Collision checks look at what stands on the table: table points are covered by the
    // plane test, and there are far more of them.
    // One point per 3 mm voxel is plenty for a collision test at the gripper's scale.
    let mut seen = std::collections::HashSet::new();
    let standing: Vec<Vec3> = points
        .iter()
        .copied()
        .filter(|&p| plane.is_none_or(|pl| pl.distance(p) > params.plane_threshold_m))
        .filter(|&p| {
            let v = (p / 0.003).floor();
            seen.insert((v.x as i32, v.y as i32, v.z as i32))
        })
        .collect();
    let standing_index = PointIndex::new(&standing, 0.02);
    let index = PointIndex::new(&points, 0.02);
    let mut rng = ChaCha8Rng::seed_from_u64(params.seed);
    let mut pool: Vec<(usize, u32)> = chosen
        .iter()
        .flat_map(|(c, ids)| ids.iter().map(move |&i| (*c, i)))
        .collect();
    pool.shuffle(&mut rng);
    let mut cands: Vec<(usize, Pose)> = Vec::new();
    let per_point = params.depths_m.len() * params.rotations.max(1);
    let batch = 256;
    let mut cursor = 0;
    let body = body_cells(spec, gripper, params.clearance_m.max(0.0));
    let mut pyramids: Vec<Pyramid> = Vec::new();
    let mut extraction = Duration::ZERO;
    while cands.len() < params.candidates && cursor < pool.len() {
        let slice = &pool[cursor..(cursor + batch).min(pool.len())];
        cursor += slice.len();
        let ids: Vec<u32> = slice.iter().map(|x| x.1).collect();
        let frames = normals(&points, &index, &ids, sensor, params.normal_radius_m);
        let found: Vec<(usize, Pose)> = slice
            .par_iter()
            .zip(&frames)
            .flat_map_iter(|(&(c, i), f)| {
                let mut out = Vec::with_capacity(per_point);
                if let Some((n, _)) = *f {
                    let x = -n;
                    if plane.is_none_or(|pl| x.dot(pl.normal) < 0.2) {
                        let across = x.cross(axes[c]).normalize_or_zero();
                        if across != Vec3::ZERO {
                            for r in 0..params.rotations.max(1) {
                                let a = std::f32::consts::PI * r as f32
                                    / params.rotations.max(1) as f32;
                                let y = Quat::from_axis_angle(x, a) * across;
                                for &d in &params.depths_m {
                                    let pose = gripper_pose(points[i as usize] + x * d, x, y);
                                    if !rejected(
                                        &standing,
                                        &standing_index,
                                        plane.as_ref(),
                                        gripper,
                                        &pose,
                                        params.min_closing_points,
                                    ) {
                                        out.push((c, pose));
                                    }
                                }
                            }
                        }
                    }
                }
                out.into_iter()
            })
            .collect();
        // Extract each candidate's grid; drop those reaching into unseen space next to a
        // surface; keep generating until enough are left to score.
        let te = Instant::now();
        let grids: Vec<Option<Pyramid>> = found
            .par_iter()
            .map(|(_, pose)| {
                let g = obs.extract(pose, spec);
                if may_collide(&g, &body) {
                    return Ok(None);
                }
                Pyramid::from_finest(spec, g).map(Some)
            })
            .collect::<Result<_, graspmatch_core::CoreError>>()?;
        extraction += te.elapsed();
        for (c, g) in found.into_iter().zip(grids) {
            if let Some(g) = g {
                cands.push(c);
                pyramids.push(g);
            }
        }
    }
    cands.truncate(params.candidates);
    pyramids.truncate(params.candidates);
    timings.sampling = t.elapsed() - extraction;
    timings.extraction = extraction;
    if cands.is_empty() {
        return Err(PlanError::Nothing(
            "no candidate grasp on the observed objects is free of observed points, the table \
             and surfaces that continue out of sight"
                .into(),
        ));
    }
    Ok(Candidates {
        grasps: cands,
        pyramids,
        plane,
        clusters: objs.iter().map(Vec::len).collect(),
        timings,
    })
}

/// The finest cells of the fingers and the palm, each box grown by `clearance_m` on every
/// side.
fn body_cells(spec: &graspmatch_core::GridSpec, gripper: &Gripper, clearance_m: f32) -> Vec<usize> {
    let n = spec.finest();
    let b = gripper.boxes();
    let grow = |a: graspmatch_core::gripper::Aabb| graspmatch_core::gripper::Aabb {
        min: a.min.map(|v| v - clearance_m),
        max: a.max.map(|v| v + clearance_m),
    };
    let (f0, f1, palm) = (grow(b.fingers[0]), grow(b.fingers[1]), grow(b.palm));
    let mut out = Vec::new();
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                let c = spec.cell_centre(0, [i, j, k]);
                if f0.contains(c) || f1.contains(c) || palm.contains(c) {
                    out.push(i + n * (j + n * k));
                }
            }
        }
    }
    out
}

/// Whether the open gripper may hit something: a finger or palm cell is occupied, or is
/// unknown next to an occupied cell (an observed surface continuing out of sight, as the
/// hidden side of an object does). Unknown cells away from every surface (out of view) are
/// no evidence either way and are allowed.
fn may_collide(g: &graspmatch_core::TriGrid, body: &[usize]) -> bool {
    use graspmatch_core::Cell;
    let n = g.n();
    body.iter().any(|&idx| match g.get_linear(idx) {
        Cell::Occupied => true,
        Cell::Empty => false,
        Cell::Unknown => {
            let (i, j, k) = (idx % n, (idx / n) % n, idx / (n * n));
            let mut near = false;
            for dk in -2i64..=2 {
                for dj in -2i64..=2 {
                    for di in -2i64..=2 {
                        let (a, b, c) = (i as i64 + di, j as i64 + dj, k as i64 + dk);
                        if a >= 0
                            && b >= 0
                            && c >= 0
                            && (a as usize) < n
                            && (b as usize) < n
                            && (c as usize) < n
                        {
                            near |= g.get(a as usize, b as usize, c as usize) == Cell::Occupied;
                        }
                    }
                }
            }
            near
        }
    })
}
