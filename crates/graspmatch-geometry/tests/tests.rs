//! Integration tests of graspmatch-geometry.

use glam::{Quat, Vec3};
use graspmatch_core::{Cell, GridSpec, Gripper};
use graspmatch_geometry::dataset::{DatasetParams, build_object};
use graspmatch_geometry::quality::{
    PoseErrors, QualityParams, evaluate, evaluate_robust, evaluate_robust_below,
};
use graspmatch_geometry::refine::RefineParams;
use graspmatch_geometry::sampling::gripper_pose;
use graspmatch_geometry::scene::{Scene, triangle_overlaps_box};
use graspmatch_geometry::stable::stable_poses;
use graspmatch_geometry::voxelize::{Surroundings, inside_votes, perfect_grid};
use graspmatch_geometry::{Mesh, Pose};
use proptest::prelude::*;

fn temp(name: &str) -> std::path::PathBuf {
    // Under Cargo's target folder rather than the system's temporary one: shared by this
    // binary's tests, nothing removes it when they end, and `cargo clean` does.
    let d = std::path::Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("graspmatch-geometry-{}", std::process::id()));
    std::fs::create_dir_all(&d).expect("temp dir");
    d.join(name)
}

#[test]
fn primitives_are_closed_and_outward() {
    let b = Mesh::cuboid(Vec3::new(0.01, 0.02, 0.03)).mass_properties();
    assert!((b.volume_m3 - 0.02 * 0.04 * 0.06).abs() < 1e-9);
    assert!(b.centre_of_mass.length() < 1e-6);
    let c = Mesh::cylinder(0.02, 0.1, 64).mass_properties();
    let want = std::f32::consts::PI * 0.02 * 0.02 * 0.1;
    assert!((c.volume_m3 - want).abs() / want < 0.01);
    let s = Mesh::sphere(0.03, 3).mass_properties();
    let want = 4.0 / 3.0 * std::f32::consts::PI * 0.03f32.powi(3);
    assert!((s.volume_m3 - want).abs() / want < 0.02);
}

#[test]
fn voxelised_box_is_exact() {
    // A box whose faces fall between cell centres: every cell is decided exactly.
    let spec = GridSpec::zhang2011();
    let half = Vec3::new(0.0202, 0.0101, 0.0355);
    let mesh = Mesh::cuboid(half).translated(Vec3::new(0.005, -0.0122, 0.0));
    let g = perfect_grid(&mesh, &Pose::identity(), &spec, Surroundings::default());
    let mut occupied = 0;
    for k in 0..40 {
        for j in 0..40 {
            for i in 0..40 {
                let c = Vec3::from(spec.cell_centre(0, [i, j, k])) - Vec3::new(0.005, -0.0122, 0.0);
                let inside = c.x.abs() <= half.x && c.y.abs() <= half.y && c.z.abs() <= half.z;
                assert_eq!(g.get(i, j, k) == Cell::Occupied, inside, "cell {i} {j} {k}");
                occupied += inside as usize;
            }
        }
    }
    assert!(occupied > 1000);
    assert_eq!(g.count_unknown(), 0);
}

#[test]
fn support_plane_fills_below_the_table() {
    let spec = GridSpec::zhang2011();
    let mesh = Mesh::cuboid(Vec3::splat(0.01)).translated(Vec3::new(0.0, 0.0, 0.01));
    // Gripper centre 3 cm above the table, identity orientation: grid z = world z - 0.03.
    let pose = Pose::from_translation(Vec3::new(0.0, 0.0, 0.03));
    let g = perfect_grid(&mesh, &pose, &spec, Surroundings { plane_z: Some(0.0) });
    for k in 0..40 {
        let z = spec.cell_centre(0, [0, 0, k])[2] + 0.03;
        assert_eq!(g.get(0, 0, k) == Cell::Occupied, z <= 0.0, "layer {k}");
    }
}

