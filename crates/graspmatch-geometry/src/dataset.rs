//! Building the database entries of one object: stable poses, grasps in the paper's mix of
//! good, bad (spread over the bad range) and colliding, their quality, and their
//! perfect-information grids.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use glam::Vec3;
use graspmatch_core::{GridSpec, Gripper, Pyramid};
use parry3d::math::Pose;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::error::GeometryError;
use crate::mesh::Mesh;
use crate::quality::{Quality, QualityParams, evaluate_robust};
use crate::refine::{RefineLimits, RefineParams, refine};
use crate::sampling::{SamplingParams, antipodal, perturb};
use crate::scene::Scene;
use crate::stable::stable_poses;
use crate::voxelize::{Surroundings, perfect_grid};

/// How many grasps of each kind an object contributes, and how they are found.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DatasetParams {
    /// Good grasps kept per object (energy 0 to 10), at most.
    pub good_per_object: usize,
    /// Bad grasps kept per object, spread evenly over energy bins between 10 and 100.
    pub bad_per_object: usize,
    /// Number of equal-width energy bins the bad grasps are spread over.
    pub bad_bins: usize,
    /// Colliding grasps kept per object (energy −1).
    pub colliding_per_object: usize,
    /// Candidates evaluated (quality computed) per object before giving up on unfilled
    /// quotas; at most 20 times as many draws are made in all (most draws on a large object
    /// find no antipodal pair the gripper spans).
    pub max_candidates: usize,
    /// Rest the object on a support plane in its stable poses (`false`: free-floating, as
    /// in the paper).
    pub support_plane: bool,
    /// Share of candidate draws that perturb a known good grasp instead of sampling a new
    /// antipodal pair, once the good quota is full (they supply near misses).
    pub perturb_share: f64,
    /// The same share while good grasps are still wanted.
    pub perturb_share_while_good: f64,
    /// Most stable poses used per object.
    pub max_stable_poses: usize,
    /// Least probability of a stable pose to use it (the most probable is always used).
    pub min_pose_probability: f32,
    /// Candidate sampling.
    pub sampling: SamplingParams,
    /// The quality metric.
    pub quality: QualityParams,
    /// Local optimisation of each good grasp before it is kept, as the paper's planner-made
    /// database grasps were (off by default: such a database judges sampled grasps worse;
    /// docs/database-build.md).
    pub refine: RefineParams,
}

impl Default for DatasetParams {
    fn default() -> Self {
        Self {
            good_per_object: 67,
            bad_per_object: 90,
            bad_bins: 9,
            colliding_per_object: 10,
            max_candidates: 4000,
            support_plane: true,
            perturb_share: 0.7,
            perturb_share_while_good: 0.3,
            max_stable_poses: 3,
            min_pose_probability: 0.05,
            sampling: SamplingParams::default(),
            quality: QualityParams::default(),
            refine: RefineParams::default(),
        }
    }
}

