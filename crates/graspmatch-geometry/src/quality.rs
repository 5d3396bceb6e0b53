//! The grasp quality metric that labels database grasps, in the spirit of the paper's
//! (its reference \[1\]): lower is better, 0 to 10 is a good grasp, above 10 bad, −1 a grasp
//! whose open gripper collides. The formula and constants are in `docs/quality.md`.
//!
//! Simulation: each finger pad is sampled by a grid of points on its inner face; rays from
//! them along the closing axis find where the finger stops (the nearest surface in its
//! path, at most the gripper's centre line). The pad lies flat when many of its rays hit
//! within [`QualityParams::flat_tolerance_m`] of that stop and the surface normals there
//! face the pad. The palm's distance to the object is measured the same way along the
//! approach axis. Two contacts hold against any wrench (force closure, two soft contacts)
//! when the line between the contact centres lies inside both friction cones.

use glam::{Quat, Vec3};
use graspmatch_core::Gripper;
use parry3d::math::Pose;
use serde::{Deserialize, Serialize};

use crate::scene::Scene;

/// Constants of the quality metric.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct QualityParams {
    /// Pad rays along the finger length.
    pub pad_rays_x: usize,
    /// Pad rays along the pad height.
    pub pad_rays_z: usize,
    /// A pad ray whose hit is within this of the finger's stop is in contact, metres.
    pub flat_tolerance_m: f32,
    /// Coulomb friction coefficient for the force-closure test.
    pub friction: f32,
    /// Fraction of a pad's rays in contact that counts as full contact (a line across the
    /// pad, as a curved surface gives a flat pad, is a quarter of a 6×4 pad).
    pub contact_saturation: f32,
    /// Weight of the pad contact term (1 − the worse pad's contact fraction over
    /// `contact_saturation`, clamped).
    pub w_contact: f32,
    /// Weight of the alignment term (1 − |n · y| of the worse pad).
    pub w_alignment: f32,
    /// Weight of the palm term (palm gap over finger length, clamped to 1).
    pub w_palm: f32,
    /// Weight of the force-closure term: how far the line between the contacts leaves the
    /// worse friction cone, as a fraction of the way from the cone's edge to 90°.
    pub w_force_closure: f32,
    /// Energy of a grasp where a finger touches nothing, and the largest energy.
    pub max_energy: f32,
    /// The energy under small pose errors ([`evaluate_robust`]). A database whose recorded
    /// parameters lack this table was labelled at the nominal pose only.
    #[serde(default = "PoseErrors::nominal_only")]
    pub pose_errors: PoseErrors,
}

/// The small pose errors a grasp's energy is taken over: the nominal pose and, along and
/// about each gripper axis, a shift of `±translation_m` and a turn of `±rotation_deg`
/// (12 more poses). The robust energy is the median of the 13 energies, an error pose whose
/// gripper collides counting as the largest energy.
///
/// Why: at the nominal pose alone a shift of 2.5 mm, less than one finest cell, turns a
/// quarter of the good grasps of the YCB objects bad (a tenth to above 30: the palm touches,
/// a pad slides off an edge, the contact normals leave the friction cone). The paper's
/// matching rests on the opposite ("a shift of 2.5 mm is typically not enough to
/// drastically change the quality of a grasp"), and no robot places its gripper better
/// than that; Dex-Net's robust metrics take quality under pose uncertainty for the same
/// reason. The median keeps a grasp good when most of its neighbourhood is good.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PoseErrors {
    /// Take the median over the error poses (`false`: the nominal pose's energy alone).
    pub enabled: bool,
    /// Shift along each gripper axis, metres.
    pub translation_m: f32,
    /// Turn about each gripper axis, degrees.
    pub rotation_deg: f32,
}

impl Default for PoseErrors {
    fn default() -> Self {
        Self {
            enabled: true,
            translation_m: 0.0025,
            rotation_deg: 3.0,
        }
    }
}

impl PoseErrors {
    /// The nominal pose only (the paper's literal metric; databases built before the robust
    /// energy existed).
    pub fn nominal_only() -> Self {
        Self {
            enabled: false,
            ..Self::default()
        }
    }

    /// The error poses in the gripper frame (`gripper_from_error_pose`), nominal first; one
    /// pose when disabled.
    pub fn stencil(&self) -> Vec<Pose> {
        let mut out = vec![Pose::identity()];
        if !self.enabled {
            return out;
        }
        let r = self.rotation_deg.to_radians();
        for axis in [Vec3::X, Vec3::Y, Vec3::Z] {
            for sign in [-1.0f32, 1.0] {
                out.push(Pose::from_parts(
                    axis * sign * self.translation_m,
                    Quat::IDENTITY,
                ));
                out.push(Pose::from_parts(
                    Vec3::ZERO,
                    Quat::from_axis_angle(axis, sign * r),
                ));
            }
        }
        out
    }
}