fn agreement_with_parity(mesh: &Mesh, pose: &Pose) -> f64 {
    // The reference: each cell centre tested by ray parity (three rays, majority) in parry.
    let spec = GridSpec::new(0.12, vec![20, 10]).expect("spec");
    let scene = Scene::new(mesh.clone(), None).expect("scene");
    let g = perfect_grid(mesh, pose, &spec, Surroundings::default());
    let mut agree = 0;
    for k in 0..20 {
        for j in 0..20 {
            for i in 0..20 {
                let p = pose.transform_point(Vec3::from(spec.cell_centre(0, [i, j, k])));
                agree += ((g.get(i, j, k) == Cell::Occupied) == scene.contains(p)) as usize;
            }
        }
    }
    agree as f64 / 8000.0
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(12))]

    #[test]
    fn voxeliser_agrees_with_ray_parity_at_random_poses(
        ax in -1.0f32..1.0, ay in -1.0f32..1.0, az in 0.1f32..1.0, angle in 0.0f32..3.0,
        tx in -0.02f32..0.02, ty in -0.02f32..0.02, tz in -0.02f32..0.02, kind in 0usize..3,
    ) {
        let mesh = match kind {
            0 => Mesh::cuboid(Vec3::new(0.03, 0.015, 0.05)),
            1 => Mesh::cylinder(0.025, 0.09, 40),
            _ => Mesh::sphere(0.035, 2),
        };
        let pose = Pose::from_parts(Vec3::new(tx, ty, tz), Quat::from_axis_angle(Vec3::new(ax, ay, az).normalize(), angle));
        // Cells whose centre lies within float error of the surface may go either way.
        prop_assert!(agreement_with_parity(&mesh, &pose) > 0.998);
    }
}

#[test]
fn a_hole_does_not_flip_columns() {
    // Remove a few side triangles of a cylinder: the three-axis vote keeps the grid.
    let closed = Mesh::cylinder(0.03, 0.08, 48);
    let mut holed = closed.clone();
    holed.triangles.drain(40..46);
    let spec = GridSpec::zhang2011();
    let pose = Pose::from_rotation(Quat::from_rotation_x(0.3));
    let a = perfect_grid(&closed, &pose, &spec, Surroundings::default());
    let b = perfect_grid(&holed, &pose, &spec, Surroundings::default());
    let differ = (0..64000)
        .filter(|&i| a.get_linear(i) != b.get_linear(i))
        .count();
    assert!(differ < 64, "{differ} cells differ");
    // A single-axis column test would have flipped whole columns.
    let votes = inside_votes(&holed, &pose, &spec);
    let one_axis_only = votes.iter().filter(|&&v| v == 1).count();
    assert!(
        one_axis_only > differ,
        "the hole should show in one axis's columns"
    );
}

/// The YCB development meshes, when `../shared` is beside the checkout (the test is not
/// required to find them; it checks the inside test on them when it does).
#[test]
fn voxeliser_on_ycb_scans_when_present() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/ycb");
    let Ok(entries) = std::fs::read_dir(&dir) else {
        eprintln!("no YCB meshes at {}: skipped", dir.display());
        return;
    };
    let mut files: Vec<_> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "stl"))
        .collect();
    files.sort();
    for f in files.iter().step_by(4) {
        let mesh = Mesh::load(f, 1.0).expect("YCB mesh loads");
        let com = mesh.mass_properties().centre_of_mass;
        let pose = Pose::from_parts(com, Quat::from_rotation_y(0.4));
        let a = agreement_with_parity(&mesh, &pose);
        assert!(a > 0.99, "{}: {a}", f.display());
        eprintln!(
            "{}: voxeliser agrees with ray parity on {:.2}% of cells",
            f.display(),
            100.0 * a
        );
    }
}

#[test]
fn box_rests_on_its_largest_face_most_often() {
    let mesh = Mesh::cuboid(Vec3::new(0.01, 0.02, 0.04));
    let poses = stable_poses(&mesh, 6, 0.0).expect("poses");
    assert_eq!(poses.len(), 6);
    let sum: f32 = poses.iter().map(|p| p.probability).sum();
    assert!((sum - 1.0).abs() < 1e-4);
    // The largest faces are the ±x faces (4 cm × 8 cm): resting on one, the box is 2 cm tall.
    let top = poses[0];
    let placed = mesh.transformed(|v| top.table_from_object.transform_point(v));
    let (lo, hi) = placed.bounds();
    assert!(lo.z.abs() < 1e-6 && (hi.z - 0.02).abs() < 1e-5, "{lo} {hi}");
    assert!(poses[0].probability > poses[5].probability);
}

/// A 4 cm wide box resting on the table, and the gripper above it.
fn box_on_table() -> Scene {
    let mesh = Mesh::cuboid(Vec3::new(0.02, 0.02, 0.05)).translated(Vec3::new(0.0, 0.0, 0.05));
    Scene::new(mesh, Some(0.0)).expect("scene")
}

fn top_grasp(centre: Vec3) -> Pose {
    // Approach straight down (+x = -z), closing along world y.
    gripper_pose(centre, Vec3::NEG_Z, Vec3::Y)
}

