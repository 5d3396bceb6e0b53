//! Physics trials on a box resting on the plane.

use glam::{Quat, Vec3};
use graspmatch_core::Gripper;
use graspmatch_geometry::Mesh;
use graspmatch_physics::{
    NotRun, ObjectParams, Outcome, PhysicsObject, TrialParams, label_grasp, run_trial,
};
use parry3d::math::Pose;

/// A 6 × 6 × 10 cm box (half extents 3, 3, 5 cm) resting on the plane.
fn box_object() -> PhysicsObject {
    PhysicsObject::new(
        &Mesh::cuboid(Vec3::new(0.03, 0.03, 0.05)),
        &ObjectParams::default(),
    )
    .expect("box decomposes")
}

fn resting() -> Pose {
    Pose::from_translation(Vec3::new(0.0, 0.0, 0.05))
}

/// Approach horizontally along world +x, closing along world y, centre at `centre`.
fn side_grasp(centre: Vec3) -> Pose {
    Pose::from_parts(centre, Quat::IDENTITY)
}

/// Approach straight down, closing along world y.
fn top_grasp(centre: Vec3) -> Pose {
    Pose::from_parts(centre, Quat::from_rotation_arc(Vec3::X, -Vec3::Z))
}

#[test]
fn square_grasp_across_the_faces_holds() {
    let object = box_object();
    let placed = object.place(resting()).expect("placed");
    let p = TrialParams::default();
    for pose in [
        side_grasp(Vec3::new(-0.01, 0.0, 0.05)),
        top_grasp(Vec3::new(0.0, 0.0, 0.085)),
    ] {
        let r = run_trial(&placed, &Gripper::pr2(), &pose, &p);
        assert_eq!(r.outcome, Outcome::Held, "{r:?}");
        assert!(r.object_rise_m > 0.1, "{r:?}");
        assert!((r.closed_width_m - 0.06).abs() < 0.004, "{r:?}");
        let label = label_grasp(&placed, &Gripper::pr2(), &pose, &p, 1);
        assert_eq!(label.trials, 3);
        assert!(label.success() >= 2.0 / 3.0, "{label:?}");
    }
}

#[test]
fn grasp_beside_the_box_or_on_air_fails() {
    let object = box_object();
    let placed = object.place(resting()).expect("placed");
    let p = TrialParams::default();
    // The square top grasp moved 5 cm sideways along the faces: the pads (2 cm tall) now
    // close beside the box, on air.
    let aside = top_grasp(Vec3::new(0.05, 0.0, 0.085));
    let r = run_trial(&placed, &Gripper::pr2(), &aside, &p);
    assert_eq!(r.outcome, Outcome::Missed, "{r:?}");
    assert_eq!(
        label_grasp(&placed, &Gripper::pr2(), &aside, &p, 1).success(),
        0.0
    );
    // Above the box: the fingers close on air.
    let air = top_grasp(Vec3::new(0.0, 0.0, 0.2));
    let r = run_trial(&placed, &Gripper::pr2(), &air, &p);
    assert_eq!(r.outcome, Outcome::Missed, "{r:?}");
    assert!(r.closed_width_m < 0.002, "{r:?}");
    let label = label_grasp(&placed, &Gripper::pr2(), &air, &p, 1);
    assert_eq!(label.success(), 0.0);
}

#[test]
fn grasp_through_the_plane_is_never_run() {
    let object = box_object();
    let placed = object.place(resting()).expect("placed");
    let low = side_grasp(Vec3::new(-0.01, 0.0, 0.005));
    let r = run_trial(&placed, &Gripper::pr2(), &low, &TrialParams::default());
    assert_eq!(r.outcome, Outcome::NotRun(NotRun::ThroughPlane));
    assert_eq!(r.steps, 0);
    let label = label_grasp(&placed, &Gripper::pr2(), &low, &TrialParams::default(), 3);
    assert_eq!(label.not_run, Some(NotRun::ThroughPlane));
    assert_eq!(label.trials, 0);
    assert!(label.results.is_empty());
}