impl Default for QualityParams {
    fn default() -> Self {
        Self {
            pad_rays_x: 6,
            pad_rays_z: 4,
            flat_tolerance_m: 0.003,
            friction: 0.5,
            contact_saturation: 0.25,
            w_contact: 10.0,
            w_alignment: 20.0,
            w_palm: 5.0,
            w_force_closure: 60.0,
            max_energy: 100.0,
            pose_errors: PoseErrors::default(),
        }
    }
}

/// The parts of a grasp's quality.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Quality {
    /// The energy: −1 colliding, 0 best, up to `max_energy`. Good when in [0, 10].
    pub energy: f32,
    /// Fraction of each pad's rays in contact (−y pad, +y pad).
    pub contact: [f32; 2],
    /// Mean |n · y| over each pad's contacts.
    pub alignment: [f32; 2],
    /// Distance from the palm to the object along the approach axis, metres.
    pub palm_gap_m: f32,
    /// Distance between the closed pads, metres (the grasped width).
    pub width_m: f32,
    /// Whether the two contacts are in force closure.
    pub force_closure: bool,
    /// The energy at the nominal pose alone (equal to `energy` when pose errors are off).
    pub nominal_energy: f32,
}

impl Quality {
    /// A colliding grasp.
    pub fn colliding() -> Self {
        Self {
            energy: -1.0,
            contact: [0.0; 2],
            alignment: [0.0; 2],
            palm_gap_m: 0.0,
            width_m: 0.0,
            force_closure: false,
            nominal_energy: -1.0,
        }
    }

    /// The paper's label: 0 ≤ energy ≤ 10.
    pub fn is_good(&self) -> bool {
        (0.0..=10.0).contains(&self.energy)
    }
}

/// One finger's closing: where it stops, and how its pad meets the surface.
struct PadContact {
    travel_m: f32,
    fraction: f32,
    alignment: f32,
    centre: Vec3,
    normal: Vec3,
}

/// The quality of the grasp at `world_from_gripper` under the pose errors of
/// `params.pose_errors`: the nominal pose's parts (contacts, alignment, palm gap, width)
/// with the robust energy. A grasp whose nominal pose collides is colliding.
pub fn evaluate_robust(
    scene: &Scene,
    gripper: &Gripper,
    world_from_gripper: &Pose,
    params: &QualityParams,
) -> Quality {
    let nominal = evaluate(scene, gripper, world_from_gripper, params);
    evaluate_robust_below(
        scene,
        gripper,
        world_from_gripper,
        params,
        nominal,
        f32::INFINITY,
    )
    .unwrap_or(nominal)
}

/// [`evaluate_robust`] given the nominal pose's quality, when its energy is below `bound`;
/// `None` as soon as enough error poses are at or above `bound` that the median cannot be
/// below it (a refused downhill step then costs a few evaluations, not thirteen).
/// Colliding grasps (nominal energy −1) are returned as they are.
pub fn evaluate_robust_below(
    scene: &Scene,
    gripper: &Gripper,
    world_from_gripper: &Pose,
    params: &QualityParams,
    nominal: Quality,
    bound: f32,
) -> Option<Quality> {
    if !params.pose_errors.enabled || nominal.energy < 0.0 {
        return (nominal.energy < bound || nominal.energy < 0.0).then_some(nominal);
    }
    let stencil = params.pose_errors.stencil();
    let n = stencil.len();
    // The median is sorted[n / 2]; it is below `bound` unless more than n - n/2 - 1
    // energies are at or above it.
    let most_at_or_above = n - n / 2 - 1;
    let mut energies = Vec::with_capacity(n);
    energies.push(nominal.energy);
    let mut at_or_above = usize::from(nominal.energy >= bound);
    for e in stencil.iter().skip(1) {
        if at_or_above > most_at_or_above {
            return None;
        }
        let q = evaluate(scene, gripper, &(*world_from_gripper * *e), params);
        let energy = if q.energy < 0.0 {
            params.max_energy
        } else {
            q.energy
        };
        at_or_above += usize::from(energy >= bound);
        energies.push(energy);
    }
    if at_or_above > most_at_or_above {
        return None;
    }
    energies.sort_by(f32::total_cmp);
    Some(Quality {
        energy: energies[n / 2],
        ..nominal
    })
}