impl DatasetParams {
    /// Checks every value (counts within reason, shares in [0, 1], lengths, angles and
    /// weights finite and in range), so that no parameter file can make a build panic or
    /// ask for more memory than a machine has. Errors name the field.
    pub fn validated(self) -> Result<Self, GeometryError> {
        fn check(
            ok: bool,
            field: &str,
            value: impl std::fmt::Display,
            range: &str,
        ) -> Result<(), GeometryError> {
            if ok {
                Ok(())
            } else {
                Err(GeometryError::InvalidParams(format!(
                    "{field} must be {range}, got {value}"
                )))
            }
        }
        let count = |field: &str, v: usize, lo: usize, hi: usize| {
            check((lo..=hi).contains(&v), field, v, &format!("{lo} to {hi}"))
        };
        let share = |field: &str, v: f64| check((0.0..=1.0).contains(&v), field, v, "in [0, 1]");
        let within = |field: &str, v: f32, lo: f32, hi: f32| {
            check(
                v.is_finite() && (lo..=hi).contains(&v),
                field,
                v,
                &format!("in [{lo}, {hi}]"),
            )
        };
        count("good_per_object", self.good_per_object, 0, 100_000)?;
        count("bad_per_object", self.bad_per_object, 0, 100_000)?;
        count("bad_bins", self.bad_bins, 1, 1_000)?;
        count(
            "colliding_per_object",
            self.colliding_per_object,
            0,
            100_000,
        )?;
        count("max_candidates", self.max_candidates, 1, 10_000_000)?;
        count("max_stable_poses", self.max_stable_poses, 1, 100)?;
        share("perturb_share", self.perturb_share)?;
        share("perturb_share_while_good", self.perturb_share_while_good)?;
        within("min_pose_probability", self.min_pose_probability, 0.0, 1.0)?;
        let s = &self.sampling;
        within("sampling.friction", s.friction, 0.0, 10.0)?;
        check(s.friction > 0.0, "sampling.friction", s.friction, "above 0")?;
        within(
            "sampling.max_depth_offset_m",
            s.max_depth_offset_m,
            0.0,
            0.5,
        )?;
        within(
            "sampling.max_upward_approach",
            s.max_upward_approach,
            -1.0,
            1.0,
        )?;
        count("sampling.approach_tries", s.approach_tries, 1, 1_000)?;
        share("sampling.free_approach_share", s.free_approach_share)?;
        within(
            "sampling.perturb_translation_m",
            s.perturb_translation_m,
            0.0,
            1.0,
        )?;
        within(
            "sampling.perturb_rotation_rad",
            s.perturb_rotation_rad,
            0.0,
            std::f32::consts::PI,
        )?;
        let q = &self.quality;
        count("quality.pad_rays_x", q.pad_rays_x, 1, 100)?;
        count("quality.pad_rays_z", q.pad_rays_z, 1, 100)?;
        within("quality.flat_tolerance_m", q.flat_tolerance_m, 0.0, 0.1)?;
        within("quality.friction", q.friction, 0.0, 10.0)?;
        check(q.friction > 0.0, "quality.friction", q.friction, "above 0")?;
        within("quality.contact_saturation", q.contact_saturation, 0.0, 1.0)?;
        check(
            q.contact_saturation > 0.0,
            "quality.contact_saturation",
            q.contact_saturation,
            "above 0",
        )?;
        for (field, w) in [
            ("quality.w_contact", q.w_contact),
            ("quality.w_alignment", q.w_alignment),
            ("quality.w_palm", q.w_palm),
            ("quality.w_force_closure", q.w_force_closure),
        ] {
            within(field, w, 0.0, 1.0e3)?;
        }
        within("quality.max_energy", q.max_energy, 0.0, 1.0e6)?;
        check(
            q.max_energy > 0.0,
            "quality.max_energy",
            q.max_energy,
            "above 0",
        )?;
        within(
            "quality.pose_errors.translation_m",
            q.pose_errors.translation_m,
            0.0,
            0.05,
        )?;
        within(
            "quality.pose_errors.rotation_deg",
            q.pose_errors.rotation_deg,
            0.0,
            45.0,
        )?;
        count("refine.steps", self.refine.steps, 0, 10_000)?;
        within("refine.translation_m", self.refine.translation_m, 0.0, 1.0)?;
        within(
            "refine.rotation_rad",
            self.refine.rotation_rad,
            0.0,
            std::f32::consts::PI,
        )?;
        Ok(self)
    }
}

/// One database grasp of an object.
#[derive(Debug, Clone, PartialEq)]
pub struct GraspSample {
    /// Index of the stable pose (0 when free-floating).
    pub stable_pose: u32,
    /// The gripper pose in the object's own frame.
    pub object_from_gripper: Pose,
    /// Its quality.
    pub quality: Quality,
    /// Its perfect-information pyramid.
    pub pyramid: Pyramid,
}

/// Where the time of one object's build went.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Timings {
    /// Stable poses and scene set-up.
    pub setup: Duration,
    /// Candidate sampling and collision checks.
    pub sampling: Duration,
    /// Quality evaluation.
    pub quality: Duration,
    /// Voxelisation and pyramids.
    pub voxelisation: Duration,
}

impl std::ops::AddAssign for Timings {
    fn add_assign(&mut self, o: Self) {
        self.setup += o.setup;
        self.sampling += o.sampling;
        self.quality += o.quality;
        self.voxelisation += o.voxelisation;
    }
}

