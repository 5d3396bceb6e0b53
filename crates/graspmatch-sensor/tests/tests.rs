//! Integration tests of graspmatch-sensor.

use glam::Vec3;
use graspmatch_core::{Cell, GridSpec, TriGrid};
use graspmatch_geometry::sampling::gripper_pose;
use graspmatch_geometry::voxelize::{Surroundings, perfect_grid};
use graspmatch_geometry::{Mesh, Pose};
use graspmatch_sensor::io::{
    read_cloud, read_depth_png, read_intrinsics, read_pose, write_depth_png, write_pcd,
};
use graspmatch_sensor::project::DepthTest;
use graspmatch_sensor::raycast::traverse;
use graspmatch_sensor::simulate::{NoiseModel, SimScene};
use graspmatch_sensor::{Intrinsics, Observations, View, look_at};
use proptest::prelude::*;

fn temp(name: &str) -> std::path::PathBuf {
    // Under Cargo's target folder rather than the system's temporary one: shared by this
    // binary's tests, nothing removes it when they end, and `cargo clean` does.
    let d = std::path::Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("graspmatch-sensor-{}", std::process::id()));
    std::fs::create_dir_all(&d).expect("temp dir");
    d.join(name)
}

/// A 4 × 6 × 10 cm box on the table at the origin.
fn box_mesh() -> Mesh {
    Mesh::cuboid(Vec3::new(0.02, 0.03, 0.05)).translated(Vec3::new(0.0, 0.0, 0.05))
}

fn scan(noise: NoiseModel, eye: Vec3) -> View {
    let sim = SimScene::new(&[box_mesh()], Some(0.0)).expect("scene");
    let pose = look_at(eye, Vec3::new(0.0, 0.0, 0.05));
    View::Depth {
        image: sim.render(&Intrinsics::vga(), &pose, &noise, 3),
        world_from_camera: pose,
    }
}

fn grasp() -> Pose {
    // From above, closing across the box's 4 cm.
    gripper_pose(Vec3::new(0.0, 0.0, 0.08), Vec3::NEG_Z, Vec3::X)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn traversal_visits_exactly_the_cells_the_segment_crosses(
        a in prop::array::uniform3(-0.08f32..0.08), b in prop::array::uniform3(-0.08f32..0.08),
    ) {
        let (a, b) = (Vec3::from(a), Vec3::from(b));
        let (n, cell, lo) = (10usize, 0.012f32, Vec3::splat(-0.06));
        let mut visited = std::collections::BTreeSet::new();
        traverse(a, b, lo, cell, n, |i, j, k| { visited.insert((i, j, k)); });
        // Every cell a dense sampling of the segment finds is visited...
        for s in 0..=4000 {
            let p = a + (b - a) * (s as f32 / 4000.0) - lo;
            let idx = (p / cell).floor();
            if idx.min_element() >= 0.0 && idx.max_element() < n as f32 {
                let c = (idx.x as usize, idx.y as usize, idx.z as usize);
                // Samples within float error of a cell boundary may land either side.
                let frac = (p / cell).fract_gl();
                let near_boundary = frac.min_element() < 1e-3 || frac.max_element() > 1.0 - 1e-3;
                prop_assert!(visited.contains(&c) || near_boundary, "missed {c:?}");
            }
        }
        // ...and every visited cell is really crossed (slab test on the cell's box).
        for &(i, j, k) in &visited {
            let cl = lo + Vec3::new(i as f32, j as f32, k as f32) * cell - Vec3::splat(1e-5);
            let ch = cl + Vec3::splat(cell + 2e-5);
            let d = b - a;
            let (mut t0, mut t1) = (0.0f32, 1.0f32);
            for ax in 0..3 {
                if d[ax].abs() < 1e-12 {
                    prop_assert!(a[ax] >= cl[ax] && a[ax] <= ch[ax]);
                } else {
                    let (mut x, mut y) = ((cl[ax] - a[ax]) / d[ax], (ch[ax] - a[ax]) / d[ax]);
                    if x > y { std::mem::swap(&mut x, &mut y); }
                    t0 = t0.max(x);
                    t1 = t1.min(y);
                }
            }
            prop_assert!(t0 <= t1 + 1e-6, "cell {i} {j} {k} not on the segment");
        }
    }

    /// The depth image's free-space test on whole rows (eight cells at a time where the
    /// CPU has AVX2) sets exactly the bits of the cell-by-cell reference, for grids whose
    /// rows run partly out of the image and behind the camera, on images with holes, and
    /// for row lengths that are not a multiple of eight.
    #[test]
    fn the_depth_test_on_rows_equals_the_cell_by_cell_reference(
        n in 1usize..20,
        (width, height) in (1u32..24, 1u32..18),
        depths in prop::collection::vec(prop_oneof![Just(0.0f32), 0.05f32..1.5], 24 * 18),
        z0 in -0.2f32..1.2,
        pixel0 in prop::array::uniform2(-6.0f32..30.0),
        steps in prop::array::uniform3(prop::array::uniform3(-0.05f32..0.05)),
        pixel_steps in prop::array::uniform3(prop::array::uniform2(-2.0f32..2.0)),
        margin_m in 0.0f32..0.01,
        start in any::<u64>(),
    ) {
        let depth = &depths[..(width * height) as usize];
        let test = DepthTest { depth, width, height, margin_m };
        // Homogeneous pixel coordinates: (u z, v z, z), each step moving the pixel and the
        // depth a little.
        let base = Vec3::new(pixel0[0] * z0, pixel0[1] * z0, z0);
        let steps = [0, 1, 2].map(|a| {
            let dz = steps[a][2];
            Vec3::new(pixel_steps[a][0] * 0.05 + steps[a][0], pixel_steps[a][1] * 0.05 + steps[a][1], dz)
        });
        let words = (n * n * n).div_ceil(64);
        // Bits already set stay set: both start from the same pattern.
        let mut fast = vec![start & 0x5555_5555_0000_ffff; words];
        let mut reference = fast.clone();
        test.free_bits(n, base, steps, &mut fast);
        test.free_bits_reference(n, base, steps, &mut reference);
        prop_assert_eq!(fast, reference);
    }
}

