//! From registered views to the best grasps: segment the scene, sample candidates on the
//! observed surfaces, drop those whose open gripper hits observed points or the table or
//! that come from below it, score the rest by matching, suppress near-duplicates.

use std::time::{Duration, Instant};

use glam::{Vec2, Vec3};
use graspmatch_core::{Evaluation, Gripper, Matcher, Pyramid};
use graspmatch_geometry::Pose;
use graspmatch_sensor::Observations;
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::approach::{Context, SearchParams, poses_at};
use crate::footprint::Footprint;
use crate::holding::{Holding, HoldingScene};
use crate::hull::hull_centroid;
use crate::index::PointIndex;
use crate::refusal::{ObjectShape, Refusal, Tally, refuse};
use crate::scene::{Plane, SegmentParams, Segmentation, normals, segment};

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
    /// The poses tried around each sampled surface point.
    pub search: SearchParams,
    /// Search again, more finely, on objects the first search found no candidate on.
    pub finer_search: bool,
    /// Points the closing region must hold (no grasping of air).
    pub min_closing_points: usize,
    /// An object wider (across the table) and taller than the gripper's opening by more
    /// than this is refused without a search, metres (a large value turns the test off).
    /// The default, 5 cm, searches objects wider than the opening for a narrower part to
    /// pinch (a ball's cap, a blob's waist, a mug's handle); the clearance from the unseen
    /// side keeps those grasps off the part the view missed, and on objects more than 2 cm
    /// wider than the opening only a part that leaves the pads travel and meets them
    /// squarely is kept ([`Self::wide_part_travel_m`]), so that a 12 cm ball is still
    /// refused (docs/planning.md). An object wider than the opening that gets no grasp is
    /// refused as too wide either way.
    pub too_wide_margin_m: f32,
    /// No observed point may lie this close to a pad's inner face in the closing region,
    /// metres: the surface would most likely go on through the finger.
    pub pad_margin_m: f32,
    /// Least distance between the open gripper (fingers, palm) and the shape prior for the
    /// unseen side ([`mirrored`], where no view saw through it), metres: one view measures
    /// an object smaller than it is (an 8.53 cm ball as 8.2 cm), so fingers that only just
    /// clear the completed object graze the true one (docs/planning.md).
    pub unseen_clearance_m: f32,
    /// On an object measured more than 2 cm wider than the opening (searched up to
    /// [`Self::too_wide_margin_m`]), a grasp is kept only when the part between its fingers
    /// ([`Holding::observed_width`], with the shape prior for the unseen side) leaves at
    /// least this much of the opening free, metres, and the pads meet it squarely (see
    /// [`Self::wide_part_alignment`]): a mug's handle does, the cap of a ball too wide to
    /// hold does not.
    pub wide_part_travel_m: f32,
    /// The least [`Holding::contact_alignment`] of such a grasp (the cosine of the surface's
    /// tilt from the pads): a cap pinched at the fingertips meets them at a slant.
    pub wide_part_alignment: f32,
    /// A grasp whose level closing line leaves its object's outline on the table
    /// ([`crate::footprint::Footprint`], with the unseen side's prior) at more than this
    /// angle to the outline's normal, on either side, within the open pads, is dropped,
    /// radians (`None`: no test): it squeezes the object out, as a straight-down pinch
    /// across a box's corner does (45°, above the physics trial's friction cone of 38.7° by
    /// what a noisy outline adds, is a choice). Off by default: on the planning benchmark
    /// it changed one first grasp in 195 (a blob's, which held, for one that did not) and
    /// refused no box, whose pinches that fail are mostly tilted ones across an edge
    /// (docs/planning.md, "Measured, not kept").
    pub max_exit_angle_rad: Option<f32>,
    /// Move each candidate that passes the point tests along its closing axis so that the
    /// part between its fingers sits in the middle of the opening (kept only when the moved
    /// pose passes them too), as the database's antipodal grasps are. Off by default: on
    /// the planning benchmark it lowered the first grasp's success (0.815 to 0.785 after
    /// recalibrating on centred candidates) and left as many grasps touching a true mesh
    /// (docs/planning.md "Centred on the part").
    pub centre: bool,
    /// On an object measured about as wide as the opening or wider (within 1 cm of it),
    /// also try each approach as deep as its fingers clear what was seen and the unseen
    /// side's prior (the deepest free depth between the fixed ones, to 0.6 mm): a pinch of a
    /// ball's cap holds the deeper its pads reach. On by default: on the planning benchmark
    /// the first grasp held in 154 of 195 scenes against 151, every scene that changed a
    /// wide ball's or blob's (docs/planning.md "As deep as it clears").
    pub deepen: bool,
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
    /// The least score a returned grasp must have (its [`PlannedGrasp::score`], in
    /// [0, 1]); an object whose every candidate scores below it is refused. 0 by default:
    /// only a calibrated probability ([`DEFAULT_MIN_PROBABILITY`]) means the same on every
    /// database.
    pub min_score: f64,
}

/// The least calibrated probability of holding `graspmatch plan` returns a grasp with by
/// default, when it ranks by [`PlanScore::Probability`].
pub const DEFAULT_MIN_PROBABILITY: f64 = 0.2;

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
            search: SearchParams::default(),
            finer_search: true,
            min_closing_points: 15,
            pad_margin_m: 0.004,
            unseen_clearance_m: 0.002,
            wide_part_travel_m: 0.01,
            wide_part_alignment: 0.8,
            max_exit_angle_rad: None,
            too_wide_margin_m: 0.05,
            nms_distance_m: 0.01,
            nms_angle_rad: 0.35,
            score: PlanScore::Hybrid,
            clearance_m: 0.001,
            centre: false,
            deepen: true,
            calibration: None,
            min_score: 0.0,
        }
    }
}

