//! One physics trial: the open gripper at a grasp pose closes with a force limit, lifts,
//! shakes and holds; the grasp held when the object followed the lift and is still between
//! the fingers.

use glam::{Quat, Vec3};
use graspmatch_core::Gripper;
use graspmatch_core::gripper::Aabb;
use parry3d::math::Pose;
use rapier3d::prelude::{
    ColliderBuilder, ColliderHandle, Group, InteractionGroups, InteractionTestMode, MotorModel,
    PhysicsWorld, PrismaticJointBuilder, RigidBodyBuilder, RigidBodyHandle,
};
use serde::Serialize;

use crate::object::{ObjectColliders, PlacedObject};
use crate::params::TrialParams;

/// Why a trial was not simulated.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum NotRun {
    /// A finger or the palm lies below the support plane.
    ThroughPlane,
    /// The open gripper already intersects the object.
    Colliding,
}

/// How a trial ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// The object was carried off the plane and is still between both fingers after the
    /// shake and hold (it may have turned about the closing axis).
    Held,
    /// The fingers closed without both touching the object.
    Missed,
    /// The object was touched by both fingers but did not stay with the gripper.
    Dropped,
    /// The trial was not simulated.
    NotRun(NotRun),
}

impl Outcome {
    /// True for [`Outcome::Held`].
    pub fn held(self) -> bool {
        self == Outcome::Held
    }
}

/// What one trial measured.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TrialResult {
    /// How it ended.
    pub outcome: Outcome,
    /// Rise of the object's centre of mass at the end, metres.
    pub object_rise_m: f32,
    /// Gap between the finger pads when closing stopped, metres.
    pub closed_width_m: f32,
    /// Simulation steps run.
    pub steps: u32,
    /// The fingers met the hull of the mesh clipped to the closing region: some convex
    /// parts fill a gap the open gripper occupies or the closing region where the mesh is
    /// empty, so they kept only their contact with the plane.
    pub between_pads: bool,
}

const PLANE: Group = Group::GROUP_1;
const OBJECT: Group = Group::GROUP_2;
const GRIPPER: Group = Group::GROUP_3;
/// Convex parts that fill a gap the gripper occupies: they rest on the plane only.
const PLANE_ONLY: Group = Group::GROUP_4;
/// The mesh clipped to the closing region: it meets the fingers only.
const FINGERS_ONLY: Group = Group::GROUP_5;

fn groups(member: Group, filter: Group) -> InteractionGroups {
    InteractionGroups::new(member, filter, InteractionTestMode::And)
}

/// How far a finger can close, metres: it stops half a millimetre short of the centre, so
/// that closing on air ends at the joint limit rather than in a finger-finger contact.
fn finger_travel(gripper: &Gripper) -> f32 {
    (0.5 * gripper.max_opening_m - 0.0005).max(0.0)
}

fn centre_half(b: &Aabb) -> (Vec3, Vec3) {
    let lo = Vec3::from(b.min);
    let hi = Vec3::from(b.max);
    (0.5 * (lo + hi), 0.5 * (hi - lo))
}

/// Checks that make a trial pointless or physically impossible, in the order they apply.
pub fn pre_check(
    placed: &PlacedObject,
    gripper: &Gripper,
    world_from_gripper: &Pose,
) -> Option<NotRun> {
    let boxes = gripper.boxes();
    let below = [boxes.fingers[0], boxes.fingers[1], boxes.palm]
        .iter()
        .any(|b| {
            (0..8).any(|i| {
                let c = Vec3::new(
                    if i & 1 == 0 { b.min[0] } else { b.max[0] },
                    if i & 2 == 0 { b.min[1] } else { b.max[1] },
                    if i & 4 == 0 { b.min[2] } else { b.max[2] },
                );
                world_from_gripper.transform_point(c).z < 0.0
            })
        });
    if below {
        return Some(NotRun::ThroughPlane);
    }
    if placed.scene().gripper_collides(gripper, world_from_gripper) {
        return Some(NotRun::Colliding);
    }
    None
}