#[test]
fn the_depth_test_of_an_image_of_the_wrong_size_sees_nothing() {
    let depth = vec![1.0f32; 10];
    let test = DepthTest {
        depth: &depth,
        width: 4,
        height: 4,
        margin_m: 0.0,
    };
    let mut bits = vec![0u64; 1];
    let base = Vec3::new(0.5, 0.5, 0.5);
    let steps = [
        Vec3::new(0.25, 0.0, 0.0),
        Vec3::new(0.0, 0.25, 0.0),
        Vec3::ZERO,
    ];
    test.free_bits(2, base, steps, &mut bits);
    test.free_bits_reference(2, base, steps, &mut bits);
    assert_eq!(bits, vec![0]);
    // The right size: the centres at depth 0.5 lie before the returns at 1 m.
    let depth = vec![1.0f32; 16];
    let test = DepthTest {
        depth: &depth,
        ..test
    };
    test.free_bits(2, base, steps, &mut bits);
    assert_eq!(bits, vec![0xff]);
}

#[test]
fn noise_free_scan_agrees_with_the_mesh_and_hides_the_far_side() {
    let spec = GridSpec::zhang2011();
    let obs = Observations::new(vec![scan(NoiseModel::none(), Vec3::new(0.55, -0.25, 0.45))])
        .expect("obs");
    let pose = grasp();
    let got = obs.extract(&pose, &spec);
    let truth = perfect_grid(
        &box_mesh(),
        &pose,
        &spec,
        Surroundings { plane_z: Some(0.0) },
    );
    // Surface cells may fall either side of the true boundary: count a scanned surface
    // cell right when the truth is occupied within one cell of it.
    let n = 40;
    let near_occupied = |i: usize, j: usize, k: usize| {
        (i.saturating_sub(1)..=(i + 1).min(n - 1)).any(|a| {
            (j.saturating_sub(1)..=(j + 1).min(n - 1)).any(|b| {
                (k.saturating_sub(1)..=(k + 1).min(n - 1))
                    .any(|c| truth.get(a, b, c) == Cell::Occupied)
            })
        })
    };
    let (mut seen, mut agree) = (0, 0);
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                match got.get(i, j, k) {
                    Cell::Unknown => {}
                    Cell::Empty => {
                        seen += 1;
                        agree += (truth.get(i, j, k) == Cell::Empty) as usize;
                    }
                    Cell::Occupied => {
                        seen += 1;
                        agree += near_occupied(i, j, k) as usize;
                    }
                }
            }
        }
    }
    let rate = agree as f64 / seen as f64;
    assert!(seen > 10_000, "the camera saw {seen} cells");
    eprintln!(
        "noise-free scan vs mesh: {:.2}% of {seen} observed cells agree",
        100.0 * rate
    );
    assert!(rate >= 0.95, "agreement {rate:.4} on {seen} observed cells");
    // The inside of the box and the space behind it, seen from the camera, stay unknown:
    // the box's -x/+y quadrant (the camera is at +x, -y) deep inside.
    let behind = spec
        .cell_of_point(
            0,
            pose.inverse_transform_point(Vec3::new(-0.015, 0.025, 0.04))
                .to_array(),
        )
        .expect("in grid");
    assert_eq!(got.get(behind[0], behind[1], behind[2]), Cell::Unknown);
    // Below the table is never seen: a side grasp low on the box reaches under the table.
    let low = gripper_pose(Vec3::new(0.0, 0.0, 0.04), Vec3::NEG_X, Vec3::Y);
    let g = obs.extract(&low, &spec);
    let below = spec
        .cell_of_point(
            0,
            low.inverse_transform_point(Vec3::new(0.04, -0.04, -0.01))
                .to_array(),
        )
        .expect("in grid");
    assert_eq!(g.get(below[0], below[1], below[2]), Cell::Unknown);
    let above = spec
        .cell_of_point(
            0,
            low.inverse_transform_point(Vec3::new(0.05, -0.04, 0.02))
                .to_array(),
        )
        .expect("in grid");
    assert_eq!(g.get(above[0], above[1], above[2]), Cell::Empty);
}

