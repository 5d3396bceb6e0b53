//! The robustness suite: a table of bad, odd and hostile inputs, each with the command it is
//! given to, the exit status it must end with and a fragment of the one line it must print.
//!
//! Every case also must: print exactly one line on standard error (no progress line or
//! "skipped" before it, no "internal error", no panic message), name the file it is about
//! when it is about a file, and leave nothing behind in its folder (no output file, no
//! temporary file). The table is the suite; README's reliability section counts its cases
//! by kind.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

/// What a case's input file holds.
enum Content {
    /// Text, written as is.
    Text(&'static str),
    /// Bytes made from the fixture's good files.
    Made(fn(&Fixture) -> Vec<u8>),
}

/// One row of the table.
struct Case {
    /// What kind of input is bad (the README counts cases by kind).
    kind: &'static str,
    /// A name unique in the table: the case's folder.
    name: &'static str,
    /// The input files the case writes into its folder, by name.
    files: &'static [(&'static str, Content)],
    /// The command line, split at spaces: `{dir}` is the case's folder, `{db}`, `{cloud}`,
    /// `{grasps}`, `{mesh}`, `{depth}`, `{intrinsics}`, `{camera}` the fixture's good files,
    /// `{evaluate}` is `evaluate --db {db} --grasps {grasps}` and `{build}` is
    /// `build-db --objects {mesh} --out {dir}/out.gmdb`.
    args: &'static str,
    /// The exit status expected.
    exit: i32,
    /// A fragment of the error line (`{dir}` as in `args`).
    says: &'static str,
}

/// Good files the cases start from, made once per test run.
struct Fixture {
    dir: PathBuf,
    db: PathBuf,
    cloud: PathBuf,
    grasps: PathBuf,
    mesh: PathBuf,
    depth: PathBuf,
    intrinsics: PathBuf,
    camera: PathBuf,
}

fn graspmatch(args: &[String]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_graspmatch"))
        .args(args)
        .env("GRASPMATCH_CACHE", "/nonexistent/graspmatch-cache")
        .output()
        .expect("the binary runs")
}

fn fixture() -> &'static Fixture {
    static F: OnceLock<Fixture> = OnceLock::new();
    F.get_or_init(|| {
        // Under Cargo's target folder rather than the system's temporary one: shared by this
        // binary's tests, nothing removes it when they end, and `cargo clean` does.
        let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("gm-robustness-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let objects = dir.join("objects");
        std::fs::create_dir_all(&objects).expect("dir");
        let mesh = objects.join("box.stl");
        graspmatch_geometry::Mesh::cuboid(glam::Vec3::new(0.02, 0.03, 0.05))
            .write_stl(&mesh)
            .expect("mesh");
        let db = dir.join("db.gmdb");
        let s = |p: &Path| p.display().to_string();
        let run = |args: &[String]| {
            let o = graspmatch(args);
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        };
        run(&[
            "build-db".into(),
            "--objects".into(),
            s(&objects),
            "--out".into(),
            s(&db),
            "--good".into(),
            "8".into(),
            "--bad".into(),
            "9".into(),
            "--colliding".into(),
            "2".into(),
            "--max-candidates".into(),
            "400".into(),
        ]);
        let scan = dir.join("scan");
        run(&[
            "scan".into(),
            "--objects".into(),
            s(&mesh),
            "--noise".into(),
            "none".into(),
            "--out-dir".into(),
            s(&scan),
        ]);
        let grasps = dir.join("grasps.json");
        std::fs::write(
            &grasps,
            r#"{"frame": "world", "grasps": [{"id": "g0", "position": [0, 0, 0.05], "orientation": [0, 0.70710678, 0, 0.70710678]}]}"#,
        )
        .expect("grasps");
        Fixture {
            db,
            cloud: scan.join("cloud.pcd"),
            grasps,
            mesh,
            depth: scan.join("depth.png"),
            intrinsics: scan.join("intrinsics.json"),
            camera: scan.join("camera_pose.json"),
            dir,
        }
    })
}

fn read(p: &Path) -> Vec<u8> {
    std::fs::read(p).expect("fixture file")
}