/// The quality of the grasp at `world_from_gripper`, at that pose alone.
pub fn evaluate(
    scene: &Scene,
    gripper: &Gripper,
    world_from_gripper: &Pose,
    params: &QualityParams,
) -> Quality {
    if scene.gripper_collides(gripper, world_from_gripper) {
        return Quality::colliding();
    }
    let half_open = 0.5 * gripper.max_opening_m;
    let pads: Vec<Option<PadContact>> = [-1.0f32, 1.0]
        .iter()
        .map(|&side| close_finger(scene, gripper, world_from_gripper, params, side, half_open))
        .collect();
    let (Some(l), Some(r)) = (&pads[0], &pads[1]) else {
        return Quality {
            energy: params.max_energy,
            contact: [0.0; 2],
            alignment: [0.0; 2],
            palm_gap_m: palm_gap(scene, gripper, world_from_gripper),
            width_m: 0.0,
            force_closure: false,
            nominal_energy: params.max_energy,
        };
    };
    let palm = palm_gap(scene, gripper, world_from_gripper);
    let cone = params.friction.atan();
    let axis = (r.centre - l.centre).normalize_or_zero();
    // The left pad pushes along +y into the surface whose outward normal faces it; the
    // contacts are in force closure when the line between them is inside both cones.
    let worst = if axis == Vec3::ZERO || l.normal == Vec3::ZERO || r.normal == Vec3::ZERO {
        std::f32::consts::FRAC_PI_2
    } else {
        axis.angle_between(-l.normal)
            .max((-axis).angle_between(-r.normal))
    };
    let force_closure = worst <= cone;
    let fc = ((worst - cone) / (std::f32::consts::FRAC_PI_2 - cone)).clamp(0.0, 1.0);
    let f = 1.0 - (l.fraction.min(r.fraction) / params.contact_saturation.max(1e-6)).min(1.0);
    let a = 1.0 - l.alignment.min(r.alignment);
    let p = (palm / gripper.finger_length_m).clamp(0.0, 1.0);
    let energy = (params.w_contact * f
        + params.w_alignment * a
        + params.w_palm * p
        + params.w_force_closure * fc)
        .clamp(0.0, params.max_energy);
    Quality {
        energy,
        contact: [l.fraction, r.fraction],
        alignment: [l.alignment, r.alignment],
        palm_gap_m: palm,
        width_m: (gripper.max_opening_m - l.travel_m - r.travel_m).max(0.0),
        force_closure,
        nominal_energy: energy,
    }
}

fn close_finger(
    scene: &Scene,
    gripper: &Gripper,
    world_from_gripper: &Pose,
    params: &QualityParams,
    side: f32,
    half_open: f32,
) -> Option<PadContact> {
    let dir = world_from_gripper.transform_vector(Vec3::new(0.0, -side, 0.0));
    let (nx, nz) = (params.pad_rays_x.max(1), params.pad_rays_z.max(1));
    let mut hits = Vec::with_capacity(nx * nz);
    for ix in 0..nx {
        for iz in 0..nz {
            let x = -0.5 * gripper.finger_length_m
                + (ix as f32 + 0.5) * gripper.finger_length_m / nx as f32;
            let z =
                -0.5 * gripper.pad_height_m + (iz as f32 + 0.5) * gripper.pad_height_m / nz as f32;
            let origin = world_from_gripper.transform_point(Vec3::new(x, side * half_open, z));
            if let Some(h) = scene.cast(origin, dir, half_open) {
                hits.push(h);
            }
        }
    }
    let travel = hits
        .iter()
        .map(|h| h.distance_m)
        .fold(f32::INFINITY, f32::min);
    if !travel.is_finite() {
        return None;
    }
    let contacts: Vec<_> = hits
        .iter()
        .filter(|h| h.distance_m <= travel + params.flat_tolerance_m)
        .collect();
    let count = contacts.len() as f32;
    let centre = contacts.iter().map(|h| h.point).sum::<Vec3>() / count;
    let normal = contacts
        .iter()
        .map(|h| h.normal)
        .sum::<Vec3>()
        .normalize_or_zero();
    let alignment = contacts
        .iter()
        .map(|h| h.normal.dot(dir).abs())
        .sum::<f32>()
        / count;
    Some(PadContact {
        travel_m: travel,
        fraction: count / (nx * nz) as f32,
        alignment,
        centre,
        normal,
    })
}

/// Distance from the palm's front face to the object along the approach axis (rays over
/// the closing region's cross-section), or the finger length plus the opening when the
/// object is not in front of the palm at all.
pub fn palm_gap(scene: &Scene, gripper: &Gripper, world_from_gripper: &Pose) -> f32 {
    let dir = world_from_gripper.transform_vector(Vec3::X);
    let far = gripper.finger_length_m + gripper.max_opening_m;
    let x0 = -0.5 * gripper.finger_length_m;
    let mut best = far;
    for iy in 0..5 {
        for iz in 0..3 {
            let y = -0.5 * gripper.max_opening_m + (iy as f32 + 0.5) * gripper.max_opening_m / 5.0;
            let z = -0.5 * gripper.pad_height_m + (iz as f32 + 0.5) * gripper.pad_height_m / 3.0;
            let o = world_from_gripper.transform_point(Vec3::new(x0, y, z));
            if let Some(h) = scene.cast(o, dir, far) {
                best = best.min(h.distance_m);
            }
        }
    }
    best
}