fn agreement(a: &TriGrid, b: &TriGrid) -> (f64, usize) {
    let known = (0..a.cell_count())
        .filter(|&i| a.get_linear(i) != Cell::Unknown || b.get_linear(i) != Cell::Unknown)
        .count();
    let same = (0..a.cell_count())
        .filter(|&i| {
            (a.get_linear(i) != Cell::Unknown || b.get_linear(i) != Cell::Unknown)
                && a.get_linear(i) == b.get_linear(i)
        })
        .count();
    (same as f64 / known.max(1) as f64, known)
}

#[test]
fn fast_extraction_matches_ray_traversal_for_depth_images_and_clouds() {
    let spec = GridSpec::zhang2011();
    let view = scan(NoiseModel::kinect(), Vec3::new(0.55, -0.25, 0.45));
    let obs = Observations::new(vec![view.clone()]).expect("obs");
    for pose in [
        grasp(),
        gripper_pose(
            Vec3::new(0.03, -0.04, 0.05),
            Vec3::new(-1.0, 0.0, 0.0),
            Vec3::Y,
        ),
    ] {
        let (rate, known) = agreement(
            &obs.extract(&pose, &spec),
            &obs.extract_reference(&pose, &spec),
        );
        eprintln!(
            "depth: fast vs traversal agree on {:.2}% of {known} cells",
            100.0 * rate
        );
        assert!(rate > 0.95 && known > 5000, "depth: {rate:.4} over {known}");
    }
    // The same data as a cloud with its sensor origin.
    let View::Depth {
        image,
        world_from_camera,
    } = view
    else {
        unreachable!()
    };
    let mut points = Vec::new();
    for v in 0..image.intrinsics.height {
        for u in 0..image.intrinsics.width {
            if let Some(p) = image.point(u, v) {
                points.push(world_from_camera.transform_point(p));
            }
        }
    }
    let cloud = Observations::new(vec![View::Cloud {
        points,
        origin: world_from_camera.translation,
    }])
    .expect("obs");
    let (rate, known) = agreement(
        &cloud.extract(&grasp(), &spec),
        &cloud.extract_reference(&grasp(), &spec),
    );
    eprintln!(
        "cloud: fast vs traversal agree on {:.2}% of {known} cells",
        100.0 * rate
    );
    assert!(rate > 0.93 && known > 5000, "cloud: {rate:.4} over {known}");
}

#[test]
fn two_views_see_more_than_one() {
    let spec = GridSpec::zhang2011();
    let one = Observations::new(vec![scan(NoiseModel::none(), Vec3::new(0.55, -0.25, 0.45))])
        .expect("obs");
    let two = Observations::new(vec![
        scan(NoiseModel::none(), Vec3::new(0.55, -0.25, 0.45)),
        scan(NoiseModel::none(), Vec3::new(-0.5, 0.3, 0.4)),
    ])
    .expect("obs");
    let a = one.extract(&grasp(), &spec);
    let b = two.extract(&grasp(), &spec);
    assert!(
        b.count_unknown() + 2000 < a.count_unknown(),
        "{} vs {}",
        b.count_unknown(),
        a.count_unknown()
    );
    // Fusion never loses what one view saw occupied.
    assert!(
        (0..a.cell_count())
            .all(|i| a.get_linear(i) != Cell::Occupied || b.get_linear(i) == Cell::Occupied)
    );
}