impl PlanParams {
    /// The parameters of [`segment`]ing a scene.
    pub fn segmentation(&self) -> SegmentParams {
        SegmentParams {
            plane_threshold_m: self.plane_threshold_m,
            cluster_radius_m: self.cluster_radius_m,
            min_cluster_points: self.min_cluster_points,
            region: self.region,
            seed: self.seed,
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
    /// What the view says about holding it beyond its grid (the grasped object's lever).
    pub holding: Holding,
    /// The score it was ranked by ([`PlanParams::score`]; a calibration that reads the
    /// nearby score ranks by its screen), in [0, 1]; for a calibration with a selection
    /// map ([`graspmatch_core::Calibration::selected`]), that probability through the map:
    /// the chance that a grasp the planner returns holds.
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
    /// Candidates ranked: matched, or proven by the bound of their ranking value to rank
    /// below the grasps returned (`crate::ranking`).
    pub scored: usize,
    /// Candidates matched against the database.
    pub matched: usize,
    /// The objects no candidate was found on, and why.
    pub refusals: Vec<Refusal>,
    /// Where the time went.
    pub timings: PlanTimings,
}

/// Errors of planning.
#[derive(Debug, thiserror::Error)]
pub enum PlanError {
    /// Nothing to grasp.
    #[error("{0}")]
    Nothing(String),
    /// Objects were found, but no candidate grasp on any of them.
    #[error("no grasp found: {}", refusals_text(.0))]
    NoGrasp(Vec<Refusal>),
    /// Matching failed.
    #[error(transparent)]
    Core(#[from] graspmatch_core::CoreError),
}

fn refusals_text(r: &[Refusal]) -> String {
    r.iter()
        .map(|r| r.to_string())
        .collect::<Vec<_>>()
        .join("; ")
}

/// Why a pose was dropped by the point test.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reject {
    /// A finger or palm corner comes closer to the plane than the clearance.
    BelowTable,
    /// A finger or the palm holds an observed point.
    HitsPoints,
    /// The closing region holds too few points.
    Empty,
    /// A finger lies in unseen space under an observed surface, or the gripper comes
    /// within its clearance of the shape prior for the unseen side.
    Hidden,
}

/// The point test of a pose: the observed points it looks at and its limits.
#[derive(Debug, Clone, Copy)]
pub struct PointTest<'a> {
    /// Observed points standing on the table.
    pub points: &'a [Vec3],
    /// Their index.
    pub index: &'a PointIndex,
    /// The support plane, if any.
    pub plane: Option<&'a Plane>,
    /// The gripper.
    pub gripper: &'a Gripper,
    /// Its solid corners ([`crate::approach::body_corners`]).
    pub corners: &'a [Vec3],
    /// Points the closing region must hold.
    pub min_closing: usize,
    /// Least height of every gripper corner above the plane, metres.
    pub clearance_m: f32,
    /// Least distance of an observed point from a pad's inner face, metres.
    pub pad_margin_m: f32,
    /// The shape prior's points for the side the view missed ([`mirrored`], those no view
    /// saw through), their index, and the least distance the fingers and the palm must keep
    /// from them, metres: what one view shows of an object is smaller than it is, so the
    /// gripper must clear the completed object by more than the observed surfaces.
    pub unseen: Option<(&'a [Vec3], &'a PointIndex, f32)>,
}

/// Whether the open gripper at `pose` comes closer than `t.clearance_m` to the plane,
/// holds an observed point in a finger or the palm (more than 2 mm inside) or within
/// `t.pad_margin_m` of a pad's inner face (either side of it), holds fewer than
/// `t.min_closing` points in its closing region, or comes within the clearance of a point
/// of the unseen side's shape prior ([`Reject::Hidden`]).
pub fn rejected(t: &PointTest<'_>, pose: &Pose) -> Option<Reject> {
    let PointTest {
        points,
        index,
        plane,
        gripper,
        corners,
        min_closing,
        clearance_m,
        pad_margin_m,
        unseen,
    } = *t;
    let boxes = gripper.boxes();
    if let Some(pl) = plane {
        // A hair of slack: the table-aware depth puts the lowest corner exactly at the
        // clearance.
        let below = corners
            .iter()
            .any(|&c| pl.distance(pose.transform_point(c)) < clearance_m - 1e-4);
        if below {
            return Some(Reject::BelowTable);
        }
    }
    let (mut hit, mut inside) = (false, 0usize);
    let half_gap = boxes.closing_region.max[1];
    // Points within 2 mm of a box face are not counted as inside it (noise on a surface the
    // fingers just touch); the grid test after extraction catches hidden surfaces.
    let shrink = 0.002;
    let within = |b: &graspmatch_core::Aabb, p: Vec3| {
        (0..3).all(|a| p[a] > b.min[a] + shrink && p[a] < b.max[a] - shrink)
    };
    // The closing region and the pads' layers that `within` does not count.
    let mut at_pads = boxes.closing_region;
    at_pads.min[1] -= shrink;
    at_pads.max[1] += shrink;
    // Only points in a box count: the buckets overlapping the world-frame bounds of the
    // boxes' corners hold them all, and of those a bucket whose every point is too far
    // from all the boxes is skipped untested.
    let slack = index.bucket_reach();
    let grown = boxes.all().map(|b| b.grown(slack));
    let (lo, hi) = world_bounds(pose, &boxes.all());
    // Rounding in the transform: a point on a box's face may land a hair outside.
    let (lo, hi) = (lo - Vec3::splat(1e-5), hi + Vec3::splat(1e-5));
    index.in_box(lo, hi, |centre, ids| {
        let c = pose.inverse_transform_point(centre).to_array();
        if hit || !grown.iter().any(|b| b.contains(c)) {
            return;
        }
        for &i in ids {
            let p = pose.inverse_transform_point(points[i as usize]);
            if within(&boxes.fingers[0], p)
                || within(&boxes.fingers[1], p)
                || within(&boxes.palm, p)
            {
                hit = true;
                return;
            } else if at_pads.contains(p.to_array()) {
                // A surface at a pad's inner face as it opens fully most likely goes on
                // through the finger (a ball wider than the opening, seen from one side);
                // so does one in the layer of the finger the test above lets pass.
                if p.y.abs() > half_gap - pad_margin_m {
                    hit = true;
                    return;
                }
                inside += usize::from(boxes.closing_region.contains(p.to_array()));
            }
        }
    });
    if hit {
        return Some(Reject::HitsPoints);
    }
    if inside < min_closing {
        return Some(Reject::Empty);
    }
    if let Some((mirrored, m_index, margin)) = unseen {
        let margin = margin.max(0.0);
        let clear = [
            boxes.fingers[0].grown(margin),
            boxes.fingers[1].grown(margin),
            boxes.palm.grown(margin),
        ];
        let reach = clear.map(|b| b.grown(m_index.bucket_reach()));
        // A box grown by `margin` reaches at most `margin` × √3 further along a world axis.
        let out = Vec3::splat(margin * 1.75);
        let mut near = false;
        m_index.in_box(lo - out, hi + out, |centre, ids| {
            let c = pose.inverse_transform_point(centre).to_array();
            if near || !reach.iter().any(|b| b.contains(c)) {
                return;
            }
            near = ids.iter().any(|&i| {
                let p = pose
                    .inverse_transform_point(mirrored[i as usize])
                    .to_array();
                clear.iter().any(|b| b.contains(p))
            });
        });
        if near {
            return Some(Reject::Hidden);
        }
    }
    None
}

/// The world-frame bounds of `boxes` (gripper frame) at `pose`: the box around their
/// corners, metres.
fn world_bounds(pose: &Pose, boxes: &[graspmatch_core::Aabb]) -> (Vec3, Vec3) {
    let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    for b in boxes {
        for c in 0..8 {
            let corner = Vec3::from(std::array::from_fn(|a| {
                if c >> a & 1 == 1 { b.max[a] } else { b.min[a] }
            }));
            let w = pose.transform_point(corner);
            (lo, hi) = (lo.min(w), hi.max(w));
        }
    }
    (lo, hi)
}

/// The candidates the planner scores: collision-free grasps on the observed objects,
/// with their grids.
#[derive(Debug, Clone)]
pub struct Candidates {
    /// Each candidate's object cluster (0 = largest) and `world_from_gripper`.
    pub grasps: Vec<(usize, Pose)>,
    /// Each candidate's grid pyramid, extracted from the observations.
    pub pyramids: Vec<Pyramid>,
    /// What the view says about holding each candidate beyond its grid.
    pub holdings: Vec<Holding>,
    /// The support plane, if one was found.
    pub plane: Option<Plane>,
    /// Object clusters found (point counts, largest first).
    pub clusters: Vec<usize>,
    /// Each cluster's size as observed.
    pub shapes: Vec<ObjectShape>,
    /// The objects no candidate was found on, and why.
    pub refusals: Vec<Refusal>,
    /// What stopped the poses tried, per cluster.
    pub tallies: Vec<Tally>,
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
        holdings,
        plane,
        clusters: objs,
        shapes,
        mut refusals,
        tallies,
        mut timings,
    } = candidates(obs, &spec, gripper, params)?;
    let t = Instant::now();
    let baseline = graspmatch_core::Baseline::new(&spec, gripper);
    let base: Vec<f64> = pyramids
        .iter()
        .map(|p| baseline.score(p.finest()))
        .collect();
    let objects: Vec<usize> = cands.iter().map(|&(c, _)| c).collect();
    let poses: Vec<Pose> = cands.iter().map(|&(_, p)| p).collect();
    // Candidates are ranked by the screen's probability; the grasps returned are reported,
    // and held to the least score, on the scale of what such a selected grasp is worth
    // (the calibration's selection map; monotone, so the ranking is the same).
    let selection = match (params.score, &params.calibration) {
        (PlanScore::Probability, Some(c)) => c.selected,
        _ => None,
    };
    let reported = |v: f64| selection.map_or(v, |m| m.apply(v));
    let ranking = PlanParams {
        min_score: selection.map_or(params.min_score, |m| m.inverse(params.min_score)),
        ..params.clone()
    };
    let ranked = crate::ranking::match_bounded(
        matcher, &pyramids, &objects, &base, &holdings, &poses, &ranking,
    )?;
    timings.matching = t.elapsed();