#[test]
fn square_grasp_on_a_box_is_good() {
    let scene = box_on_table();
    let q = evaluate(
        &scene,
        &Gripper::pr2(),
        &top_grasp(Vec3::new(0.0, 0.0, 0.08)),
        &QualityParams::default(),
    );
    assert!(q.is_good(), "{q:?}");
    assert!(q.force_closure);
    assert!(q.contact[0] > 0.9 && q.contact[1] > 0.9, "{q:?}");
    assert!((q.width_m - 0.04).abs() < 1e-3, "{q:?}");
}

#[test]
fn grasps_off_the_object_or_through_it_are_bad() {
    let scene = box_on_table();
    let g = Gripper::pr2();
    let p = QualityParams::default();
    // 6 cm to the side: both fingers close on air.
    let q = evaluate(&scene, &g, &top_grasp(Vec3::new(0.06, 0.1, 0.08)), &p);
    assert_eq!(q.energy, p.max_energy);
    // Lowered into the table: collides.
    let q = evaluate(&scene, &g, &top_grasp(Vec3::new(0.0, 0.0, 0.01)), &p);
    assert_eq!(q.energy, -1.0);
    // Tilted 30° about the approach axis: still held, but worse than square.
    let square = evaluate(&scene, &g, &top_grasp(Vec3::new(0.0, 0.0, 0.08)), &p);
    let tilted_y = Quat::from_rotation_z(0.5) * Vec3::Y;
    let tilted = evaluate(
        &scene,
        &g,
        &gripper_pose(Vec3::new(0.0, 0.0, 0.08), Vec3::NEG_Z, tilted_y),
        &p,
    );
    assert!(tilted.energy > square.energy, "{tilted:?} vs {square:?}");
}

#[test]
fn refining_lowers_the_energy_of_the_good_grasps_and_keeps_the_mix() {
    let mesh = Mesh::cuboid(Vec3::new(0.02, 0.03, 0.05));
    let spec = GridSpec::new(0.12, vec![20, 10, 5]).expect("spec");
    let plain = DatasetParams {
        good_per_object: 12,
        bad_per_object: 9,
        colliding_per_object: 3,
        max_candidates: 800,
        refine: RefineParams {
            steps: 0,
            ..RefineParams::default()
        },
        ..DatasetParams::default()
    };
    let refined = DatasetParams {
        refine: RefineParams {
            steps: 48,
            ..RefineParams::default()
        },
        ..plain.clone()
    };
    let stop = std::sync::atomic::AtomicBool::new(false);
    let mean_good = |p: &DatasetParams| {
        let d = build_object(&mesh, &Gripper::pr2(), &spec, p, 9, &stop).expect("build");
        let good: Vec<f32> = d
            .samples
            .iter()
            .filter(|s| s.quality.is_good())
            .map(|s| s.quality.energy)
            .collect();
        assert_eq!(good.len(), 12);
        let col = d.samples.iter().filter(|s| s.quality.energy < 0.0).count();
        assert_eq!(col, 3);
        good.iter().sum::<f32>() / good.len() as f32
    };
    let (before, after) = (mean_good(&plain), mean_good(&refined));
    assert!(after < before - 0.5, "mean good energy {before} -> {after}");
}