#[test]
fn missing_returns_carve_nothing() {
    let spec = GridSpec::zhang2011();
    let View::Depth {
        mut image,
        world_from_camera,
    } = scan(NoiseModel::none(), Vec3::new(0.55, -0.25, 0.45))
    else {
        unreachable!()
    };
    let full = Observations::new(vec![View::Depth {
        image: image.clone(),
        world_from_camera,
    }])
    .expect("obs")
    .extract(&grasp(), &spec);
    // Blank the left half of the image: those rays returned nothing.
    let w = image.intrinsics.width as usize;
    for (i, d) in image.depth_m.iter_mut().enumerate() {
        if i % w < w / 2 {
            *d = 0.0;
        }
    }
    let half = Observations::new(vec![View::Depth {
        image,
        world_from_camera,
    }])
    .expect("obs")
    .extract(&grasp(), &spec);
    assert!(half.count_empty() < full.count_empty());
    assert!(
        (0..half.cell_count())
            .all(|i| half.get_linear(i) != Cell::Empty || full.get_linear(i) == Cell::Empty)
    );
}

#[test]
fn files_round_trip() {
    let View::Depth {
        image,
        world_from_camera,
    } = scan(NoiseModel::kinect(), Vec3::new(0.55, -0.25, 0.45))
    else {
        unreachable!()
    };
    let png = temp("depth.png");
    write_depth_png(&png, &image).expect("write");
    let back = read_depth_png(&png, &image.intrinsics, 0.001).expect("read");
    assert!(
        image
            .depth_m
            .iter()
            .zip(&back.depth_m)
            .all(|(a, b)| (a - b).abs() < 6e-4)
    );
    let pts: Vec<Vec3> = (0..100)
        .map(|i| Vec3::new(i as f32 * 0.01, 0.5, f32::from(i as u8) * 0.002))
        .collect();
    let pcd = temp("cloud.pcd");
    write_pcd(&pcd, &pts, &world_from_camera).expect("write");
    let c = read_cloud(&pcd).expect("read");
    assert_eq!(c.points, pts);
    let vp = c.viewpoint.expect("viewpoint");
    assert!((vp.translation - world_from_camera.translation).length() < 1e-5);
    assert!(vp.rotation.angle_between(world_from_camera.rotation) < 1e-4);
    // A PCD without a VIEWPOINT line: the sensor origin is unknown, not the origin.
    let bare = temp("bare.pcd");
    std::fs::write(
        &bare,
        b"VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n0 0 0.5\n",
    )
    .expect("write");
    let c = read_cloud(&bare).expect("bare PCD");
    assert_eq!(c.points.len(), 1);
    assert!(c.viewpoint.is_none());
    let ply = temp("cloud.ply");
    // Binary little-endian, one vertex with a NaN (an organised cloud's missing point).
    let mut bytes = b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nend_header\n".to_vec();
    for v in [[0.0f32, 0.0, 1.0], [f32::NAN, 0.0, 1.0], [0.5, 0.25, 2.0]] {
        for c in v {
            bytes.extend_from_slice(&c.to_le_bytes());
        }
    }
    std::fs::write(&ply, bytes).expect("write");
    let c = read_cloud(&ply).expect("ply");
    assert_eq!(c.points.len(), 2);
    assert_eq!(c.skipped, 1);
    let ij = temp("intrinsics.json");
    std::fs::write(
        &ij,
        r#"{"width": 640, "height": 480, "fx": 525, "fy": 525, "cx": 319.5, "cy": 239.5}"#,
    )
    .expect("write");
    assert_eq!(read_intrinsics(&ij).expect("intrinsics").width, 640);
    let pj = temp("pose.json");
    std::fs::write(
        &pj,
        r#"{"position": [1, 2, 3], "orientation": [0, 0, 0, 1.0005]}"#,
    )
    .expect("write");
    assert!((read_pose(&pj).expect("pose").rotation.length() - 1.0).abs() < 1e-6);
}

