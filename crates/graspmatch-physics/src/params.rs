//! Parameters of a physics trial (see `docs/physics.md` for why each value).

use serde::{Deserialize, Serialize};

use crate::error::PhysicsError;

/// How the object is turned into a rigid body.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ObjectParams {
    /// Uniform density of the object, kg/m³ (mass = density × volume of the decomposition).
    pub density_kg_m3: f32,
    /// Coulomb friction coefficient of the object's surface.
    pub friction: f32,
    /// V-HACD voxel resolution along the longest side of the object.
    pub vhacd_resolution: u32,
    /// V-HACD concavity threshold (fraction of the object's size).
    pub vhacd_concavity: f32,
    /// Most convex parts kept.
    pub vhacd_max_hulls: u32,
}

impl Default for ObjectParams {
    fn default() -> Self {
        Self {
            density_kg_m3: 400.0,
            friction: 0.8,
            vhacd_resolution: 48,
            vhacd_concavity: 0.01,
            vhacd_max_hulls: 24,
        }
    }
}

/// The gripper's behaviour and the trial's phases.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrialParams {
    /// Simulation time step, seconds.
    pub timestep_s: f32,
    /// Solver iterations per step.
    pub solver_iterations: usize,
    /// Natural frequency of the contact springs, hertz. Rapier's default (30 Hz) is tuned
    /// for game scenes; a 40 N squeeze on a 100 g object would sink the pads centimetres in.
    pub contact_frequency_hz: f32,
    /// Closing speed of each finger, m/s.
    pub close_speed_m_s: f32,
    /// Most force each finger's motor applies along the closing axis, newtons.
    pub finger_force_n: f32,
    /// The squeeze as a multiple of the object's weight, capped at `finger_force_n` and
    /// at least [`MIN_FINGER_FORCE_N`] (0: always `finger_force_n`). A force-controlled
    /// gripper is set for the object, and rapier's contact springs scale with the bodies'
    /// masses: a 40 N squeeze drives the pads straight through a 1.5 cm, 1.4 g cube.
    pub force_per_weight: f32,
    /// Mass of each finger, kg: the most, see `finger_mass_per_object`.
    pub finger_mass_kg: f32,
    /// Each finger's mass as a multiple of the object's, capped at `finger_mass_kg` and at
    /// least [`MIN_FINGER_MASS_KG`] (0: always `finger_mass_kg`): rapier's solver loses
    /// a gram-light object squeezed between fingers 150 times heavier.
    pub finger_mass_per_object: f32,
    /// Coulomb friction coefficient of the finger pads.
    pub pad_friction: f32,
    /// Time after the fingers stop moving before the lift starts, seconds.
    pub squeeze_s: f32,
    /// Height of the lift, metres.
    pub lift_m: f32,
    /// Duration of the lift, seconds.
    pub lift_s: f32,
    /// Amplitude of the shake's translation, metres.
    pub shake_amplitude_m: f32,
    /// Amplitude of the shake's twist about the approach axis, degrees.
    pub shake_twist_deg: f32,
    /// Frequency of the shake, hertz.
    pub shake_frequency_hz: f32,
    /// Full shake cycles.
    pub shake_cycles: u32,
    /// Still hold after the shake, seconds.
    pub hold_s: f32,
    /// Least share of the lift the object's centre of mass must have risen to count as held
    /// (an object may swing about the closing axis and hang below the pads).
    pub min_lift_share: f32,
    /// Trials per grasp: the nominal pose, then perturbed ones.
    pub trials: u32,
    /// Standard deviation of the position perturbation along each axis, metres.
    pub perturb_position_m: f32,
    /// Standard deviation of the rotation perturbation, degrees.
    pub perturb_rotation_deg: f32,
}

impl Default for TrialParams {
    fn default() -> Self {
        Self {
            timestep_s: 1.0 / 1000.0,
            solver_iterations: 4,
            contact_frequency_hz: 500.0,
            close_speed_m_s: 0.15,
            finger_force_n: 40.0,
            force_per_weight: 50.0,
            finger_mass_kg: 0.2,
            finger_mass_per_object: 10.0,
            pad_friction: 0.8,
            squeeze_s: 0.1,
            lift_m: 0.15,
            lift_s: 0.5,
            shake_amplitude_m: 0.02,
            shake_twist_deg: 10.0,
            shake_frequency_hz: 2.0,
            shake_cycles: 2,
            hold_s: 0.3,
            min_lift_share: 0.25,
            trials: 3,
            perturb_position_m: 0.003,
            perturb_rotation_deg: 3.0,
        }
    }
}