/// The bodies of one trial.
struct Rig {
    world: PhysicsWorld,
    object: RigidBodyHandle,
    /// The object's colliders the fingers can touch.
    touchable: Vec<ColliderHandle>,
    /// The object's colliders the plane can touch.
    resting: Vec<ColliderHandle>,
    plane: ColliderHandle,
    palm: RigidBodyHandle,
    fingers: [RigidBodyHandle; 2],
    finger_colliders: [ColliderHandle; 2],
}

impl Rig {
    fn new(
        placed: &PlacedObject,
        gripper: &Gripper,
        world_from_gripper: &Pose,
        p: &TrialParams,
        colliders: ObjectColliders,
    ) -> Self {
        let mut world = PhysicsWorld::new();
        world.gravity = Vec3::new(0.0, 0.0, -9.81);
        world.integration_parameters.dt = p.timestep_s;
        world.integration_parameters.num_solver_iterations = p.solver_iterations;
        // Centimetre-sized objects: errors and margins scale with the length unit (5 mm of
        // allowed penetration at the default of 1 m).
        world.integration_parameters.length_unit = 0.1;
        world
            .integration_parameters
            .contact_softness
            .natural_frequency = p.contact_frequency_hz;
        world
            .integration_parameters
            .static_contact_softness
            .natural_frequency = 2.0 * p.contact_frequency_hz;
        let friction = placed.params().friction;

        let (_, plane) = world.insert(
            RigidBodyBuilder::fixed().translation(Vec3::new(0.0, 0.0, -0.05)),
            ColliderBuilder::cuboid(2.0, 2.0, 0.05)
                .friction(friction)
                .collision_groups(groups(PLANE, OBJECT | PLANE_ONLY | GRIPPER)),
        );
        // Mass from the convex parts whatever the colliders (a scan need not be closed).
        let object = world.insert_body(
            RigidBodyBuilder::dynamic()
                .pose(placed.world_from_object())
                .additional_mass_properties(placed.mass_properties())
                .can_sleep(false),
        );
        let mut touchable = Vec::new();
        let mut resting = Vec::new();
        for (shape, member, filter, touch, rest) in [
            (colliders.parts, OBJECT, PLANE | GRIPPER, true, true),
            (colliders.plane_only, PLANE_ONLY, PLANE, false, true),
            (colliders.between_pads, FINGERS_ONLY, GRIPPER, true, false),
        ] {
            let Some(shape) = shape else { continue };
            let h = world.colliders.insert_with_parent(
                ColliderBuilder::new(shape)
                    .density(0.0)
                    .friction(friction)
                    .collision_groups(groups(member, filter)),
                object,
                &mut world.bodies,
            );
            if touch {
                touchable.push(h);
            }
            if rest {
                resting.push(h);
            }
        }

        let boxes = gripper.boxes();
        let (pc, ph) = centre_half(&boxes.palm);
        let (palm, _) = world.insert(
            RigidBodyBuilder::kinematic_position_based().pose(*world_from_gripper),
            ColliderBuilder::cuboid(ph.x, ph.y, ph.z)
                .translation(pc)
                .collision_groups(groups(GRIPPER, OBJECT | FINGERS_ONLY)),
        );
        let travel = finger_travel(gripper);
        let mut fingers = [palm; 2];
        let mut finger_colliders = [plane; 2];
        for (side, finger) in boxes.fingers.iter().enumerate() {
            // Finger 0 sits at −y and closes towards +y; finger 1 the reverse.
            let dir = if side == 0 { 1.0 } else { -1.0 };
            let (fc, fh) = centre_half(finger);
            let (body, collider) = world.insert(
                RigidBodyBuilder::dynamic()
                    .pose(*world_from_gripper)
                    .gravity_scale(0.0)
                    .can_sleep(false),
                ColliderBuilder::cuboid(fh.x, fh.y, fh.z)
                    .translation(fc)
                    .mass(p.finger_mass_for(placed.mass_kg()))
                    .friction(p.pad_friction)
                    .collision_groups(groups(GRIPPER, OBJECT | FINGERS_ONLY | PLANE)),
            );
            let limits = if side == 0 {
                [0.0, travel]
            } else {
                [-travel, 0.0]
            };
            // A velocity motor whose force saturates at the limit: the finger closes at
            // `close_speed` until the object pushes back with `finger_force`.
            let force = p.grip_force_n(placed.mass_kg());
            let damping = force / (0.1 * p.close_speed_m_s);
            let joint = PrismaticJointBuilder::new(Vec3::Y)
                .local_anchor1(Vec3::ZERO)
                .local_anchor2(Vec3::ZERO)
                .limits(limits)
                .motor_model(MotorModel::ForceBased)
                .motor_velocity(dir * p.close_speed_m_s, damping)
                .motor_max_force(force)
                .contacts_enabled(false);
            world.insert_impulse_joint(palm, body, joint);
            fingers[side] = body;
            finger_colliders[side] = collider;
        }
        Self {
            world,
            object,
            touchable,
            resting,
            plane,
            palm,
            fingers,
            finger_colliders,
        }
    }