#[test]
fn bad_sensor_files_are_refused_naming_them() {
    let cases: Vec<(&str, Vec<u8>)> = vec![
        ("empty.pcd", Vec::new()),
        ("no-xyz.pcd", b"VERSION 0.7\nFIELDS a b c\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 1\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 1\nDATA ascii\n1 2 3\n".to_vec()),
        ("short.pcd", b"VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 1000\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 1000\nDATA binary\nabcdefgh".to_vec()),
        ("fields.pcd", b"VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 2\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 2\nDATA ascii\n1 2\n3 4 5\n".to_vec()),
        ("allnan.pcd", b"VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 1\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 1\nDATA ascii\nnan nan nan\n".to_vec()),
        ("badview.pcd", b"VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 1\nHEIGHT 1\nVIEWPOINT 0 0 0 0 0 0 0\nPOINTS 1\nDATA ascii\n1 2 3\n".to_vec()),
        ("huge.pcd", b"VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 4000000000\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 4000000000\nDATA binary_compressed\n\x01\x00\x00\x00\xff\xff\xff\xff".to_vec()),
        ("garbage.ply", b"ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nend_header\n1\n".to_vec()),
        ("cloud.xyz", b"1 2 3".to_vec()),
    ];
    for (name, bytes) in cases {
        let p = temp(name);
        std::fs::write(&p, &bytes).expect("write");
        let err = read_cloud(&p).expect_err(name);
        assert!(err.to_string().contains(name), "{name}: {err}");
    }
    let ij = temp("bad-intrinsics.json");
    std::fs::write(
        &ij,
        r#"{"width": 0, "height": 480, "fx": 525, "fy": 525, "cx": 1, "cy": 1}"#,
    )
    .expect("write");
    assert!(
        read_intrinsics(&ij)
            .expect_err("zero width")
            .to_string()
            .contains("bad-intrinsics.json")
    );
    let pj = temp("zero-quat.json");
    std::fs::write(
        &pj,
        r#"{"position": [1, 2, 3], "orientation": [0, 0, 0, 0]}"#,
    )
    .expect("write");
    assert!(
        read_pose(&pj)
            .expect_err("zero quaternion")
            .to_string()
            .contains("zero-quat.json")
    );
    let png = temp("rgb.png");
    write_png(&png, png::ColorType::Rgb, png::BitDepth::Eight, &[0; 48]);
    let i = Intrinsics {
        width: 4,
        height: 4,
        fx: 2.0,
        fy: 2.0,
        cx: 2.0,
        cy: 2.0,
    };
    assert!(
        read_depth_png(&png, &i, 0.001)
            .expect_err("8-bit RGB")
            .to_string()
            .contains("rgb.png")
    );
    let i2 = Intrinsics {
        width: 640,
        ..Intrinsics::vga()
    };
    let d16 = temp("small16.png");
    write_png(
        &d16,
        png::ColorType::Grayscale,
        png::BitDepth::Sixteen,
        &[0; 32],
    );
    assert!(read_depth_png(&d16, &i2, 0.001).is_err());
    // Found by the depth_png fuzz target: a header claiming 8 × 1,179,537,545 pixels made the
    // reader allocate 18.9 GB before looking (its header CRC made valid here: fuzzing builds
    // skip PNG checksums); the size is now checked from the header.
    let huge = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/fuzz-oom-huge-header.png");
    let e = read_depth_png(&huge, &i2, 0.001)
        .expect_err("a claimed size unlike the intrinsics")
        .to_string();
    assert!(
        e.contains("fuzz-oom-huge-header.png") && e.contains("8 × 1179537545 pixels"),
        "{e}"
    );
    assert!(Observations::new(vec![]).is_err());
    assert!(
        Observations::new(vec![View::Cloud {
            points: vec![],
            origin: Vec3::ZERO
        }])
        .is_err()
    );
}