    // Objects whose every candidate scores below the least score are refused: a grasp the
    // planner itself expects to fail is no answer. (An object's candidates left unmatched
    // are below it: `match_bounded` matched its others until one reached it, or all.)
    let mut best = vec![f64::NEG_INFINITY; objs.len()];
    for r in &ranked {
        best[objects[r.index]] = best[objects[r.index]].max(r.value);
    }
    for (c, &b) in best.iter().enumerate() {
        if b.is_finite() && b < ranking.min_score {
            refusals.push(refuse(
                c,
                &shapes[c],
                gripper,
                params.too_wide_margin_m,
                params.search.table_clearance_m,
                tallies[c],
                Some((reported(b), params.min_score)),
            ));
        }
    }
    refusals.sort_by_key(|r| r.cluster);
    let kept: Vec<PlannedGrasp> = crate::ranking::select(&ranked, &poses, &ranking)
        .into_iter()
        .map(|at| {
            let r = &ranked[at];
            PlannedGrasp {
                pose: poses[r.index],
                cluster: objects[r.index],
                evaluation: r.evaluation.clone(),
                baseline: base[r.index],
                holding: holdings[r.index],
                score: reported(r.value),
            }
        })
        .collect();
    if kept.is_empty() {
        return Err(PlanError::NoGrasp(refusals));
    }
    Ok(Plan {
        grasps: kept,
        plane,
        clusters: objs,
        scored: cands.len(),
        matched: ranked.len(),
        refusals,
        timings,
    })
}

