//! Physics-checked grasp labels.
//!
//! The analytic quality metric of the paper is fast but only a proxy: it calls grasps with
//! energy 10 to 20 bad that often hold on a real robot. This crate tries each grasp in
//! rapier3d instead: the gripper's palm (kinematic) and two fingers (dynamic, on prismatic
//! joints with force-limited velocity motors) close on the object (a dynamic body made of
//! the V-HACD convex parts of its mesh, mass from its volume), lift it 15 cm, shake it and
//! hold it. A trial succeeds when the object followed the lift and is still between both
//! fingers; a grasp's label is the share of its trials (the nominal pose and a few perturbed
//! ones) that succeeded. The world: support plane `z = 0`, gravity along `−z`, metres,
//! kilograms, seconds. Parameters and their reasons are in `docs/physics.md`.
//!
//! ```
//! use glam::{Quat, Vec3};
//! use graspmatch_core::Gripper;
//! use graspmatch_geometry::Mesh;
//! use graspmatch_physics::{ObjectParams, PhysicsObject, TrialParams, label_grasp};
//! use parry3d::math::Pose;
//!
//! // A 6 cm box resting on the plane, grasped from above across two faces.
//! let mesh = Mesh::cuboid(Vec3::new(0.03, 0.03, 0.03));
//! let object = PhysicsObject::new(&mesh, &ObjectParams::default()).unwrap();
//! let placed = object.place(Pose::from_translation(Vec3::new(0.0, 0.0, 0.03))).unwrap();
//! // Approach (+x of the gripper) straight down, closing along world y.
//! let down = Quat::from_rotation_arc(Vec3::X, -Vec3::Z);
//! let grasp = Pose::from_parts(Vec3::new(0.0, 0.0, 0.04), down);
//! let label = label_grasp(&placed, &Gripper::pr2(), &grasp, &TrialParams::default(), 7);
//! assert!(label.success() > 0.5);
//! ```

pub mod error;
pub mod label;
pub mod object;
pub mod params;
pub mod trial;

pub use error::PhysicsError;
pub use graspmatch_geometry::sampling::perturb_normal as perturb;
pub use label::{PhysicsLabel, label_grasp};
pub use object::{PhysicsObject, PlacedObject};
pub use params::{ObjectParams, PhysicsParams, TrialParams};
pub use trial::{NotRun, Outcome, TrialResult, pre_check, run_trial};