    fn in_contact(&self, a: &[ColliderHandle], b: ColliderHandle) -> bool {
        a.iter().any(|&h| {
            self.world
                .contact_pair(h, b)
                .is_some_and(|c| c.has_any_active_contact())
        })
    }

    fn touching(&self, side: usize) -> bool {
        self.in_contact(&self.touchable, self.finger_colliders[side])
    }

    fn on_plane(&self) -> bool {
        self.in_contact(&self.resting, self.plane)
    }

    fn both_touching(&self) -> bool {
        self.touching(0) && self.touching(1)
    }

    /// Finger displacements along the closing axis, in the palm's frame, metres.
    fn finger_offsets(&self) -> [f32; 2] {
        let palm = *self.world.bodies[self.palm].position();
        self.fingers.map(|f| {
            let rel = palm.inv_mul(self.world.bodies[f].position());
            rel.translation.y.abs()
        })
    }

    fn finger_speed(&self) -> f32 {
        let palm_v = self.world.bodies[self.palm].linvel();
        self.fingers
            .iter()
            .map(|&f| (self.world.bodies[f].linvel() - palm_v).length())
            .fold(0.0, f32::max)
    }

    fn object_com(&self) -> Vec3 {
        self.world.bodies[self.object].center_of_mass()
    }

    fn step_palm(&mut self, target: Pose) {
        self.world.bodies[self.palm].set_next_kinematic_position(target);
        self.world.step();
    }
}