#[test]
fn colliding_grasp_is_never_run() {
    let object = box_object();
    let placed = object.place(resting()).expect("placed");
    // Centre inside the box with the fingers through its faces.
    let inside = top_grasp(Vec3::new(0.0, 0.03, 0.08));
    let r = run_trial(&placed, &Gripper::pr2(), &inside, &TrialParams::default());
    assert_eq!(r.outcome, Outcome::NotRun(NotRun::Colliding));
}

#[test]
fn trials_are_deterministic() {
    let object = box_object();
    let placed = object.place(resting()).expect("placed");
    let pose = top_grasp(Vec3::new(0.0, 0.0, 0.085));
    let p = TrialParams::default();
    let a = label_grasp(&placed, &Gripper::pr2(), &pose, &p, 11);
    let b = label_grasp(&placed, &Gripper::pr2(), &pose, &p, 11);
    assert_eq!(a, b);
}

#[test]
fn too_heavy_a_box_slips_out_of_the_force_limited_fingers() {
    // 2 pads × 0.8 friction × 15 N hold 24 N: a 5 kg box (49 N) must slip.
    let heavy = ObjectParams {
        density_kg_m3: 5.0 / 0.00036,
        ..ObjectParams::default()
    };
    let object = PhysicsObject::new(&Mesh::cuboid(Vec3::new(0.03, 0.03, 0.05)), &heavy)
        .expect("box decomposes");
    assert!((object.mass_kg() - 5.0).abs() < 0.1, "{object:?}");
    let placed = object.place(resting()).expect("placed");
    let weak = TrialParams {
        finger_force_n: 15.0,
        ..TrialParams::default()
    };
    let r = run_trial(
        &placed,
        &Gripper::pr2(),
        &top_grasp(Vec3::new(0.0, 0.0, 0.085)),
        &weak,
    );
    assert_eq!(r.outcome, Outcome::Dropped, "{r:?}");
    // 120 N a finger holds 192 N, enough for the weight and the shake's accelerations.
    let strong = TrialParams {
        finger_force_n: 120.0,
        ..TrialParams::default()
    };
    let r = run_trial(
        &placed,
        &Gripper::pr2(),
        &top_grasp(Vec3::new(0.0, 0.0, 0.085)),
        &strong,
    );
    assert_eq!(r.outcome, Outcome::Held, "{r:?}");
}

/// A closed mesh of the filled cells (edge `cell` metres) of `filled(i, j, k)` on an
/// `n`-cell grid: the faces between filled and empty cells, wound outwards.
fn voxel_mesh(n: [i32; 3], cell: f32, filled: impl Fn(i32, i32, i32) -> bool) -> Mesh {
    let inside = |i: i32, j: i32, k: i32| {
        (0..n[0]).contains(&i)
            && (0..n[1]).contains(&j)
            && (0..n[2]).contains(&k)
            && filled(i, j, k)
    };
    let mut vertices = Vec::new();
    let mut triangles = Vec::new();
    for i in 0..n[0] {
        for j in 0..n[1] {
            for k in 0..n[2] {
                if !inside(i, j, k) {
                    continue;
                }
                for axis in 0..3 {
                    for dir in [-1i32, 1] {
                        let mut d = [0i32; 3];
                        d[axis] = dir;
                        if inside(i + d[0], j + d[1], k + d[2]) {
                            continue;
                        }
                        // The face's four corners, counter-clockwise seen from outside.
                        let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
                        let base = [i, j, k].map(|x| x as f32);
                        let mut corner = |a: f32, b: f32| {
                            let mut p = base;
                            p[axis] += if dir > 0 { 1.0 } else { 0.0 };
                            p[u] += a;
                            p[v] += b;
                            vertices.push(Vec3::from(p) * cell);
                            (vertices.len() - 1) as u32
                        };
                        let q = [
                            corner(0.0, 0.0),
                            corner(1.0, 0.0),
                            corner(1.0, 1.0),
                            corner(0.0, 1.0),
                        ];
                        if dir > 0 {
                            triangles.push([q[0], q[1], q[2]]);
                            triangles.push([q[0], q[2], q[3]]);
                        } else {
                            triangles.push([q[0], q[2], q[1]]);
                            triangles.push([q[0], q[3], q[2]]);
                        }
                    }
                }
            }
        }
    }
    Mesh::new(vertices, triangles).expect("a valid mesh")
}

