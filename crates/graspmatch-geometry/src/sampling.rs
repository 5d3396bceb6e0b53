//! Grasp candidates: antipodal sampling on the surface, and perturbations of them.
//!
//! An antipodal candidate starts at a surface point drawn uniformly by area; the closing
//! axis is the inward normal tilted at random inside the friction cone; the ray along it
//! must leave the object through a surface whose normal is also inside the cone, no wider
//! apart than the gripper opens. The grasp centre is the midpoint, the approach direction
//! is drawn around the closing axis, and the gripper is shifted along the approach axis by
//! a random depth. Perturbed candidates (a few centimetres, tens of degrees off) supply the
//! mediocre, bad and colliding grasps the database also needs.

use glam::{Mat3, Quat, Vec3};
use graspmatch_core::Gripper;
use parry3d::math::Pose;
use rand::{Rng, RngExt};
use serde::{Deserialize, Serialize};

use crate::mesh::Mesh;
use crate::scene::Scene;

/// Parameters of candidate sampling.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SamplingParams {
    /// Friction coefficient defining the cone the closing axis and both normals must lie in.
    pub friction: f32,
    /// Largest shift of the gripper along its approach axis from the contact midpoint,
    /// either way, metres.
    pub max_depth_offset_m: f32,
    /// Reject approach directions whose upward component exceeds this (the gripper would
    /// come from under the table); only with a support plane.
    pub max_upward_approach: f32,
    /// Approach directions tried around the closing axis of an antipodal pair.
    pub approach_tries: usize,
    /// Share of antipodal draws that keep the first collision-free approach (the others
    /// keep the first approach tried).
    pub free_approach_share: f64,
    /// Largest translation of a perturbed candidate, metres.
    pub perturb_translation_m: f32,
    /// Largest rotation of a perturbed candidate, radians.
    pub perturb_rotation_rad: f32,
}

impl Default for SamplingParams {
    fn default() -> Self {
        Self {
            friction: 0.5,
            max_depth_offset_m: 0.015,
            max_upward_approach: 0.2,
            approach_tries: 12,
            free_approach_share: 0.8,
            perturb_translation_m: 0.025,
            perturb_rotation_rad: 0.6,
        }
    }
}

/// The gripper pose with approach `x`, closing axis `y` (both unit, orthogonal) at `centre`.
pub fn gripper_pose(centre: Vec3, x: Vec3, y: Vec3) -> Pose {
    let z = x.cross(y);
    Pose::from_parts(
        centre,
        Quat::from_mat3(&Mat3::from_cols(x, y, z)).normalize(),
    )
}

/// The corners of the gripper's solid boxes (fingers, palm) in the gripper frame, metres.
pub fn body_corners(gripper: &Gripper) -> Vec<Vec3> {
    let b = gripper.boxes();
    [b.fingers[0], b.fingers[1], b.palm]
        .iter()
        .flat_map(|b| {
            (0..8).map(move |i| {
                Vec3::new(
                    if i & 1 == 0 { b.min[0] } else { b.max[0] },
                    if i & 2 == 0 { b.min[1] } else { b.max[1] },
                    if i & 4 == 0 { b.min[2] } else { b.max[2] },
                )
            })
        })
        .collect()
}

/// The deepest shift past `point` along approach `x` (closing axis `y`) at which every
/// corner of `corners` (gripper frame) stays `clearance_m` above a plane with unit normal
/// `up`, `point` being `height_m` above that plane, metres; infinite when the approach
/// does not go towards the plane. The table-aware depth of the sampler and the planner.
pub fn deepest_depth(
    point_height_m: f32,
    x: Vec3,
    y: Vec3,
    up: Vec3,
    corners: &[Vec3],
    clearance_m: f32,
) -> f32 {
    let down = -x.dot(up);
    if down <= 1e-6 {
        return f32::INFINITY;
    }
    let z = x.cross(y);
    let lowest = corners
        .iter()
        .map(|c| (x * c.x + y * c.y + z * c.z).dot(up))
        .fold(f32::INFINITY, f32::min);
    (point_height_m + lowest - clearance_m) / down
}