/// The planner's candidates on `obs` for grids of `spec`: segment the scene, try poses
/// around sampled surface points ([`crate::approach::poses_at`]), drop those whose open
/// gripper hits observed points, comes within the clearance of the table or reaches into
/// unseen space next to a surface; stop at `params.candidates`. Objects the search finds
/// nothing on are searched again more finely; those still without a candidate are
/// [`Candidates::refusals`], and when every object is, the error says why for each.
pub fn candidates(
    obs: &Observations,
    spec: &graspmatch_core::GridSpec,
    gripper: &Gripper,
    params: &PlanParams,
) -> Result<Candidates, PlanError> {
    let mut timings = PlanTimings::default();
    let t = Instant::now();
    let seg = segment(obs, &params.segmentation());
    // The pads' features only where the ranking reads them (`db calibrate`'s screens read
    // the contacts' alignment since stop 37; older ones neither).
    let reads_pads = params.score == PlanScore::Probability
        && params
            .calibration
            .as_ref()
            .is_some_and(|c| c.screening().needs_pads());
    let holding = if reads_pads {
        HoldingScene::new(&seg).with_unseen(obs)
    } else {
        HoldingScene::new(&seg).without_pads()
    };
    let Segmentation {
        points,
        sensor,
        plane,
        band_m: band,
        objects: objs,
    } = seg;
    if objs.is_empty() {
        return Err(PlanError::Nothing(
            "no object found on the support plane (or in the region)".into(),
        ));
    }
    let chosen: Vec<usize> = match params.cluster {
        Some(c) if c < objs.len() => vec![c],
        Some(c) => {
            return Err(PlanError::Nothing(format!(
                "no cluster {c}: {} found",
                objs.len()
            )));
        }
        None => (0..objs.len()).collect(),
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
    // Collision checks look at what stands on the table: the table itself is the plane
    // test's, and there are far more of its points. One point per 3 mm voxel is plenty at
    // the gripper's scale.
    let standing: Vec<Vec3> = thinned(
        points
            .iter()
            .copied()
            .filter(|&p| plane.is_none_or(|pl| pl.distance(p) > band)),
    );
    // The shape prior for the unseen side of every object.
    let prior: Option<Vec<Vec3>> = plane.map(|pl| {
        objs.iter()
            .flat_map(|ids| {
                let pts: Vec<Vec3> = ids.iter().map(|&i| points[i as usize]).collect();
                mirrored(&pts, &pl)
            })
            .collect()
    });
    // Sizes with the shape prior for the unseen side: one view of a ball shows half its
    // depth, and a ball a little wider than the opening is then not refused but grazed.
    let shapes: Vec<ObjectShape> = objs
        .iter()
        .map(|ids| {
            let pts: Vec<Vec3> = ids.iter().map(|&i| points[i as usize]).collect();
            let mut whole = pts.clone();
            if let Some(pl) = &plane {
                whole.extend(mirrored(&pts, pl));
            }
            ObjectShape {
                points: pts.len(),
                ..ObjectShape::measure(&whole, plane.as_ref())
            }
        })
        .collect();
    tracing::debug!(?shapes, "object shapes");
    let world = World {
        obs,
        points: &points,
        index: PointIndex::new(&points, 0.02),
        standing_index: PointIndex::new(&standing, 0.02),
        standing: &standing,
        plane,
        band,
        heights: plane.map(|pl| Heights::new(pl, &standing)),
        completed: plane.zip(prior.as_ref()).map(|(pl, m)| {
            let mut all = standing.clone();
            all.extend_from_slice(m);
            Heights::new(pl, &all)
        }),
        // Thinned as `standing` is, for the point test's clearance, and only where no view
        // saw through.
        unseen: prior.as_ref().map(|m| {
            let thin = unseen(obs, m.iter().copied());
            let index = PointIndex::new(&thin, 0.02);
            (thin, index)
        }),
        sensor,
        spec,
        gripper,
        body: Body::new(spec, gripper, params.clearance_m.max(0.0)),
        corners: crate::approach::body_corners(gripper),
        finger_samples: finger_samples(gripper, 0.004),
        axes: &axes,
        footprints: objs
            .iter()
            .zip(&axes)
            .map(|(ids, &a)| match plane {
                Some(pl) => {
                    let pts: Vec<Vec3> = ids.iter().map(|&i| points[i as usize]).collect();
                    crate::scene::footprint_axis(&pts, &pl)
                }
                None => a,
            })
            .collect(),
        deepen: shapes
            .iter()
            .map(|s| params.deepen && s.too_wide(gripper.max_opening_m - DEEPEN_WITHIN_M))
            .collect(),
        params,
    };
    let mut out = Found {
        tallies: vec![Tally::default(); objs.len()],
        ..Found::default()
    };
    let mut rng = ChaCha8Rng::seed_from_u64(params.seed);
    let pool = |which: &[usize], rng: &mut ChaCha8Rng| {
        let mut pool: Vec<(usize, u32)> = which
            .iter()
            .flat_map(|&c| objs[c].iter().map(move |&i| (c, i)))
            .collect();
        pool.shuffle(rng);
        pool
    };
    // Objects far wider than the opening across the table and taller than it cannot be
    // closed on from any side (what one view shows of an object is a lower bound of its
    // size): refused without a search. Those a little wider are searched for a narrower
    // part (a ball's cap, a mug's handle).
    let chosen: Vec<usize> = chosen
        .into_iter()
        .filter(|&c| !shapes[c].too_wide(gripper.max_opening_m + params.too_wide_margin_m))
        .collect();
    let first = pool(&chosen, &mut rng);
    world.search(
        &first,
        &params.search,
        params.candidates,
        &mut out,
        &mut rng,
    )?;
    // A finer search on the objects the first found nothing on.
    let missing: Vec<usize> = chosen
        .iter()
        .copied()
        .filter(|&c| out.tallies[c].kept == 0)
        .collect();
    if params.finer_search && !missing.is_empty() {
        let again = pool(&missing, &mut rng);
        let budget = out.grasps.len() + params.candidates;
        world.search(&again, &params.search.finer(), budget, &mut out, &mut rng)?;
    }
    timings.sampling = t.elapsed() - out.extraction;
    timings.extraction = out.extraction;
    let asked: Vec<usize> = match params.cluster {
        Some(c) => vec![c],
        None => (0..objs.len()).collect(),
    };
    // Objects much wider than the opening keep only grasps of a narrower part.
    let wide: Vec<bool> = shapes
        .iter()
        .map(|s| s.too_wide(gripper.max_opening_m + WIDE_PART_MARGIN_M))
        .collect();
    if wide.iter().any(|&w| w) {
        // The pads' features, from the ranking's scene when it already measures them.
        let measured;
        let parts = if reads_pads {
            &holding
        } else {
            measured = holding.clone().with_pads().with_unseen(obs);
            &measured
        };
        let limit = (gripper.max_opening_m - params.wide_part_travel_m) / gripper.max_opening_m;
        let keep: Vec<bool> = out
            .grasps
            .iter()
            .map(|(c, pose)| {
                !wide[*c] || {
                    let h = parts.holding(pose, gripper);
                    h.observed_width <= limit && h.contact_alignment >= params.wide_part_alignment
                }
            })
            .collect();
        out.retain(&keep, |_| {});
    }
    if let (Some(pl), Some(max)) = (plane.as_ref(), params.max_exit_angle_rad) {
        drop_slanted(&mut out, &objs, &points, pl, obs, gripper, max);
    }
    let refusals: Vec<Refusal> = asked
        .iter()
        .copied()
        .filter(|&c| out.tallies[c].kept == 0)
        .map(|c| {
            refuse(
                c,
                &shapes[c],
                gripper,
                params.too_wide_margin_m,
                params.search.table_clearance_m,
                out.tallies[c],
                None,
            )
        })
        .collect();
    if out.grasps.is_empty() {
        return Err(PlanError::NoGrasp(refusals));
    }
    let holdings = out
        .grasps
        .iter()
        .map(|(_, pose)| holding.holding(pose, gripper))
        .collect();
    Ok(Candidates {
        holdings,
        grasps: out.grasps,
        pyramids: out.pyramids,
        plane,
        clusters: objs.iter().map(Vec::len).collect(),
        shapes,
        refusals,
        tallies: out.tallies,
        timings,
    })
}

/// The poses tried at one point: its cluster, each pose with why it was dropped (if it
/// was), and how many were not tried for the table.
type Tried = (usize, Vec<(Pose, Option<Reject>)>, usize);

/// Objects measured wider than the opening by more than this, metres, keep only grasps of
/// a narrower part ([`PlanParams::wide_part_travel_m`]).
const WIDE_PART_MARGIN_M: f32 = 0.02;

/// A closing axis counts as level for the outline test when its tilt from the support
/// plane is at most this (a sine, about 11.5°): the footprint is the cross-section a level
/// line meets.
const LEVEL_TILT: f32 = 0.2;

/// Drops the candidates of `out` whose level closing line leaves their object's outline
/// at more than `max` radians to its normal ([`PlanParams::max_exit_angle_rad`]), counting
/// them in the objects' tallies.
fn drop_slanted(
    out: &mut Found,
    objs: &[Vec<u32>],
    points: &[Vec3],
    plane: &Plane,
    obs: &Observations,
    gripper: &Gripper,
    max: f32,
) {
    let mut outlines: Vec<Option<Option<Footprint>>> = vec![None; objs.len()];
    let reach = 0.5 * gripper.max_opening_m;
    let keep: Vec<bool> = out
        .grasps
        .iter()
        .map(|(c, pose)| {
            let outline = outlines[*c].get_or_insert_with(|| {
                let pts: Vec<Vec3> = objs[*c].iter().map(|&i| points[i as usize]).collect();
                let side = unseen(obs, mirrored(&pts, plane).into_iter());
                Footprint::new(pts.into_iter().chain(side), plane)
            });
            outline
                .as_ref()
                .and_then(|f| {
                    f.exit_angle(pose.translation, pose.rotation * Vec3::Y, reach, LEVEL_TILT)
                })
                .is_none_or(|a| a <= max)
        })
        .collect();
    out.retain(&keep, |t| t.slanted += 1);
}

/// Objects measured wider and taller than the opening less this, metres (one view measures
/// a ball of 8.53 cm as 8.2), have each approach also tried as deep as its fingers clear.
const DEEPEN_WITHIN_M: f32 = 0.01;

/// Halvings of the interval between a free depth and the blocked one past it
/// ([`World::deepest_free`]): 10 mm apart, 0.6 mm after four.
const DEEPEN_STEPS: usize = 4;

/// What the search has found so far.
#[derive(Debug, Default)]
struct Found {
    grasps: Vec<(usize, Pose)>,
    pyramids: Vec<Pyramid>,
    tallies: Vec<Tally>,
    extraction: Duration,
}

impl Found {
    /// Keeps the candidates whose `keep` is true (one per candidate, in order) with their
    /// grids; each dropped one leaves its object's kept count and is told to `dropped` (its
    /// object's tally: what stopped it).
    fn retain(&mut self, keep: &[bool], mut dropped: impl FnMut(&mut Tally)) {
        let mut k = keep.iter();
        self.pyramids.retain(|_| *k.next().unwrap_or(&true));
        let mut k = keep.iter();
        let tallies = &mut self.tallies;
        self.grasps.retain(|(c, _)| {
            let kept = *k.next().unwrap_or(&true);
            if !kept {
                tallies[*c].kept -= 1;
                dropped(&mut tallies[*c]);
            }
            kept
        });
    }
}

/// The scene as the search sees it.
struct World<'a> {
    obs: &'a Observations,
    points: &'a [Vec3],
    index: PointIndex,
    standing: &'a [Vec3],
    standing_index: PointIndex,
    plane: Option<Plane>,
    band: f32,
    heights: Option<Heights>,
    /// `heights` with each object also mirrored through the vertical axis of its top
    /// ([`mirrored`]): for the grid test's unknown cells only.
    completed: Option<Heights>,
    /// The mirrored points alone where no view saw through them, thinned, and their index:
    /// what the gripper keeps [`PlanParams::unseen_clearance_m`] from.
    unseen: Option<(Vec<Vec3>, PointIndex)>,
    sensor: Vec3,
    spec: &'a graspmatch_core::GridSpec,
    gripper: &'a Gripper,
    body: Body,
    corners: Vec<Vec3>,
    /// Points filling the fingers at 4 mm spacing, gripper frame.
    finger_samples: Vec<Vec3>,
    axes: &'a [Vec3],
    footprints: Vec<Vec3>,
    /// Per object: measured within [`DEEPEN_WITHIN_M`] of the opening or wider, so that
    /// each approach is also tried as deep as its fingers clear ([`World::deepest_free`]).
    deepen: Vec<bool>,
    params: &'a PlanParams,
}