/// The good database with `f` applied to its bytes (no checksum recomputed).
fn db_with(f: &Fixture, edit: impl Fn(&mut Vec<u8>)) -> Vec<u8> {
    let mut b = read(&f.db);
    edit(&mut b);
    b
}

/// An ASCII PCD header of `fields` lines and a body.
const PCD_HEAD: &str = "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 2\nHEIGHT 1\nVIEWPOINT 0 0 1 1 0 0 0\nPOINTS 2\nDATA ascii\n";

const CASES: &[Case] = &[
    // ---- point clouds ----
    Case {
        kind: "point cloud",
        name: "pcd-empty",
        files: &[("c.pcd", Content::Text(""))],
        args: "{evaluate} --cloud {dir}/c.pcd",
        exit: 2,
        says: "c.pcd",
    },
    Case {
        kind: "point cloud",
        name: "pcd-points-lie",
        files: &[(
            "c.pcd",
            Content::Text(
                "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 1000000\nHEIGHT 1\nVIEWPOINT 0 0 1 1 0 0 0\nPOINTS 1000000\nDATA binary\n\x01\x02",
            ),
        )],
        args: "{evaluate} --cloud {dir}/c.pcd",
        exit: 2,
        says: "c.pcd",
    },
    Case {
        kind: "point cloud",
        name: "pcd-count-huge",
        files: &[(
            "c.pcd",
            Content::Text(
                "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z pad\nSIZE 4 4 4 1\nTYPE F F F U\nCOUNT 1 1 1 4611686018427387904\nWIDTH 1\nHEIGHT 1\nVIEWPOINT 0 0 1 1 0 0 0\nPOINTS 1\nDATA binary\n\x00\x00\x00\x00",
            ),
        )],
        args: "{evaluate} --cloud {dir}/c.pcd",
        exit: 2,
        says: "c.pcd",
    },
    Case {
        kind: "point cloud",
        name: "pcd-no-viewpoint",
        files: &[(
            "c.pcd",
            Content::Text(
                "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 2\nHEIGHT 1\nPOINTS 2\nDATA ascii\n0 0 0\n0.01 0 0\n",
            ),
        )],
        args: "{evaluate} --cloud {dir}/c.pcd",
        exit: 2,
        says: "VIEWPOINT",
    },
    Case {
        kind: "point cloud",
        name: "pcd-bad-number",
        files: &[(
            "c.pcd",
            Content::Made(|_| format!("{PCD_HEAD}0 0 zero\n0 0 0\n").into_bytes()),
        )],
        args: "{evaluate} --cloud {dir}/c.pcd",
        exit: 2,
        says: "c.pcd",
    },
    Case {
        kind: "point cloud",
        name: "pcd-all-nan",
        files: &[(
            "c.pcd",
            Content::Made(|_| format!("{PCD_HEAD}nan nan nan\nnan 0 0\n").into_bytes()),
        )],
        args: "{evaluate} --cloud {dir}/c.pcd",
        exit: 2,
        says: "c.pcd",
    },
    Case {
        kind: "point cloud",
        name: "pcd-millimetres",
        files: &[(
            "c.pcd",
            Content::Made(|_| format!("{PCD_HEAD}0 0 0\n400 300 500\n").into_bytes()),
        )],
        args: "{evaluate} --cloud {dir}/c.pcd",
        exit: 2,
        says: "--cloud-scale",
    },
    Case {
        kind: "point cloud",
        name: "pcd-viewpoint-huge",
        files: &[(
            "c.pcd",
            Content::Text(
                "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 2\nHEIGHT 1\nVIEWPOINT 1e39 0 1 1 0 0 0\nPOINTS 2\nDATA ascii\n0 0 0\n0.01 0 0\n",
            ),
        )],
        args: "{evaluate} --cloud {dir}/c.pcd",
        exit: 2,
        says: "c.pcd",
    },
    Case {
        kind: "point cloud",
        name: "ply-no-viewpoint",
        files: &[(
            "c.ply",
            Content::Text(
                "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 0\n0.01 0 0\n",
            ),
        )],
        args: "{evaluate} --cloud {dir}/c.ply",
        exit: 2,
        says: "viewpoint",
    },
    Case {
        kind: "point cloud",
        name: "ply-vertex-count-lies",
        files: &[(
            "c.ply",
            Content::Text(
                "ply\nformat binary_little_endian 1.0\nelement vertex 4000000000\nproperty float x\nproperty float y\nproperty float z\nend_header\n\x00\x00",
            ),
        )],
        args: "{evaluate} --cloud {dir}/c.ply --viewpoint 0,0,1",
        exit: 2,
        says: "c.ply",
    },
    Case {
        kind: "point cloud",
        name: "cloud-unknown-extension",
        files: &[("c.xyz", Content::Text("0 0 0\n"))],
        args: "{evaluate} --cloud {dir}/c.xyz",
        exit: 2,
        says: "c.xyz",
    },
    Case {
        kind: "point cloud",
        name: "cloud-missing",
        files: &[],
        args: "{evaluate} --cloud {dir}/none.pcd",
        exit: 2,
        says: "none.pcd",
    },
    // ---- depth images and cameras ----
    Case {
        kind: "depth image",
        name: "depth-not-png",
        files: &[("d.png", Content::Text("not a png"))],
        args: "{evaluate} --depth {dir}/d.png --intrinsics {intrinsics} --camera-pose {camera}",
        exit: 2,
        says: "d.png",
    },
    Case {
        kind: "depth image",
        name: "depth-truncated",
        files: &[(
            "d.png",
            Content::Made(|f| {
                let b = read(&f.depth);
                b[..b.len() / 2].to_vec()
            }),
        )],
        args: "{evaluate} --depth {dir}/d.png --intrinsics {intrinsics} --camera-pose {camera}",
        exit: 2,
        says: "d.png",
    },
    Case {
        kind: "depth image",
        name: "depth-header-claims-a-billion-rows",
        files: &[(
            "d.png",
            Content::Made(|_| {
                // Found by fuzzing: the reader allocated 18.9 GB before checking the size.
                read(
                    &Path::new(env!("CARGO_MANIFEST_DIR"))
                        .join("../graspmatch-sensor/tests/data/fuzz-oom-huge-header.png"),
                )
            }),
        )],
        args: "{evaluate} --depth {dir}/d.png --intrinsics {intrinsics} --camera-pose {camera}",
        exit: 2,
        says: "8 × 1179537545 pixels",
    },
    Case {
        kind: "depth image",
        name: "intrinsics-size-differs",
        files: &[(
            "i.json",
            Content::Text(
                r#"{"width": 320, "height": 240, "fx": 300, "fy": 300, "cx": 160, "cy": 120}"#,
            ),
        )],
        args: "{evaluate} --depth {depth} --intrinsics {dir}/i.json --camera-pose {camera}",
        exit: 2,
        says: "320",
    },
    Case {
        kind: "depth image",
        name: "intrinsics-zero-focal",
        files: &[(
            "i.json",
            Content::Text(
                r#"{"width": 640, "height": 480, "fx": 0, "fy": 525, "cx": 320, "cy": 240}"#,
            ),
        )],
        args: "{evaluate} --depth {depth} --intrinsics {dir}/i.json --camera-pose {camera}",
        exit: 2,
        says: "i.json",
    },
    Case {
        kind: "depth image",
        name: "intrinsics-not-json",
        files: &[("i.json", Content::Text("{width: 640"))],
        args: "{evaluate} --depth {depth} --intrinsics {dir}/i.json --camera-pose {camera}",
        exit: 2,
        says: "i.json",
    },
    Case {
        kind: "depth image",
        name: "camera-zero-quaternion",
        files: &[(
            "p.json",
            Content::Text(r#"{"position": [0, 0, 1], "orientation": [0, 0, 0, 0]}"#),
        )],
        args: "{evaluate} --depth {depth} --intrinsics {intrinsics} --camera-pose {dir}/p.json",
        exit: 2,
        says: "p.json",
    },
    Case {
        kind: "depth image",
        name: "camera-position-1e39",
        files: &[(
            "p.json",
            Content::Text(r#"{"position": [1e39, 0, 1], "orientation": [0, 0, 0, 1]}"#),
        )],
        args: "{evaluate} --depth {depth} --intrinsics {intrinsics} --camera-pose {dir}/p.json",
        exit: 2,
        says: "p.json",
    },
    Case {
        kind: "depth image",
        name: "depth-without-intrinsics",
        files: &[],
        args: "{evaluate} --depth {depth}",
        exit: 2,
        says: "--intrinsics",
    },
    // ---- grasps files ----
    Case {
        kind: "grasps file",
        name: "grasps-nan",
        files: &[(
            "g.json",
            Content::Text(
                r#"{"grasps": [{"id": "a", "position": [NaN, 0, 0], "orientation": [0, 0, 0, 1]}]}"#,
            ),
        )],
        args: "evaluate --db {db} --grasps {dir}/g.json --cloud {cloud}",
        exit: 2,
        says: "g.json",
    },
    Case {
        kind: "grasps file",
        name: "grasps-1e39",
        files: &[(
            "g.json",
            Content::Text(
                r#"{"grasps": [{"id": "a", "position": [1e39, 0, 0], "orientation": [0, 0, 0, 1]}]}"#,
            ),
        )],
        args: "evaluate --db {db} --grasps {dir}/g.json --cloud {cloud}",
        exit: 2,
        says: "g.json",
    },
    Case {
        kind: "grasps file",
        name: "grasps-not-unit",
        files: &[(
            "g.json",
            Content::Text(
                r#"{"grasps": [{"id": "a", "position": [0, 0, 0], "orientation": [0, 0, 0, 2]}]}"#,
            ),
        )],
        args: "evaluate --db {db} --grasps {dir}/g.json --cloud {cloud}",
        exit: 2,
        says: "unit quaternion",
    },
    Case {
        kind: "grasps file",
        name: "grasps-duplicate-id",
        files: &[(
            "g.json",
            Content::Text(
                r#"{"grasps": [{"id": "a", "position": [0, 0, 0], "orientation": [0, 0, 0, 1]}, {"id": "a", "position": [0, 0, 0], "orientation": [0, 0, 0, 1]}]}"#,
            ),
        )],
        args: "evaluate --db {db} --grasps {dir}/g.json --cloud {cloud}",
        exit: 2,
        says: "more than once",
    },
    Case {
        kind: "grasps file",
        name: "grasps-empty",
        files: &[("g.json", Content::Text(r#"{"grasps": []}"#))],
        args: "evaluate --db {db} --grasps {dir}/g.json --cloud {cloud}",
        exit: 2,
        says: "no grasp",
    },
    Case {
        kind: "grasps file",
        name: "grasps-binary",
        files: &[("g.json", Content::Made(|_| vec![0xff, 0xfe, 0, 1, 2, 3]))],
        args: "evaluate --db {db} --grasps {dir}/g.json --cloud {cloud}",
        exit: 2,
        says: "g.json",
    },
    Case {
        kind: "grasps file",
        name: "out-is-an-input",
        files: &[],
        args: "{evaluate} --cloud {cloud} --out {grasps}",
        exit: 2,
        says: "grasps.json",
    },
    Case {
        kind: "grasps file",
        name: "grid-out-is-an-input",
        files: &[],
        args: "grid --grasps {grasps} --cloud {cloud} --out-ply {cloud}",
        exit: 2,
        says: "cloud.pcd: --out is an input",
    },
    Case {
        kind: "database",
        name: "render-out-is-the-db",
        files: &[],
        args: "render --db {db} --entry 0 --out {db}",
        exit: 2,
        says: "db.gmdb: --out is an input",
    },
    // ---- meshes ----
    Case {
        kind: "mesh",
        name: "stl-empty",
        files: &[("m.stl", Content::Text(""))],
        args: "build-db --objects {dir}/m.stl --out {dir}/out.gmdb",
        exit: 2,
        says: "m.stl",
    },
    Case {
        kind: "mesh",
        name: "stl-binary-count-lies",
        files: &[(
            "m.stl",
            Content::Made(|_| {
                let mut b = vec![0u8; 80];
                b.extend_from_slice(&1_000_000u32.to_le_bytes());
                b.extend_from_slice(&[0; 50]);
                b
            }),
        )],
        args: "build-db --objects {dir}/m.stl --out {dir}/out.gmdb",
        exit: 2,
        says: "m.stl",
    },
    Case {
        kind: "mesh",
        name: "stl-nan-vertex",
        files: &[(
            "m.stl",
            Content::Text(
                "solid x\nfacet normal 0 0 1\nouter loop\nvertex nan 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\nendsolid x\n",
            ),
        )],
        args: "build-db --objects {dir}/m.stl --out {dir}/out.gmdb",
        exit: 2,
        says: "m.stl",
    },
    Case {
        kind: "mesh",
        name: "stl-flat",
        files: &[(
            "m.stl",
            Content::Text(
                "solid\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 0.05 0 0\nvertex 0 0.05 0\nendloop\nendfacet\nendsolid\n",
            ),
        )],
        args: "build-db --objects {dir}/m.stl --out {dir}/out.gmdb",
        exit: 2,
        says: "m.stl",
    },
    Case {
        kind: "mesh",
        name: "stl-millimetres",
        files: &[(
            "m.stl",
            Content::Made(|_| {
                let mut p =
                    std::env::temp_dir().join(format!("gm-rb-mm-{}.stl", std::process::id()));
                graspmatch_geometry::Mesh::cuboid(glam::Vec3::new(20.0, 30.0, 50.0))
                    .write_stl(&p)
                    .expect("mesh");
                let b = std::fs::read(&p).expect("read");
                let _ = std::fs::remove_file(std::mem::take(&mut p));
                b
            }),
        )],
        args: "build-db --objects {dir}/m.stl --out {dir}/out.gmdb",
        exit: 2,
        says: "--scale",
    },
    Case {
        kind: "mesh",
        name: "obj-face-index-past-end",
        files: &[(
            "m.obj",
            Content::Text("v 0 0 0\nv 0.05 0 0\nv 0 0.05 0\nf 1 2 9\n"),
        )],
        args: "build-db --objects {dir}/m.obj --out {dir}/out.gmdb",
        exit: 2,
        says: "m.obj",
    },
    Case {
        kind: "mesh",
        name: "out-is-the-mesh",
        files: &[],
        args: "build-db --objects {mesh} --out {mesh}",
        exit: 2,
        says: "box.stl",
    },
    // ---- parameter files ----
    Case {
        kind: "parameter file",
        name: "params-keep-huge",
        files: &[(
            "p.toml",
            Content::Text("keep = [4611686018427387904, 100, 100, 100]\n"),
        )],
        args: "{evaluate} --cloud {cloud} --params {dir}/p.toml",
        exit: 2,
        says: "p.toml",
    },
    Case {
        kind: "parameter file",
        name: "params-not-toml",
        files: &[("p.toml", Content::Text("keep = [\n"))],
        args: "{evaluate} --cloud {cloud} --params {dir}/p.toml",
        exit: 2,
        says: "p.toml",
    },
    Case {
        kind: "parameter file",
        name: "params-unknown-field",
        files: &[("p.toml", Content::Text("kep = 3\n"))],
        args: "{evaluate} --cloud {cloud} --params {dir}/p.toml",
        exit: 2,
        says: "p.toml",
    },
    Case {
        kind: "parameter file",
        name: "dataset-share-1.5",
        files: &[("d.toml", Content::Text("perturb_share = 1.5\n"))],
        args: "{build} --dataset {dir}/d.toml",
        exit: 2,
        says: "d.toml: perturb_share",
    },
    Case {
        kind: "parameter file",
        name: "dataset-negative-offset",
        files: &[(
            "d.toml",
            Content::Text("[sampling]\nmax_depth_offset_m = -0.01\n"),
        )],
        args: "{build} --dataset {dir}/d.toml",
        exit: 2,
        says: "d.toml",
    },
    Case {
        kind: "parameter file",
        name: "gripper-negative",
        files: &[(
            "g.toml",
            Content::Text(
                "name = \"neg\"\nmax_opening_m = -0.08\nfinger_length_m = 0.04\npad_height_m = 0.02\nfinger_thickness_m = 0.01\npalm_depth_m = 0.04\npalm_width_m = 0.1\npalm_height_m = 0.05\n",
            ),
        )],
        args: "{build} --gripper {dir}/g.toml",
        exit: 2,
        says: "g.toml",
    },
    Case {
        kind: "parameter file",
        name: "physics-trials-zero",
        files: &[("p.toml", Content::Text("[trial]\ntrials = 0\n"))],
        args: "{build} --labels physics --physics {dir}/p.toml",
        exit: 2,
        says: "p.toml",
    },
    // ---- database files ----
    Case {
        kind: "database",
        name: "db-empty",
        files: &[("x.gmdb", Content::Text(""))],
        args: "evaluate --db {dir}/x.gmdb --grasps {grasps} --cloud {cloud}",
        exit: 2,
        says: "x.gmdb",
    },
    Case {
        kind: "database",
        name: "db-foreign",
        files: &[("x.gmdb", Content::Text("solid cube\n"))],
        args: "evaluate --db {dir}/x.gmdb --grasps {grasps} --cloud {cloud}",
        exit: 2,
        says: "not a graspmatch database",
    },
    Case {
        kind: "database",
        name: "db-truncated",
        files: &[(
            "x.gmdb",
            Content::Made(|f| db_with(f, |b| b.truncate(b.len() - 1000))),
        )],
        args: "evaluate --db {dir}/x.gmdb --grasps {grasps} --cloud {cloud}",
        exit: 2,
        says: "truncated",
    },
    Case {
        kind: "database",
        name: "db-bit-flip",
        files: &[(
            "x.gmdb",
            Content::Made(|f| {
                db_with(f, |b| {
                    let at = b.len() / 2;
                    b[at] ^= 0x40;
                })
            }),
        )],
        args: "evaluate --db {dir}/x.gmdb --grasps {grasps} --cloud {cloud}",
        exit: 2,
        says: "checksum",
    },
    Case {
        kind: "database",
        name: "db-newer-version",
        files: &[("x.gmdb", Content::Made(|f| db_with(f, |b| b[8] = 99)))],
        args: "evaluate --db {dir}/x.gmdb --grasps {grasps} --cloud {cloud}",
        exit: 2,
        says: "newer",
    },
    Case {
        kind: "database",
        name: "db-verify-truncated",
        files: &[("x.gmdb", Content::Made(|f| db_with(f, |b| b.truncate(200))))],
        args: "db verify {dir}/x.gmdb",
        exit: 2,
        says: "x.gmdb",
    },
    Case {
        kind: "database",
        name: "db-index-damaged",
        files: &[
            ("x.gmdb", Content::Made(|f| read(&f.db))),
            ("x.gmdb.idx", Content::Text("GMINDEX1 but nothing after it")),
        ],
        args: "db verify {dir}/x.gmdb",
        exit: 2,
        says: "x.gmdb.idx",
    },
    Case {
        kind: "database",
        name: "db-is-a-folder",
        files: &[],
        args: "evaluate --db {dir} --grasps {grasps} --cloud {cloud}",
        exit: 2,
        says: "{dir}",
    },
    // ---- command-line values ----
    Case {
        kind: "command line",
        name: "unknown-preset",
        files: &[],
        args: "{evaluate} --cloud {cloud} --preset fastest",
        exit: 2,
        says: "fastest",
    },
    Case {
        kind: "command line",
        name: "region-nan",
        files: &[],
        args: "plan --db {db} --cloud {cloud} --region 0,0,0,1,1,NaN",
        exit: 2,
        says: "NaN",
    },
    Case {
        kind: "command line",
        name: "top-zero",
        files: &[],
        args: "plan --db {db} --cloud {cloud} --top 0",
        exit: 2,
        says: "--top",
    },
    Case {
        kind: "command line",
        name: "cloud-scale-negative",
        files: &[],
        args: "{evaluate} --cloud {cloud} --cloud-scale -1",
        exit: 2,
        says: "cloud-scale",
    },
    Case {
        kind: "command line",
        name: "shard-past-count",
        files: &[],
        args: "{build} --shard 9/8",
        exit: 2,
        says: "9/8",
    },
    Case {
        kind: "command line",
        name: "unknown-gripper",
        files: &[],
        args: "{evaluate} --cloud {cloud} --gripper robotiq-9000",
        exit: 2,
        says: "robotiq-9000",
    },
];

fn expand(text: &str, f: &Fixture, dir: &Path) -> String {
    let s = |p: &Path| p.display().to_string();
    text.replace("{dir}", &s(dir))
        .replace("{db}", &s(&f.db))
        .replace("{cloud}", &s(&f.cloud))
        .replace("{grasps}", &s(&f.grasps))
        .replace("{mesh}", &s(&f.mesh))
        .replace("{depth}", &s(&f.depth))
        .replace("{intrinsics}", &s(&f.intrinsics))
        .replace("{camera}", &s(&f.camera))
}

/// Runs one case; returns what went wrong, if anything.
fn run(case: &Case, f: &Fixture) -> Option<String> {
    let dir = f.dir.join("cases").join(case.name);
    std::fs::create_dir_all(&dir).expect("case dir");
    for (name, content) in case.files {
        let bytes = match content {
            Content::Text(t) => t.as_bytes().to_vec(),
            Content::Made(make) => make(f),
        };
        std::fs::write(dir.join(name), bytes).expect("case file");
    }
    let before: Vec<_> = listing(&dir);
    let inputs = [&f.db, &f.cloud, &f.grasps, &f.mesh].map(|p| read(p));
    let args: Vec<String> = case
        .args
        .replace("{evaluate}", "evaluate --db {db} --grasps {grasps}")
        .replace("{build}", "build-db --objects {mesh} --out {dir}/out.gmdb")
        .split_whitespace()
        .map(|a| expand(a, f, &dir))
        .collect();
    let o = graspmatch(&args);
    let err = String::from_utf8_lossy(&o.stderr);
    let says = expand(case.says, f, &dir);
    let mut wrong = Vec::new();
    if o.status.code() != Some(case.exit) {
        wrong.push(format!("exit {:?}, want {}", o.status.code(), case.exit));
    }
    if err.trim_end().lines().count() != 1 {
        wrong.push("not exactly one line on stderr".into());
    }
    if !err.contains(&says) {
        wrong.push(format!("does not say {says:?}"));
    }
    if err.contains("internal error") || err.contains("panicked") {
        wrong.push("a panic".into());
    }
    if listing(&dir) != before {
        wrong.push(format!("left files behind: {:?}", listing(&dir)));
    }
    if [&f.db, &f.cloud, &f.grasps, &f.mesh].map(|p| read(p)) != inputs {
        wrong.push("changed a fixture file".into());
    }
    (!wrong.is_empty()).then(|| {
        format!(
            "{} ({}): {}; stderr: {}",
            case.name,
            case.kind,
            wrong.join(", "),
            err.trim_end()
        )
    })
}

fn listing(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .expect("list")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// Every case of the table behaves as its row says.
#[test]
fn every_bad_input_of_the_table_is_refused_as_it_says() {
    let f = fixture();
    let mut names = std::collections::HashSet::new();
    for c in CASES {
        assert!(names.insert(c.name), "case {} twice", c.name);
    }
    let failures: Vec<String> = CASES.iter().filter_map(|c| run(c, f)).collect();
    let mut kinds = std::collections::BTreeMap::<&str, usize>::new();
    for c in CASES {
        *kinds.entry(c.kind).or_default() += 1;
    }
    println!("robustness cases by kind: {kinds:?}");
    assert!(
        failures.is_empty(),
        "{} of {} cases failed:\n{}",
        failures.len(),
        CASES.len(),
        failures.join("\n")
    );
}
