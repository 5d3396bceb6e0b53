//! The graspable feature score around a grasp: the mean of its scores at poses perturbed
//! as the physics trial perturbs its grasps ([`graspmatch_core::Feature::NearbyMatching`]).
//!
//! A grasp that matches well only where it was placed, to the millimetre, is one that a
//! robot's calibration error or the object's first slip undoes; the physics trial tries
//! each grasp at its nominal pose and at perturbed ones, and its outcome is the share that
//! held. On the new-object benchmark's calibration objects the mean score at eight such
//! poses adds to the score at the pose itself (docs/generalisation.md). The poses are drawn
//! from a seed made of the grasp's own pose, so the same grasp gets the same poses in
//! `evaluate`, `plan`, Python and the calibration.

use std::ops::Range;

use graspmatch_core::calibration::{NEARBY_POSES, NEARBY_SIGMA_DEG, NEARBY_SIGMA_M};
use graspmatch_core::{CoreError, MatchMode, Matcher, Pyramid};
use graspmatch_geometry::Pose;
use graspmatch_geometry::sampling::perturb_normal;
use graspmatch_sensor::Observations;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// The [`NEARBY_POSES`] poses around `pose` (`world_from_gripper`) whose scores
/// [`nearby_matching`] averages: deterministic in the pose's bits.
pub fn nearby_poses(pose: &Pose) -> Vec<Pose> {
    let mut seed = 0x9e37_79b9_7f4a_7c15u64;
    for v in pose
        .translation
        .to_array()
        .into_iter()
        .chain(pose.rotation.to_array())
    {
        // splitmix64's mixing step over each coordinate's bits.
        seed = (seed ^ u64::from(v.to_bits())).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        seed ^= seed >> 31;
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..NEARBY_POSES)
        .map(|_| perturb_normal(pose, NEARBY_SIGMA_M, NEARBY_SIGMA_DEG, &mut rng))
        .collect()
}

/// The mean graspable feature score of the grasp at `pose` over [`nearby_poses`]: each
/// pose's grid extracted from `obs` on the matcher's grid spec and matched (pruned, with
/// the database entries `excluded` left out: an empty range leaves none out), in [0, 1].
pub fn nearby_matching(
    obs: &Observations,
    matcher: &Matcher<'_>,
    pose: &Pose,
    excluded: Range<u32>,
) -> Result<f64, CoreError> {
    let spec = matcher.database().spec();
    let pyramids = nearby_poses(pose)
        .iter()
        .map(|p| Pyramid::from_finest(spec, obs.extract(p, spec)))
        .collect::<Result<Vec<_>, _>>()?;
    mean_score(matcher, &pyramids, excluded)
}

/// The mean graspable feature score of `pyramids` (a grasp's nearby grids, extracted
/// already), each matched pruned with the entries `excluded` left out; 0 for none.
pub fn mean_score(
    matcher: &Matcher<'_>,
    pyramids: &[Pyramid],
    excluded: Range<u32>,
) -> Result<f64, CoreError> {
    if pyramids.is_empty() {
        return Ok(0.0);
    }
    let mut sum = 0.0;
    for p in pyramids {
        sum += matcher
            .evaluate_excluding(p, MatchMode::Pruned, excluded.clone())?
            .score;
    }
    Ok(sum / pyramids.len() as f64)
}