impl World<'_> {
    /// `pose` moved along its closing axis so that the part of the object between its
    /// fingers sits in the middle of the opening, if that moves it at all and the moved
    /// pose passes the point tests too (`test`); `None` otherwise.
    ///
    /// Candidates are placed through a sampled surface point, so most close off-centre:
    /// one finger passes the object with millimetres to spare (the observed side of a
    /// capsule's end, a ball seen smaller than it is) and touches first, pushing it. The
    /// database's grasps are antipodal, centred by construction. As GPD places its hand in
    /// the middle of the collision-free range along the closing axis, the part is measured
    /// on the observed points and the shape prior of the unseen side in the fingers' band
    /// (the pads' height, the fingers' length): the run of points along the closing axis,
    /// without a gap a finger fits through, that holds the pose's centre line.
    fn centred(&self, test: &PointTest<'_>, pose: &Pose) -> Option<Pose> {
        let boxes = self.gripper.boxes();
        let region = boxes.closing_region;
        let (hx, hz) = (region.max[0], region.max[2]);
        let half_gap = region.max[1];
        let reach = half_gap + self.gripper.finger_thickness_m + 0.02;
        let gap = self.gripper.finger_thickness_m;
        let band = graspmatch_core::Aabb {
            min: [-hx, -reach, -hz],
            max: [hx, reach, hz],
        };
        let (lo, hi) = world_bounds(pose, &[band]);
        let mut along: Vec<f32> = Vec::new();
        let mut collect = |pts: &[Vec3], index: &PointIndex| {
            index.in_box(lo, hi, |_, ids| {
                for &i in ids {
                    let p = pose.inverse_transform_point(pts[i as usize]);
                    if band.contains(p.to_array()) {
                        along.push(p.y);
                    }
                }
            });
        };
        collect(self.standing, &self.standing_index);
        if let Some((pts, index)) = &self.unseen {
            collect(pts, index);
        }
        if along.is_empty() {
            return None;
        }
        along.sort_by(f32::total_cmp);
        // The run holding the centre line (or the point nearest it).
        let start = along
            .iter()
            .enumerate()
            .min_by(|a, b| a.1.abs().total_cmp(&b.1.abs()))
            .map(|(i, _)| i)?;
        let (mut a, mut b) = (start, start);
        while a > 0 && along[a] - along[a - 1] < gap {
            a -= 1;
        }
        while b + 1 < along.len() && along[b + 1] - along[b] < gap {
            b += 1;
        }
        let (lo, hi) = (along[a], along[b]);
        if hi - lo >= 2.0 * half_gap {
            return None;
        }
        let shift = 0.5 * (lo + hi);
        if shift.abs() < 5e-4 {
            return None;
        }
        let moved = Pose::from_parts(
            pose.translation + pose.transform_vector(Vec3::Y) * shift,
            pose.rotation,
        );
        (rejected(test, &moved).is_none() && !self.finger_hidden(&moved)).then_some(moved)
    }

    /// For each run of `checked` poses at `point` with one orientation (the depths of one
    /// approach, [`poses_at`]), the deepest pose between its deepest free depth and the
    /// blocked one past it that passes the point tests too, when it is at least a
    /// millimetre deeper. A pinch of an object about as wide as the opening (a ball's cap)
    /// holds the deeper its pads reach, and the fixed depths, 10 mm apart, stop short.
    fn deepest_free(
        &self,
        test: &PointTest<'_>,
        point: Vec3,
        checked: &[(Pose, Option<Reject>)],
    ) -> Vec<Pose> {
        let blocked = |w: Option<Reject>| matches!(w, Some(Reject::HitsPoints | Reject::Hidden));
        let passes = |pose: &Pose| rejected(test, pose).is_none() && !self.finger_hidden(pose);
        let mut out = Vec::new();
        let mut start = 0;
        while start < checked.len() {
            let rot = checked[start].0.rotation;
            let mut end = start + 1;
            while end < checked.len() && checked[end].0.rotation == rot {
                end += 1;
            }
            let x = checked[start].0.transform_vector(Vec3::X);
            let depth = |p: &Pose| (p.translation - point).dot(x);
            let mut run: Vec<(f32, Option<Reject>)> = checked[start..end]
                .iter()
                .map(|(p, w)| (depth(p), *w))
                .collect();
            run.sort_by(|a, b| a.0.total_cmp(&b.0));
            // The deepest free depth with a blocked one right past it.
            if let Some(k) = (0..run.len().saturating_sub(1))
                .rev()
                .find(|&k| run[k].1.is_none() && blocked(run[k + 1].1))
            {
                let (mut lo, mut hi) = (run[k].0, run[k + 1].0);
                let at = |d: f32| Pose::from_parts(point + x * d, rot);
                for _ in 0..DEEPEN_STEPS {
                    let mid = 0.5 * (lo + hi);
                    if passes(&at(mid)) {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                if lo > run[k].0 + 0.001 {
                    out.push(at(lo));
                }
            }
            start = end;
        }
        out
    }

    /// Whether a finger of the gripper at `pose` lies under an observed surface (the
    /// grid test's prior, checked on points before any grid is extracted).
    fn finger_hidden(&self, pose: &Pose) -> bool {
        self.heights.as_ref().is_some_and(|h| {
            self.finger_samples.iter().any(|&q| {
                let p = pose.transform_point(q);
                self.plane.is_some_and(|pl| pl.distance(p) >= self.band)
                    && h.under_surface(p, 0.003)
            })
        })
    }

    /// Tries the poses of `search` around the points of `pool` in batches until `out`
    /// holds `budget` candidates or the pool is spent.
    fn search(
        &self,
        pool: &[(usize, u32)],
        search: &SearchParams,
        budget: usize,
        out: &mut Found,
        rng: &mut ChaCha8Rng,
    ) -> Result<(), PlanError> {
        let ctx = Context {
            plane: self.plane.as_ref(),
            corners: &self.corners,
            half_length_m: 0.5 * self.gripper.finger_length_m,
        };
        let test = PointTest {
            points: self.standing,
            index: &self.standing_index,
            plane: self.plane.as_ref(),
            gripper: self.gripper,
            corners: &self.corners,
            min_closing: self.params.min_closing_points,
            clearance_m: search.table_clearance_m,
            pad_margin_m: self.params.pad_margin_m,
            unseen: self
                .unseen
                .as_ref()
                .map(|(pts, idx)| (&pts[..], idx, self.params.unseen_clearance_m)),
        };
        let batch = 256;
        let mut cursor = 0;
        while out.grasps.len() < budget && cursor < pool.len() {
            let slice = &pool[cursor..(cursor + batch).min(pool.len())];
            cursor += slice.len();
            let ids: Vec<u32> = slice.iter().map(|x| x.1).collect();
            let frames = normals(
                self.points,
                &self.index,
                &ids,
                self.sensor,
                self.params.normal_radius_m,
            );
            // Every pose at every point, each with why it was dropped (if it was).
            let tried: Vec<Tried> = slice
                .par_iter()
                .zip(&frames)
                .map(|(&(c, i), f)| {
                    let mut poses = Vec::new();
                    let mut clipped = 0;
                    if let Some((n, _)) = *f {
                        clipped = poses_at(
                            self.points[i as usize],
                            n,
                            self.axes[c],
                            self.footprints[c],
                            &ctx,
                            search,
                            &mut poses,
                        );
                    }
                    let mut checked: Vec<(Pose, Option<Reject>)> = poses
                        .into_iter()
                        .map(|pose| {
                            let why = rejected(&test, &pose).map(Some).unwrap_or_else(|| {
                                self.finger_hidden(&pose).then_some(Reject::Hidden)
                            });
                            (pose, why)
                        })
                        .collect();
                    if self.deepen.get(c).copied().unwrap_or(false) {
                        let deeper = self.deepest_free(&test, self.points[i as usize], &checked);
                        checked.extend(deeper.into_iter().map(|p| (p, None)));
                    }
                    (c, checked, clipped)
                })
                .collect();
            let mut passed: Vec<(usize, Pose)> = Vec::new();
            for (c, checked, clipped) in tried {
                let t = &mut out.tallies[c];
                t.tried += checked.len() + clipped;
                t.below_table += clipped;
                for (pose, why) in checked {
                    match why {
                        None => passed.push((c, pose)),
                        Some(Reject::BelowTable) => t.below_table += 1,
                        Some(Reject::HitsPoints) => t.hits_points += 1,
                        Some(Reject::Empty) => t.empty += 1,
                        Some(Reject::Hidden) => t.unseen += 1,
                    }
                }
            }
            // Grids are the costly part: extract only as many as are still wanted, in a
            // random order, until enough pass the grid test.
            passed.shuffle(rng);
            let mut at = 0;
            while out.grasps.len() < budget && at < passed.len() {
                let want = (budget - out.grasps.len()).max(32);
                let chunk = &passed[at..(at + want).min(passed.len())];
                at += chunk.len();
                let te = Instant::now();
                // Centred only here, where a pose is about to cost a grid anyway.
                let grids: Vec<Option<(Pose, Pyramid)>> = chunk
                    .par_iter()
                    .map(|(_, pose)| {
                        let pose = match self.params.centre {
                            true => self.centred(&test, pose).unwrap_or(*pose),
                            false => *pose,
                        };
                        let g = self.obs.extract(&pose, self.spec);
                        if self.body.may_collide(
                            &g,
                            &pose,
                            self.plane.as_ref(),
                            self.band,
                            self.completed.as_ref(),
                        ) {
                            return Ok(None);
                        }
                        Pyramid::from_finest(self.spec, g).map(|g| Some((pose, g)))
                    })
                    .collect::<Result<_, graspmatch_core::CoreError>>()?;
                out.extraction += te.elapsed();
                for (&(c, _), g) in chunk.iter().zip(grids) {
                    match g {
                        Some((pose, g)) if out.grasps.len() < budget => {
                            out.tallies[c].kept += 1;
                            out.grasps.push((c, pose));
                            out.pyramids.push(g);
                        }
                        Some(_) => {}
                        None => out.tallies[c].unseen += 1,
                    }
                }
            }
        }
        Ok(())
    }
}

/// The first of `points` in each 3 mm voxel: plenty at the gripper's scale, for the point
/// tests.
fn thinned(points: impl Iterator<Item = Vec3>) -> Vec<Vec3> {
    let mut seen = std::collections::HashSet::new();
    points
        .filter(|&p| {
            let v = (p / 0.003).floor();
            seen.insert((v.x as i32, v.y as i32, v.z as i32))
        })
        .collect()
}

/// The points of a shape prior `prior`, thinned as [`thinned`] does, that no view of `obs`
/// saw to be free (its line of sight passing 3 mm or more before its return): what the
/// prior says of space the view did not see.
pub(crate) fn unseen(obs: &Observations, prior: impl Iterator<Item = Vec3>) -> Vec<Vec3> {
    thinned(prior)
        .into_iter()
        .filter(|&p| !obs.seen_free(p, 0.003))
        .collect()
}

/// `pts` (one object) reflected through the vertical axis of its top (the centroid of the
/// convex hull, on the plane, of its points within 5 mm of its highest: however densely
/// each part was seen): the shape prior for the side a single view does not see.
/// Spheres, boxes, cylinders and bottles are symmetric so; for others (a mug's handle) the
/// reflection adds phantom parts, which only ever make the collision test stricter, and
/// only in space that was not seen.
pub fn mirrored(pts: &[Vec3], plane: &Plane) -> Vec<Vec3> {
    let top = pts
        .iter()
        .map(|&p| plane.distance(p))
        .fold(f32::NEG_INFINITY, f32::max);
    // The centre of the crown's outline, not the mean of its points: a view samples the
    // near side of the top more densely than the far side, and the mean sat 5 mm towards
    // the camera on a lying capsule, so the reflected far end fell 1 cm short and a
    // fingertip went into it.
    let n = plane.normal;
    let (u, v) = n.any_orthonormal_pair();
    let crown: Vec<Vec2> = pts
        .iter()
        .filter(|&&p| plane.distance(p) > top - 0.005)
        .map(|&p| Vec2::new(p.dot(u), p.dot(v)))
        .collect();
    let Some(centre) = hull_centroid(&crown) else {
        return Vec::new();
    };
    let c = u * centre.x + v * centre.y;
    let cf = c - n * plane.distance(c);
    pts.iter()
        .map(|&p| {
            let h = plane.distance(p);
            let pf = p - n * h;
            2.0 * cf - pf + n * h
        })
        .collect()
}

/// The highest observed point above each 3 mm square of the support plane: objects rest
/// on the table, so unseen space under an observed surface is taken to be solid (a finger
/// placed there would be inside the object's hidden part, as inside a ball seen from
/// above).
struct Heights {
    plane: Plane,
    /// The highest point's height above the plane: nothing above it is under a surface.
    max_top: f32,
    u: Vec3,
    v: Vec3,
    top: std::collections::HashMap<
        (i32, i32),
        f32,
        std::hash::BuildHasherDefault<crate::index::KeyHasher>,
    >,
}

impl Heights {
    const CELL_M: f32 = 0.003;

    fn new(plane: Plane, points: &[Vec3]) -> Self {
        let (u, v) = plane.normal.any_orthonormal_pair();
        let mut top: std::collections::HashMap<_, f32, _> = Default::default();
        let mut h = Self {
            plane,
            max_top: f32::NEG_INFINITY,
            u,
            v,
            top: Default::default(),
        };
        for &p in points {
            let d = plane.distance(p);
            let e = top.entry(h.key(p)).or_insert(f32::NEG_INFINITY);
            *e = e.max(d);
            h.max_top = h.max_top.max(d);
        }
        h.top = top;
        h
    }

    fn key(&self, p: Vec3) -> (i32, i32) {
        (
            (p.dot(self.u) / Self::CELL_M).floor() as i32,
            (p.dot(self.v) / Self::CELL_M).floor() as i32,
        )
    }

    /// Whether world point `p` lies under an observed surface (by more than `margin_m`).
    fn under_surface(&self, p: Vec3, margin_m: f32) -> bool {
        self.top
            .get(&self.key(p))
            .is_some_and(|&t| t > self.plane.distance(p) + margin_m)
    }
}

/// Points filling both fingers at about `spacing_m`, gripper frame.
fn finger_samples(gripper: &Gripper, spacing_m: f32) -> Vec<Vec3> {
    let mut out = Vec::new();
    for b in gripper.boxes().fingers {
        let lo = Vec3::from(b.min);
        let hi = Vec3::from(b.max);
        let steps = ((hi - lo) / spacing_m).ceil().max(Vec3::ONE);
        let (nx, ny, nz) = (steps.x as usize, steps.y as usize, steps.z as usize);
        for i in 0..=nx {
            for j in 0..=ny {
                for k in 0..=nz {
                    let f = Vec3::new(
                        i as f32 / nx as f32,
                        j as f32 / ny as f32,
                        k as f32 / nz as f32,
                    );
                    out.push(lo + (hi - lo) * f);
                }
            }
        }
    }
    out
}

/// The finest cells of the fingers and the palm (each box grown by a clearance), with
/// their centres in the gripper frame.
struct Body {
    cells: Vec<(usize, Vec3)>,
    n: usize,
    cell_m: f32,
    half_m: f32,
}

impl Body {
    fn new(spec: &graspmatch_core::GridSpec, gripper: &Gripper, clearance_m: f32) -> Self {
        let n = spec.finest();
        let b = gripper.boxes();
        let grow = |a: graspmatch_core::gripper::Aabb| graspmatch_core::gripper::Aabb {
            min: a.min.map(|v| v - clearance_m),
            max: a.max.map(|v| v + clearance_m),
        };
        let (f0, f1, palm) = (grow(b.fingers[0]), grow(b.fingers[1]), grow(b.palm));
        let mut cells = Vec::new();
        for k in 0..n {
            for j in 0..n {
                for i in 0..n {
                    let c = spec.cell_centre(0, [i, j, k]);
                    if f0.contains(c) || f1.contains(c) || palm.contains(c) {
                        cells.push((i + n * (j + n * k), Vec3::from(c)));
                    }
                }
            }
        }
        Self {
            cells,
            n,
            cell_m: spec.side_m() / n as f32,
            half_m: 0.5 * spec.side_m(),
        }
    }

    /// Whether the open gripper at `pose` may hit something in grid `g` (extracted at
    /// `pose`): a finger or palm cell is occupied, or is unknown next to an occupied cell
    /// (an observed surface continuing out of sight, as the hidden side of an object
    /// does). Unknown cells away from every surface (out of view) are no evidence either
    /// way and are allowed, unless they lie under an observed surface (`heights`). Cells
    /// within `band` of the plane, and the occupied cells of the table's surface, are left
    /// to the plane test: the table is known to be solid below its surface, and its cells
    /// would otherwise keep every fingertip 6 mm off it.
    fn may_collide(
        &self,
        g: &graspmatch_core::TriGrid,
        pose: &Pose,
        plane: Option<&Plane>,
        band: f32,
        heights: Option<&Heights>,
    ) -> bool {
        use graspmatch_core::Cell;
        let n = self.n;
        // Plane distance of a point in the gripper frame: affine in it.
        let (base, normal) = match plane {
            Some(pl) => (
                pl.distance(pose.translation),
                pose.inverse_transform_vector(pl.normal),
            ),
            None => (f32::INFINITY, Vec3::ZERO),
        };
        let height = |q: Vec3| base + normal.dot(q);
        let centre = |i: usize, j: usize, k: usize| {
            Vec3::new(
                -self.half_m + (i as f32 + 0.5) * self.cell_m,
                -self.half_m + (j as f32 + 0.5) * self.cell_m,
                -self.half_m + (k as f32 + 0.5) * self.cell_m,
            )
        };
        self.cells.iter().any(|&(idx, local)| {
            if height(local) < band {
                return false;
            }
            match g.get_linear(idx) {
                Cell::Occupied => true,
                Cell::Empty => false,
                Cell::Unknown => {
                    let h_local = height(local);
                    if heights.is_some_and(|h| {
                        h_local + self.cell_m < h.max_top
                            && h.under_surface(pose.transform_point(local), self.cell_m)
                    }) {
                        return true;
                    }
                    let (i, j, k) = (idx % n, (idx / n) % n, idx / (n * n));
                    let lo = |v: usize| v.saturating_sub(2);
                    let hi = |v: usize| (v + 2).min(n - 1);
                    for c in lo(k)..=hi(k) {
                        for b in lo(j)..=hi(j) {
                            for a in lo(i)..=hi(i) {
                                if g.get(a, b, c) == Cell::Occupied
                                    && height(centre(a, b, c)) >= band
                                {
                                    return true;
                                }
                            }
                        }
                    }
                    false
                }
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_top_is_found_where_it_is_however_densely_each_side_was_seen() {
        let plane = Plane {
            normal: Vec3::Z,
            offset: 0.0,
        };
        // A flat top 6 × 2 cm centred on the origin: the near half seen at 0.5 mm spacing,
        // the far half at 3 mm, as a view from the +x side samples it.
        let mut pts = Vec::new();
        for i in 0..=120 {
            for j in 0..=40 {
                let (x, y) = (-0.03 + 0.0005 * i as f32, -0.01 + 0.0005 * j as f32);
                if x > 0.0 || (i % 6 == 0 && j % 6 == 0) {
                    pts.push(Vec3::new(x, y, 0.05));
                }
            }
        }
        let m = mirrored(&pts, &plane);
        // The far end (x = -3 cm) is where the near end reflects to.
        let near_end = pts.iter().map(|p| p.x).fold(f32::NEG_INFINITY, f32::max);
        let reflected = m.iter().map(|p| p.x).fold(f32::INFINITY, f32::min);
        assert!(
            (reflected + near_end).abs() < 0.002,
            "the near end at {near_end} reflects to {reflected}"
        );
    }

    #[test]
    fn mirrored_points_reflect_through_the_axis_of_the_top_at_their_height() {
        let plane = Plane {
            normal: Vec3::Z,
            offset: 0.01,
        };
        // The top at (0.1, 0.2); a point 3 cm off it on one side, 2 cm up.
        let pts = [Vec3::new(0.1, 0.2, 0.05), Vec3::new(0.13, 0.2, 0.03)];
        let m = mirrored(&pts, &plane);
        assert!(m[0].distance(pts[0]) < 1e-6);
        assert!(
            m[1].distance(Vec3::new(0.07, 0.2, 0.03)) < 1e-6,
            "{:?}",
            m[1]
        );
    }
}