#[test]
fn building_an_object_is_deterministic_and_mixed() {
    let mesh = Mesh::cuboid(Vec3::new(0.02, 0.03, 0.05));
    let spec = GridSpec::new(0.12, vec![20, 10, 5]).expect("spec");
    let params = DatasetParams {
        good_per_object: 10,
        bad_per_object: 9,
        colliding_per_object: 3,
        max_candidates: 800,
        ..DatasetParams::default()
    };
    let a = build_object(
        &mesh,
        &Gripper::pr2(),
        &spec,
        &params,
        5,
        &std::sync::atomic::AtomicBool::new(false),
    )
    .expect("build");
    let b = build_object(
        &mesh,
        &Gripper::pr2(),
        &spec,
        &params,
        5,
        &std::sync::atomic::AtomicBool::new(false),
    )
    .expect("build");
    assert_eq!(a.samples, b.samples);
    let good = a.samples.iter().filter(|s| s.quality.is_good()).count();
    let col = a.samples.iter().filter(|s| s.quality.energy < 0.0).count();
    let bad = a.samples.len() - good - col;
    assert_eq!((good, col), (10, 3), "{} samples", a.samples.len());
    assert!(bad >= 5, "{bad} bad");
    // Each grid holds the box between the fingers for the good grasps.
    for s in a.samples.iter().filter(|s| s.quality.is_good()) {
        assert!(s.pyramid.finest().count_occupied() > 0);
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn triangle_box_test_equals_parry(
        pts in prop::array::uniform3(prop::array::uniform3(-0.05f32..0.05)),
        half in prop::array::uniform3(0.002f32..0.03),
    ) {
        let t = pts.map(Vec3::from);
        let n = (t[1] - t[0]).cross(t[2] - t[0]);
        prop_assume!(n.length() > 1e-5);
        let tri = parry3d::shape::Triangle::new(t[0], t[1], t[2]);
        let cuboid = parry3d::shape::Cuboid::new(Vec3::from(half));
        let want = parry3d::query::intersection_test(&Pose::identity(), &cuboid, &Pose::identity(), &tri).expect("supported").intersecting;
        prop_assert_eq!(triangle_overlaps_box(t, Vec3::from(half)), want);
    }
}

#[test]
fn mesh_files_round_trip_and_bad_ones_are_named() {
    let cube = Mesh::cuboid(Vec3::splat(0.02));
    let stl = temp("cube.stl");
    cube.write_stl(&stl).expect("write");
    let back = Mesh::load(&stl, 1.0).expect("load");
    assert_eq!(back.triangles.len(), 12);
    assert!((back.mass_properties().volume_m3 - 6.4e-5).abs() < 1e-9);
    let mm = Mesh::load(&stl, 1000.0).expect("load");
    assert!((mm.bounds().1.x - 20.0).abs() < 1e-3);

    let obj = temp("tri.obj");
    std::fs::write(
        &obj,
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n",
    )
    .expect("write");
    assert_eq!(Mesh::load(&obj, 1.0).expect("obj").triangles.len(), 4);

    let ply = temp("quad.ply");
    std::fs::write(&ply, "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n").expect("write");
    assert_eq!(Mesh::load(&ply, 1.0).expect("ply").triangles.len(), 2);

    for (name, bytes) in [
        ("empty.stl", &b""[..]),
        ("garbage.stl", &b"solid x\nfacet normal nonsense"[..]),
        ("bad-index.ply", &b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n3 0 5 9\n"[..]),
        ("cloud.ply", &b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 0\n"[..]),
        ("nan.obj", &b"v nan 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"[..]),
        ("flat.obj", &b"v 0 0 0\nv 0 0 0\nv 0 0 0\nf 1 2 3\n"[..]),
        ("mesh.txt", &b"v 0 0 0"[..]),
    ] {
        let p = temp(name);
        std::fs::write(&p, bytes).expect("write");
        let err = Mesh::load(&p, 1.0).expect_err(name);
        assert!(err.to_string().contains(name), "{name}: {err}");
    }
    assert!(Mesh::load(&temp("missing.stl"), 1.0).is_err());
}

/// The robust energy by its definition: the median of the nominal energy and the energies
/// at the 12 error poses, an error pose that collides counting as the largest energy.
fn reference_robust(scene: &Scene, g: &Gripper, pose: &Pose, p: &QualityParams) -> f32 {
    let nominal = evaluate(scene, g, pose, p).energy;
    if nominal < 0.0 {
        return nominal;
    }
    let t = p.pose_errors.translation_m;
    let r = p.pose_errors.rotation_deg.to_radians();
    let mut e = vec![nominal];
    for axis in [Vec3::X, Vec3::Y, Vec3::Z] {
        for s in [-1.0f32, 1.0] {
            let shifted = *pose * Pose::from_parts(axis * s * t, Quat::IDENTITY);
            let turned = *pose * Pose::from_parts(Vec3::ZERO, Quat::from_axis_angle(axis, s * r));
            for q in [shifted, turned] {
                let x = evaluate(scene, g, &q, p).energy;
                e.push(if x < 0.0 { p.max_energy } else { x });
            }
        }
    }
    assert_eq!(e.len(), 13);
    e.sort_by(f32::total_cmp);
    e[6]
}

/// A grasp from above at `(x, y, z)`, closing along y turned by `turn` about z.
fn top_down(x: f32, y: f32, z: f32, turn: f32) -> Pose {
    gripper_pose(
        Vec3::new(x, y, z),
        Vec3::NEG_Z,
        Quat::from_rotation_z(turn) * Vec3::Y,
    )
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]
    #[test]
    fn robust_energy_is_the_median_over_the_error_poses(
        x in -0.03f32..0.03, y in -0.03f32..0.03, z in 0.07f32..0.125, turn in -0.8f32..0.8,
    ) {
        let (scene, g, p) = (box_on_table(), Gripper::pr2(), QualityParams::default());
        let pose = top_down(x, y, z, turn);
        let q = evaluate_robust(&scene, &g, &pose, &p);
        let nominal = evaluate(&scene, &g, &pose, &p);
        prop_assert_eq!(q.energy, reference_robust(&scene, &g, &pose, &p));
        // The parts other than the energy are the nominal pose's.
        prop_assert_eq!(q.nominal_energy, nominal.energy);
        prop_assert_eq!(q.contact, nominal.contact);
        prop_assert_eq!(q.width_m, nominal.width_m);
    }

    /// The early-out version decides exactly as the full median would.
    #[test]
    fn robust_energy_below_a_bound_is_the_filtered_robust_energy(
        x in -0.03f32..0.03, y in -0.03f32..0.03, z in 0.07f32..0.125, turn in -0.8f32..0.8,
        bound in 0.0f32..110.0,
    ) {
        let (scene, g, p) = (box_on_table(), Gripper::pr2(), QualityParams::default());
        let pose = top_down(x, y, z, turn);
        let full = evaluate_robust(&scene, &g, &pose, &p);
        let nominal = evaluate(&scene, &g, &pose, &p);
        let below = evaluate_robust_below(&scene, &g, &pose, &p, nominal, bound);
        let expected = (full.energy < bound || full.energy < 0.0).then_some(full);
        prop_assert_eq!(below, expected);
    }
}

#[test]
fn robust_energy_forgives_a_minority_of_bad_error_poses() {
    let scene = box_on_table();
    let g = Gripper::pr2();
    let p = QualityParams::default();
    // The palm 1 mm above the box top: a 2.5 mm push along the approach, and 3° turns about
    // the two axes that tip the palm, collide; most error poses still hold.
    let pose = top_grasp(Vec3::new(0.0, 0.0, 0.08));
    let colliding = p
        .pose_errors
        .stencil()
        .iter()
        .filter(|e| evaluate(&scene, &g, &(pose * **e), &p).energy < 0.0)
        .count();
    assert!(
        (1..=6).contains(&colliding),
        "{colliding} error poses collide"
    );
    let q = evaluate_robust(&scene, &g, &pose, &p);
    assert!(q.is_good(), "{q:?}");
    // A grasp whose nominal pose collides is colliding, whatever its neighbours.
    let low = top_grasp(Vec3::new(0.0, 0.0, 0.077));
    assert_eq!(evaluate_robust(&scene, &g, &low, &p).energy, -1.0);
    // Pose errors off: the nominal energy itself.
    let nominal = QualityParams {
        pose_errors: PoseErrors::nominal_only(),
        ..QualityParams::default()
    };
    for z in [0.08, 0.1, 0.116, 0.12] {
        let pose = top_grasp(Vec3::new(0.004, -0.01, z));
        assert_eq!(
            evaluate_robust(&scene, &g, &pose, &nominal),
            evaluate(&scene, &g, &pose, &nominal)
        );
    }
}

#[test]
fn the_error_stencil_is_the_nominal_pose_and_twelve_small_errors() {
    let e = PoseErrors::default();
    assert!(e.enabled);
    let s = e.stencil();
    assert_eq!(s.len(), 13);
    assert_eq!(s[0], Pose::identity());
    for p in &s[1..] {
        let shift = p.translation.length();
        let turn = p.rotation.angle_between(Quat::IDENTITY);
        assert!(
            ((shift - e.translation_m).abs() < 1e-7 && turn < 1e-6)
                || (shift < 1e-9 && (turn - e.rotation_deg.to_radians()).abs() < 1e-5),
            "{p:?}"
        );
    }
    assert_eq!(PoseErrors::nominal_only().stencil(), vec![Pose::identity()]);
}

#[test]
fn quality_parameters_without_pose_errors_mean_the_nominal_metric() {
    // Databases written before the robust energy record their quality table without it:
    // they were labelled at the nominal pose.
    let old: QualityParams =
        serde_json::from_str(r#"{"pad_rays_x": 6, "friction": 0.5}"#).expect("parse");
    assert!(!old.pose_errors.enabled);
    assert!(QualityParams::default().pose_errors.enabled);
    let json = serde_json::to_string(&QualityParams::default()).expect("json");
    let back: QualityParams = serde_json::from_str(&json).expect("parse");
    assert_eq!(back, QualityParams::default());
}