/// The result of one object's build.
#[derive(Debug, Clone)]
pub struct ObjectDataset {
    /// The kept grasps: good first, then bad by energy bin, then colliding.
    pub samples: Vec<GraspSample>,
    /// Probabilities of the stable poses used.
    pub pose_probabilities: Vec<f32>,
    /// The stable poses used (`table_from_object`; the identity when free-floating), in the
    /// order [`GraspSample::stable_pose`] indexes.
    pub stable_poses: Vec<Pose>,
    /// Candidates evaluated.
    pub candidates: usize,
    /// Where the time went.
    pub timings: Timings,
}

/// Builds the grasps and grids of `mesh` (in its own frame, metres). Deterministic for a
/// given `seed`. Returns [`GeometryError::Interrupted`] soon after `stop` becomes true.
pub fn build_object(
    mesh: &Mesh,
    gripper: &Gripper,
    spec: &GridSpec,
    params: &DatasetParams,
    seed: u64,
    stop: &AtomicBool,
) -> Result<ObjectDataset, GeometryError> {
    let mut timings = Timings::default();
    let t0 = Instant::now();
    let poses: Vec<(Pose, f32)> = if params.support_plane {
        stable_poses(mesh, params.max_stable_poses, params.min_pose_probability)?
            .into_iter()
            .map(|p| (p.table_from_object, p.probability))
            .collect()
    } else {
        vec![(Pose::identity(), 1.0)]
    };
    let plane_z = params.support_plane.then_some(0.0);
    let scenes = poses
        .iter()
        .map(|(pose, _)| {
            let placed = mesh.transformed(|v| pose.transform_point(v));
            let areas = placed.area_table();
            Scene::new(placed, plane_z).map(|s| (s, areas))
        })
        .collect::<Result<Vec<_>, _>>()?;
    timings.setup = t0.elapsed();

    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let bins = params.bad_bins.max(1);
    let per_bin = params.bad_per_object.div_ceil(bins);
    let mut good: Vec<(u32, Pose, Quality)> = Vec::new();
    let mut bad: Vec<Vec<(u32, Pose, Quality)>> = vec![Vec::new(); bins];
    let mut colliding: Vec<(u32, Pose, Quality)> = Vec::new();
    let mut spare_bad: Vec<(u32, Pose, Quality)> = Vec::new();
    let mut last_antipodal: Vec<Option<Pose>> = vec![None; scenes.len()];
    let mut candidates = 0;
    let mut draws = 0;
    let full = |good: &Vec<_>, bad: &Vec<Vec<_>>, col: &Vec<_>| {
        good.len() >= params.good_per_object
            && bad.iter().all(|b: &Vec<_>| b.len() >= per_bin)
            && col.len() >= params.colliding_per_object
    };
    while candidates < params.max_candidates
        && draws < 20 * params.max_candidates
        && !full(&good, &bad, &colliding)
    {
        draws += 1;
        if stop.load(Ordering::Relaxed) {
            return Err(GeometryError::Interrupted);
        }
        let u: f32 = rng.random();
        let mut acc = 0.0;
        let pi = poses
            .iter()
            .position(|(_, p)| {
                acc += p;
                u < acc
            })
            .unwrap_or(poses.len() - 1);
        let (scene, areas) = &scenes[pi];
        let t = Instant::now();
        // Mostly antipodal draws; a share of perturbed ones for the bad range.
        let want_good = good.len() < params.good_per_object;
        let pose = match (
            rng.random_bool(if want_good {
                1.0 - params.perturb_share_while_good
            } else {
                1.0 - params.perturb_share
            }),
            last_antipodal[pi],
        ) {
            (false, Some(base)) => Some(perturb(&base, &params.sampling, &mut rng)),
            _ => antipodal(
                scene.mesh(),
                areas,
                scene,
                gripper,
                &params.sampling,
                &mut rng,
            ),
        };
        timings.sampling += t.elapsed();
        let Some(pose) = pose else { continue };
        if plane_z.is_some()
            && pose.transform_vector(Vec3::X).z > params.sampling.max_upward_approach
        {
            continue;
        }
        candidates += 1;
        let t = Instant::now();
        let q = evaluate_robust(scene, gripper, &pose, &params.quality);
        timings.quality += t.elapsed();
        let item = (pi as u32, pose, q);
        if q.energy < 0.0 {
            if colliding.len() < params.colliding_per_object {
                colliding.push(item);
            }
        } else if q.is_good() {
            // Only grasps that are kept are refined; later perturbations start from them.
            let kept = good.len() < params.good_per_object;
            let (pose, q) = if kept {
                let t = Instant::now();
                let limits = RefineLimits {
                    max_upward_approach: plane_z.map(|_| params.sampling.max_upward_approach),
                };
                let refined = refine(
                    scene,
                    gripper,
                    (pose, q),
                    &params.quality,
                    &params.refine,
                    limits,
                    &mut rng,
                );
                timings.quality += t.elapsed();
                refined
            } else {
                (pose, q)
            };
            last_antipodal[pi] = Some(pose);
            if kept {
                good.push((pi as u32, pose, q));
            }
        } else {
            let max = params.quality.max_energy;
            let b = (((q.energy - 10.0) / (max - 10.0) * bins as f32) as usize).min(bins - 1);
            if bad[b].len() < per_bin {
                bad[b].push(item);
            } else if spare_bad.len() < params.bad_per_object {
                spare_bad.push(item);
            }
        }
    }
    // Bins the object cannot fill are topped up from the others, up to the total.
    let mut bad_kept: Vec<_> = bad.into_iter().flatten().collect();
    bad_kept.sort_by(|a, b| a.2.energy.total_cmp(&b.2.energy));
    bad_kept.truncate(params.bad_per_object);
    let missing = params.bad_per_object - bad_kept.len();
    bad_kept.extend(spare_bad.into_iter().take(missing));

    let t = Instant::now();
    let kept: Vec<(u32, Pose, Quality)> =
        good.into_iter().chain(bad_kept).chain(colliding).collect();
    let samples = kept
        .into_iter()
        .map(|(pi, pose, quality)| {
            if stop.load(Ordering::Relaxed) {
                return Err(GeometryError::Interrupted);
            }
            let (scene, _) = &scenes[pi as usize];
            let grid = perfect_grid(scene.mesh(), &pose, spec, Surroundings { plane_z });
            let pyramid = Pyramid::from_finest(spec, grid)
                .map_err(|e| GeometryError::InvalidMesh(e.to_string()))?;
            Ok(GraspSample {
                stable_pose: pi,
                object_from_gripper: poses[pi as usize].0.inverse() * pose,
                quality,
                pyramid,
            })
        })
        .collect::<Result<Vec<_>, GeometryError>>()?;
    timings.voxelisation = t.elapsed();
    Ok(ObjectDataset {
        samples,
        pose_probabilities: poses.iter().map(|p| p.1).collect(),
        stable_poses: poses.iter().map(|p| p.0).collect(),
        candidates,
        timings,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parameters_out_of_range_are_refused_naming_the_field() {
        assert!(DatasetParams::default().validated().is_ok());
        let bad = |f: fn(&mut DatasetParams), field: &str| {
            let mut p = DatasetParams::default();
            f(&mut p);
            let e = p.validated().expect_err(field).to_string();
            assert!(e.starts_with(field), "{e}");
        };
        bad(|p| p.perturb_share = 1.5, "perturb_share");
        bad(
            |p| p.perturb_share_while_good = f64::NAN,
            "perturb_share_while_good",
        );
        bad(
            |p| p.sampling.max_depth_offset_m = -0.01,
            "sampling.max_depth_offset_m",
        );
        bad(|p| p.sampling.friction = 0.0, "sampling.friction");
        bad(|p| p.max_candidates = 1 << 40, "max_candidates");
        bad(|p| p.bad_bins = 0, "bad_bins");
        bad(
            |p| p.quality.max_energy = f32::INFINITY,
            "quality.max_energy",
        );
        bad(|p| p.refine.rotation_rad = -1.0, "refine.rotation_rad");
    }
}