#[test]
fn compressed_pcd_with_extra_fields_and_big_endian_ply_are_read() {
    use pcd_rs::{DataKind, DynRecord, Field, Schema, ValueKind, WriterInit};
    let p = temp("compressed.pcd");
    let schema: Schema = vec![
        ("x".to_string(), ValueKind::F32, 1),
        ("y".to_string(), ValueKind::F32, 1),
        ("z".to_string(), ValueKind::F32, 1),
        ("intensity".to_string(), ValueKind::U8, 1),
    ]
    .into_iter()
    .collect();
    let mut w = WriterInit {
        width: 3,
        height: 1,
        viewpoint: Default::default(),
        data_kind: DataKind::BinaryCompressed,
        schema: Some(schema),
        version: None,
    }
    .create::<DynRecord, _>(&p)
    .expect("writer");
    for (x, y, z) in [(0.1f32, 0.2, 0.3), (f32::NAN, 0.0, 0.0), (1.0, 2.0, 3.0)] {
        w.push(&DynRecord(vec![
            Field::F32(vec![x]),
            Field::F32(vec![y]),
            Field::F32(vec![z]),
            Field::U8(vec![7]),
        ]))
        .expect("push");
    }
    w.finish().expect("finish");
    let c = read_cloud(&p).expect("compressed PCD");
    assert_eq!(
        c.points,
        vec![Vec3::new(0.1, 0.2, 0.3), Vec3::new(1.0, 2.0, 3.0)]
    );
    assert_eq!(c.skipped, 1);
    assert!(c.viewpoint.expect("default viewpoint").translation.length() < 1e-9);

    let ply = temp("be.ply");
    let mut bytes = b"ply\nformat binary_big_endian 1.0\nelement vertex 2\nproperty double x\nproperty double y\nproperty double z\nproperty uchar red\nend_header\n".to_vec();
    for v in [[0.5f64, -0.25, 2.0], [1.0, 1.0, 1.0]] {
        for c in v {
            bytes.extend_from_slice(&c.to_be_bytes());
        }
        bytes.push(200);
    }
    std::fs::write(&ply, bytes).expect("write");
    assert_eq!(
        read_cloud(&ply).expect("big endian PLY").points,
        vec![Vec3::new(0.5, -0.25, 2.0), Vec3::ONE]
    );
}

/// Writes a 4 × 4 PNG of `color` and `depth` whose samples are `data`.
fn write_png(path: &std::path::Path, color: png::ColorType, depth: png::BitDepth, data: &[u8]) {
    let file = std::fs::File::create(path).expect("create");
    let mut enc = png::Encoder::new(file, 4, 4);
    enc.set_color(color);
    enc.set_depth(depth);
    let mut w = enc.write_header().expect("header");
    w.write_image_data(data).expect("data");
    w.finish().expect("finish");
}

#[test]
fn a_point_is_seen_free_where_the_grid_cell_around_it_is_empty() {
    let spec = GridSpec::zhang2011();
    let eye = Vec3::new(0.55, -0.25, 0.45);
    let view = scan(NoiseModel::none(), eye);
    let View::Depth {
        image,
        world_from_camera,
    } = view.clone()
    else {
        unreachable!()
    };
    let points: Vec<Vec3> = (0..image.intrinsics.height)
        .flat_map(|v| (0..image.intrinsics.width).map(move |u| (u, v)))
        .filter_map(|(u, v)| image.point(u, v))
        .map(|p| world_from_camera.transform_point(p))
        .collect();
    let cloud = View::Cloud {
        points,
        origin: world_from_camera.translation,
    };
    for (name, view) in [("depth", view), ("cloud", cloud)] {
        let obs = Observations::new(vec![view]).expect("obs");
        // Between the camera and the box, behind the box, and out of the camera's view.
        let front = Vec3::new(0.0, 0.0, 0.05).lerp(eye, 0.3);
        assert!(obs.seen_free(front, 0.003), "{name}: in front of the box");
        assert!(
            !obs.seen_free(Vec3::new(-0.01, 0.01, 0.05), 0.003),
            "{name}: inside it"
        );
        assert!(
            !obs.seen_free(Vec3::new(-0.05, 0.06, 0.03), 0.003),
            "{name}: behind it"
        );
        assert!(!obs.seen_free(-eye, 0.003), "{name}: behind the camera");
        // Every cell centre of a grid: free exactly where the grid says empty, but for
        // rounding at the edges of pixels (the grid's test runs on running sums).
        let pose = grasp();
        let g = obs.extract(&pose, &spec);
        let n = spec.finest();
        let cell = spec.cell_size_m(0);
        let (mut same, mut all) = (0usize, 0usize);
        for k in 0..n {
            for j in 0..n {
                for i in 0..n {
                    let c = g.get(i, j, k);
                    if c == Cell::Occupied {
                        continue;
                    }
                    let local = Vec3::new(i as f32, j as f32, k as f32) * cell
                        + Vec3::splat(0.5 * cell - 0.5 * spec.side_m());
                    let free = obs.seen_free(pose.transform_point(local), cell);
                    same += usize::from(free == (c == Cell::Empty));
                    all += 1;
                }
            }
        }
        let rate = same as f64 / all as f64;
        assert!(rate > 0.99, "{name}: agree on {rate:.4} of {all} cells");
    }
}