/// Runs one trial of `gripper` at `world_from_gripper` on `placed`. Deterministic: the
/// same inputs give the same result.
pub fn run_trial(
    placed: &PlacedObject,
    gripper: &Gripper,
    world_from_gripper: &Pose,
    p: &TrialParams,
) -> TrialResult {
    if let Some(why) = pre_check(placed, gripper, world_from_gripper) {
        return TrialResult {
            outcome: Outcome::NotRun(why),
            object_rise_m: 0.0,
            closed_width_m: gripper.max_opening_m,
            steps: 0,
            between_pads: false,
        };
    }
    let boxes = gripper.boxes();
    let colliders = placed.colliders(
        boxes.fingers.each_ref().map(centre_half),
        centre_half(&boxes.palm),
        centre_half(&boxes.closing_region),
        world_from_gripper,
    );
    let between_pads = colliders.between_pads.is_some();
    let mut rig = Rig::new(placed, gripper, world_from_gripper, p, colliders);
    let dt = p.timestep_s;
    let steps_for = |s: f32| (s / dt).ceil().max(1.0) as u32;
    let mut steps = 0u32;
    let start = *world_from_gripper;

    // Close: until the fingers stop (both on the object or at their limits), then squeeze.
    let close_max = steps_for(0.5 * gripper.max_opening_m / p.close_speed_m_s + 0.3);
    let mut still = 0;
    for i in 0..close_max {
        rig.step_palm(start);
        steps += 1;
        still = if i as f32 * dt > 0.03 && rig.finger_speed() < 0.1 * p.close_speed_m_s {
            still + 1
        } else {
            0
        };
        // Stopped for 25 ms: on the object or at the joint limits.
        if still as f32 * dt >= 0.025 {
            break;
        }
    }
    for _ in 0..steps_for(p.squeeze_s) {
        rig.step_palm(start);
        steps += 1;
    }
    let offsets = rig.finger_offsets();
    let closed_width_m = (gripper.max_opening_m - offsets[0] - offsets[1]).max(0.0);
    let com0 = rig.object_com();
    let result = |outcome, rig: &Rig, steps| TrialResult {
        outcome,
        object_rise_m: rig.object_com().z - com0.z,
        closed_width_m,
        steps,
        between_pads,
    };
    // Both fingers at their stops means nothing is between them, whatever they touch
    // (an object resting on closed fingers is carried, not grasped).
    let travel = finger_travel(gripper);
    let at_stops = offsets.iter().all(|&o| o > travel - 0.0002);
    if at_stops || !rig.both_touching() {
        return result(Outcome::Missed, &rig, steps);
    }

    // Lift along world +z with a smooth (half-cosine) profile.
    let lift_steps = steps_for(p.lift_s);
    let mut untouched = 0;
    let lost = |rig: &Rig, untouched: &mut u32| {
        *untouched = if rig.touching(0) || rig.touching(1) {
            0
        } else {
            *untouched + 1
        };
        // A tenth of a second with no finger on the object: it has fallen.
        *untouched as f32 * dt > 0.1
    };
    for i in 1..=lift_steps {
        let s = 0.5 * (1.0 - (std::f32::consts::PI * i as f32 / lift_steps as f32).cos());
        rig.step_palm(start.append_translation(Vec3::Z * (p.lift_m * s)));
        steps += 1;
        if lost(&rig, &mut untouched) {
            return result(Outcome::Dropped, &rig, steps);
        }
    }
    let lifted = start.append_translation(Vec3::Z * p.lift_m);

    // Shake: a horizontal sway with a vertical bob at twice its frequency, and a twist
    // about the approach axis through the grasp centre.
    let omega = 2.0 * std::f32::consts::PI * p.shake_frequency_hz;
    let shake_steps = steps_for(p.shake_cycles as f32 / p.shake_frequency_hz);
    let approach = lifted.rotation * Vec3::X;
    for i in 1..=shake_steps {
        let t = i as f32 * dt;
        let sway = Vec3::new(
            p.shake_amplitude_m * (omega * t).sin(),
            0.0,
            0.5 * p.shake_amplitude_m * (2.0 * omega * t).sin(),
        );
        let twist =
            Quat::from_axis_angle(approach, p.shake_twist_deg.to_radians() * (omega * t).sin());
        let target = Pose::from_parts(lifted.translation + sway, twist * lifted.rotation);
        rig.step_palm(target);
        steps += 1;
        if lost(&rig, &mut untouched) {
            return result(Outcome::Dropped, &rig, steps);
        }
    }
    for _ in 0..steps_for(p.hold_s) {
        rig.step_palm(lifted);
        steps += 1;
    }
    let rise = rig.object_com().z - com0.z;
    // Turning between the fingers is allowed (pads are not glued): held means carried,
    // off the plane, by both fingers.
    let held = rise >= p.min_lift_share * p.lift_m && rig.both_touching() && !rig.on_plane();
    result(
        if held {
            Outcome::Held
        } else {
            Outcome::Dropped
        },
        &rig,
        steps,
    )
}