/// A unit vector within `angle` of unit `axis`, uniform over the cap.
fn in_cone(axis: Vec3, angle: f32, rng: &mut impl Rng) -> Vec3 {
    let cos_max = angle.cos();
    let c: f32 = rng.random_range(cos_max..=1.0);
    let s = (1.0 - c * c).max(0.0).sqrt();
    let phi: f32 = rng.random_range(0.0..std::f32::consts::TAU);
    let (u, v) = axis.any_orthonormal_pair();
    (axis * c + (u * phi.cos() + v * phi.sin()) * s).normalize()
}

/// One antipodal candidate, or `None` when this draw finds no antipodal pair.
pub fn antipodal(
    mesh: &Mesh,
    areas: &[f32],
    scene: &Scene,
    gripper: &Gripper,
    params: &SamplingParams,
    rng: &mut impl Rng,
) -> Option<Pose> {
    let cone = params.friction.atan();
    let (p1, n1) = mesh.sample_surface(areas, rng);
    if n1 == Vec3::ZERO {
        return None;
    }
    let y = in_cone(-n1, cone, rng);
    let hit = scene.cast(p1 + y * 1e-5, y, gripper.max_opening_m)?;
    if hit.normal.angle_between(y) > cone || hit.distance_m > gripper.max_opening_m - 0.002 {
        return None;
    }
    let centre = 0.5 * (p1 + hit.point);
    let (u, v) = y.any_orthonormal_pair();
    // Usually keep the first approach whose open gripper is free (as a planner would);
    // sometimes the first one at all, so colliding grasps are found too.
    let want_free = rng.random_bool(params.free_approach_share);
    let corners = body_corners(gripper);
    let mut first = None;
    for _ in 0..params.approach_tries.max(1) {
        let phi: f32 = rng.random_range(0.0..std::f32::consts::TAU);
        let x = u * phi.cos() + v * phi.sin();
        if scene.plane_z().is_some() && x.z > params.max_upward_approach {
            continue;
        }
        let mut depth: f32 =
            rng.random_range(-params.max_depth_offset_m..=params.max_depth_offset_m);
        // Table-aware depth, as the planner's: a grasp that would put a fingertip through
        // the table stops with its lowest corner just above it (how flat objects are held).
        if let Some(z) = scene.plane_z() {
            let deepest = deepest_depth(centre.z - z, x, y, Vec3::Z, &corners, 0.003);
            if deepest < depth && deepest >= -params.max_depth_offset_m - 0.02 {
                depth = deepest;
            }
        }
        let pose = gripper_pose(centre + x * depth, x, y);
        if !want_free || !scene.gripper_collides(gripper, &pose) {
            return Some(pose);
        }
        first.get_or_insert(pose);
    }
    first
}

/// `pose` moved by up to the configured translation and rotated by up to the configured
/// angle about a random axis through the grasp centre.
pub fn perturb(pose: &Pose, params: &SamplingParams, rng: &mut impl Rng) -> Pose {
    let axis = in_cone(Vec3::Z, std::f32::consts::PI, rng);
    let angle: f32 = rng.random_range(0.0..=params.perturb_rotation_rad);
    let shift = in_cone(Vec3::Z, std::f32::consts::PI, rng)
        * rng.random_range(0.0..=params.perturb_translation_m);
    Pose::from_parts(
        pose.translation + shift,
        (Quat::from_axis_angle(axis, angle) * pose.rotation).normalize(),
    )
}

/// A pose near `pose`: each position axis moved by a normal deviate of `sigma_m` (metres),
/// and a rotation about a uniformly random axis by a normal deviate of `sigma_deg`
/// (degrees). The physics trial's perturbation, and the nearby poses a calibration reads.
pub fn perturb_normal(pose: &Pose, sigma_m: f32, sigma_deg: f32, rng: &mut impl Rng) -> Pose {
    let mut normal = || -> f32 {
        // Box–Muller: two uniforms to one standard normal deviate.
        let u1: f32 = rng.random::<f32>().max(1e-7);
        let u2: f32 = rng.random();
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f32::consts::PI * u2).cos()
    };
    let shift = Vec3::new(normal(), normal(), normal()) * sigma_m;
    let axis = Vec3::new(normal(), normal(), normal())
        .try_normalize()
        .unwrap_or(Vec3::Z);
    let angle = normal() * sigma_deg.to_radians();
    // The rotation turns the gripper about its own centre, in the world.
    Pose::from_parts(
        pose.translation + shift,
        Quat::from_axis_angle(axis, angle) * pose.rotation,
    )
}