/// The least finger mass [`TrialParams::finger_mass_per_object`] scales to, kg.
pub const MIN_FINGER_MASS_KG: f32 = 0.02;

/// The least squeeze [`TrialParams::force_per_weight`] scales to, newtons.
pub const MIN_FINGER_FORCE_N: f32 = 2.0;

impl TrialParams {
    /// Each finger's mass for an object of `mass_kg`, kg.
    pub fn finger_mass_for(&self, mass_kg: f32) -> f32 {
        if self.finger_mass_per_object > 0.0 {
            (self.finger_mass_per_object * mass_kg)
                .max(MIN_FINGER_MASS_KG)
                .min(self.finger_mass_kg)
        } else {
            self.finger_mass_kg
        }
    }

    /// The squeeze of each finger on an object of `mass_kg`, newtons.
    pub fn grip_force_n(&self, mass_kg: f32) -> f32 {
        if self.force_per_weight > 0.0 {
            (self.force_per_weight * mass_kg * 9.81)
                .max(MIN_FINGER_FORCE_N)
                .min(self.finger_force_n)
        } else {
            self.finger_force_n
        }
    }
}

/// Both parameter sets, as stored in a database's build record.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PhysicsParams {
    /// The object body.
    pub object: ObjectParams,
    /// The trial.
    pub trial: TrialParams,
}

impl PhysicsParams {
    /// The friction coefficient of a pad on the object's surface as the trial simulates it:
    /// rapier's default rule, the mean of the two bodies' coefficients.
    pub fn pad_contact_friction(&self) -> f32 {
        0.5 * (self.object.friction + self.trial.pad_friction)
    }

    /// Checks every value is finite and in range.
    pub fn validate(&self) -> Result<(), PhysicsError> {
        let t = &self.trial;
        let o = &self.object;
        let positive = [
            ("object.density_kg_m3", o.density_kg_m3),
            ("trial.timestep_s", t.timestep_s),
            ("trial.contact_frequency_hz", t.contact_frequency_hz),
            ("trial.close_speed_m_s", t.close_speed_m_s),
            ("trial.finger_force_n", t.finger_force_n),
            ("trial.finger_mass_kg", t.finger_mass_kg),
            ("trial.lift_m", t.lift_m),
            ("trial.lift_s", t.lift_s),
            ("trial.shake_frequency_hz", t.shake_frequency_hz),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(PhysicsError::BadParams(format!(
                    "{name} must be positive, got {v}"
                )));
            }
        }
        let non_negative = [
            ("object.friction", o.friction),
            ("object.vhacd_concavity", o.vhacd_concavity),
            ("trial.pad_friction", t.pad_friction),
            ("trial.force_per_weight", t.force_per_weight),
            ("trial.finger_mass_per_object", t.finger_mass_per_object),
            ("trial.squeeze_s", t.squeeze_s),
            ("trial.shake_amplitude_m", t.shake_amplitude_m),
            ("trial.shake_twist_deg", t.shake_twist_deg),
            ("trial.hold_s", t.hold_s),
            ("trial.perturb_position_m", t.perturb_position_m),
            ("trial.perturb_rotation_deg", t.perturb_rotation_deg),
        ];
        for (name, v) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return Err(PhysicsError::BadParams(format!(
                    "{name} must be zero or more, got {v}"
                )));
            }
        }
        if t.timestep_s > 0.02 {
            return Err(PhysicsError::BadParams(format!(
                "trial.timestep_s must be at most 0.02 s, got {}",
                t.timestep_s
            )));
        }
        if !(0.0..=1.0).contains(&t.min_lift_share) {
            return Err(PhysicsError::BadParams(format!(
                "trial.min_lift_share must lie in [0, 1], got {}",
                t.min_lift_share
            )));
        }
        let counts = [
            ("trial.trials", t.trials as usize, 1, 100),
            ("trial.solver_iterations", t.solver_iterations, 1, 64),
            (
                "object.vhacd_resolution",
                o.vhacd_resolution as usize,
                8,
                256,
            ),
            (
                "object.vhacd_max_hulls",
                o.vhacd_max_hulls as usize,
                1,
                1024,
            ),
            ("trial.shake_cycles", t.shake_cycles as usize, 0, 100),
        ];
        for (name, v, lo, hi) in counts {
            if !(lo..=hi).contains(&v) {
                return Err(PhysicsError::BadParams(if lo == 0 {
                    format!("{name} must be at most {hi}, got {v}")
                } else {
                    format!("{name} must lie in {lo}..={hi}, got {v}")
                }));
            }
        }
        Ok(())
    }
}