#[test]
fn a_finger_in_a_slot_the_convex_parts_fill_meets_the_mesh_between_the_pads() {
    // A U of 1 cm cells: a 10 × 3 × 1 base and two 3-cell-thick prongs 4 cells tall,
    // 4 cm apart. One convex part (its hull) fills the slot between the prongs.
    let u = voxel_mesh([10, 3, 5], 0.01, |i, _, k| k == 0 || !(3..7).contains(&i));
    assert!((u.mass_properties().volume_m3 - 0.01 * 0.01 * 0.01 * (30.0 + 72.0)).abs() < 1e-7);
    let coarse = ObjectParams {
        vhacd_max_hulls: 1,
        vhacd_concavity: 1.0,
        ..ObjectParams::default()
    };
    let object = PhysicsObject::new(&u, &coarse).expect("decomposes");
    assert_eq!(object.parts(), 1, "{object:?}");
    let placed = object.place(Pose::IDENTITY).expect("placed");
    // From above, closing along x across the right prong (x 7..10 cm): one finger in the
    // slot, one outside. Closing along world x: the gripper's y axis mapped onto x.
    let rot = Quat::from_rotation_arc(Vec3::X, -Vec3::Z);
    let rot = Quat::from_rotation_arc(rot * Vec3::Y, Vec3::X) * rot;
    let grasp = Pose::from_parts(Vec3::new(0.085, 0.015, 0.035), rot);
    let r = run_trial(&placed, &Gripper::pr2(), &grasp, &TrialParams::default());
    assert!(r.between_pads, "{r:?}");
    assert_eq!(r.outcome, Outcome::Held, "{r:?}");
    assert!((r.closed_width_m - 0.03).abs() < 0.004, "{r:?}");
    // A grasp clear of the slot keeps the convex parts.
    let top = Pose::from_parts(
        Vec3::new(0.05, 0.015, 0.05),
        Quat::from_rotation_arc(Vec3::X, -Vec3::Z),
    );
    let r = run_trial(&placed, &Gripper::pr2(), &top, &TrialParams::default());
    assert!(!r.between_pads, "{r:?}");
}

#[test]
fn a_light_small_cube_is_held_with_the_pads_at_its_faces() {
    // 1.5 cm, 1.35 g: a 40 N squeeze would sink rapier's mass-scaled contact springs
    // through it; the squeeze scaled to its weight stops at its faces.
    let object = PhysicsObject::new(&Mesh::cuboid(Vec3::splat(0.0075)), &ObjectParams::default())
        .expect("cube");
    let placed = object
        .place(Pose::from_translation(Vec3::new(0.0, 0.0, 0.0075)))
        .expect("placed");
    let p = TrialParams::default();
    assert!(p.grip_force_n(placed.mass_kg()) < p.finger_force_n);
    assert!(p.finger_mass_for(placed.mass_kg()) < p.finger_mass_kg);
    // Closing across either pair of faces, and across the diagonal.
    for (z, yaw) in [
        (0.024f32, 0.0f32),
        (0.03, 0.0),
        (0.024, 90.0),
        (0.024, 45.0),
    ] {
        let pose = Pose::from_parts(
            Vec3::new(0.0, 0.0, z),
            Quat::from_rotation_z(yaw.to_radians()) * Quat::from_rotation_arc(Vec3::X, -Vec3::Z),
        );
        let r = run_trial(&placed, &Gripper::pr2(), &pose, &p);
        assert_eq!(r.outcome, Outcome::Held, "z {z}, yaw {yaw}: {r:?}");
        let width = if yaw == 45.0 { 0.0212 } else { 0.015 };
        assert!((r.closed_width_m - width).abs() < 0.0015, "{r:?}");
    }
    // The full force, as before the scaling, goes through it.
    let full = TrialParams {
        force_per_weight: 0.0,
        finger_mass_per_object: 0.0,
        ..TrialParams::default()
    };
    let r = run_trial(
        &placed,
        &Gripper::pr2(),
        &top_grasp(Vec3::new(0.0, 0.0, 0.024)),
        &full,
    );
    assert!(r.closed_width_m < 0.01, "{r:?}");
}
