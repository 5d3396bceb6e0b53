//! `build-db`, `db info/verify/merge` and `bench match --db` end to end, on meshes the test
//! generates (nothing from outside the repository).

use std::path::Path;
use std::process::{Command, Output};

use glam::Vec3;
use graspmatch_geometry::Mesh;

fn graspmatch(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_graspmatch"))
        .args(args)
        .output()
        .expect("the binary runs")
}

mod common;
use common::Scratch;

fn dir(name: &str) -> Scratch {
    Scratch::new(&format!("graspmatch-build-{name}"))
}

/// A folder with two small objects and a file that is not a mesh (one per test: tests run
/// in parallel).
fn objects(test: &str) -> Scratch {
    let d = dir(&format!("objects-{test}"));
    Mesh::cuboid(Vec3::new(0.02, 0.03, 0.05))
        .write_stl(&d.join("box.stl"))
        .expect("write");
    Mesh::cylinder(0.025, 0.1, 32)
        .write_stl(&d.join("can.stl"))
        .expect("write");
    std::fs::write(d.join("README.txt"), "not a mesh").expect("write");
    d
}

fn s(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

const SMALL: [&str; 8] = [
    "--good",
    "12",
    "--bad",
    "9",
    "--colliding",
    "3",
    "--max-candidates",
    "600",
];

fn build(objects: &Path, out: &Path, extra: &[&str]) -> Output {
    let mut args = vec!["build-db", "--objects", s(objects), "--out", s(out)];
    args.extend(SMALL);
    args.extend(extra);
    graspmatch(&args)
}

#[test]
fn build_info_verify_merge_and_match() {
    let objs = objects("main");
    let d = dir("db");
    let a = d.join("a.gmdb");
    let o = build(&objs, &a, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(out.contains("box.stl") && out.contains("can.stl"), "{out}");
    assert!(out.contains("grids/s"), "{out}");

    // Same inputs and seed: the same bytes. Another seed: another file.
    let b = d.join("b.gmdb");
    assert!(build(&objs, &b, &[]).status.success());
    assert_eq!(
        std::fs::read(&a).expect("read"),
        std::fs::read(&b).expect("read")
    );
    let c = d.join("c.gmdb");
    assert!(build(&objs, &c, &["--seed", "9"]).status.success());
    assert_ne!(
        std::fs::read(&a).expect("read"),
        std::fs::read(&c).expect("read")
    );

    let o = graspmatch(&["db", "info", s(&a)]);
    assert!(o.status.success());
    let info = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(
        info.contains("pr2") && info.contains("[40, 25, 10, 5]"),
        "{info}"
    );
    let row = info
        .lines()
        .find(|l| l.starts_with("box.stl"))
        .expect("a row for the box");
    let counts: Vec<usize> = row
        .split_whitespace()
        .skip(1)
        .take(3)
        .map(|x| x.parse().expect("count"))
        .collect();
    assert_eq!(counts, vec![12, 9, 3], "{row}");

    let png = d.join("entry.png");
    let o = graspmatch(&[
        "render",
        "--db",
        s(&a),
        "--entry",
        "3",
        "--out",
        s(&png),
        "--size",
        "200",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let img = graspmatch_render::RgbImage::read_png(&png).expect("a PNG");
    assert_eq!((img.width(), img.height()), (200, 200));
    let red = img.pixels().filter(|p| p.0[0] > 120 && p.0[1] < 80).count();
    assert!(red > 100, "occupied cells drawn: {red} red pixels");
    let o = graspmatch(&[
        "render",
        "--db",
        s(&a),
        "--entry",
        "99999",
        "--out",
        s(&png),
    ]);
    assert_eq!(o.status.code(), Some(2));

    let o = graspmatch(&["db", "verify", s(&a)]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));

    // The index beside it: written on request, reported, verified, and the same matching.
    let before = graspmatch(&["bench", "match", "--db", s(&a), "--queries", "20", "--json"]);
    let o = graspmatch(&["db", "index", s(&a)]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let idx = d.join("a.gmdb.idx");
    assert!(String::from_utf8_lossy(&o.stdout).contains("a.gmdb.idx") && idx.exists());
    let info = String::from_utf8_lossy(&graspmatch(&["db", "info", s(&a)]).stdout).into_owned();
    assert!(
        info.lines()
            .any(|l| l.starts_with("index") && l.contains("a.gmdb.idx")),
        "{info}"
    );
    let o = graspmatch(&["db", "verify", s(&a)]);
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("index"),
        "{o:?}"
    );
    let after = graspmatch(&["bench", "match", "--db", s(&a), "--queries", "20", "--json"]);
    for o in [&before, &after] {
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("JSON");
        assert_eq!(v["index"]["same_results"], true, "{v}");
        assert_eq!(
            v["matched_fraction"],
            serde_json::from_slice::<serde_json::Value>(&before.stdout).expect("JSON")["matched_fraction"]
        );
    }
    // Rewriting the database (a small one) removes the index that described the old file.
    assert!(build(&objs, &a, &["--seed", "9"]).status.success());
    assert!(!idx.exists());
    assert!(build(&objs, &a, &[]).status.success());

    let m = d.join("m.gmdb");
    let o = graspmatch(&["db", "merge", s(&a), s(&c), "--out", s(&m)]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let info = String::from_utf8_lossy(&graspmatch(&["db", "info", s(&m)]).stdout).into_owned();
    assert!(info.contains("box.stl"));
    let total = info
        .lines()
        .find(|l| l.starts_with("total"))
        .expect("total row");
    let sum: usize = total
        .split_whitespace()
        .skip(1)
        .map(|x| x.parse::<usize>().expect("count"))
        .sum();
    let single: usize = {
        let i = String::from_utf8_lossy(&graspmatch(&["db", "info", s(&a)]).stdout).into_owned();
        i.lines()
            .find(|l| l.starts_with("total"))
            .expect("total")
            .split_whitespace()
            .skip(1)
            .map(|x| x.parse::<usize>().expect("n"))
            .sum()
    };
    assert!(sum > single, "merged {sum} vs single {single}");

    let o = graspmatch(&[
        "bench",
        "match",
        "--db",
        s(&a),
        "--queries",
        "10",
        "--exhaustive-queries",
        "2",
        "--reference-queries",
        "1",
        "--json",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("json");
    assert_eq!(v["db_grids"].as_u64(), Some(single as u64));
    assert!(v["matched_fraction"].as_f64().expect("number") > 0.0);
}

#[test]
fn free_floating_and_other_grippers() {
    let objs = objects("variants");
    let d = dir("variants");
    let f = d.join("free.gmdb");
    let o = build(&objs, &f, &["--no-support-plane", "--gripper", "franka"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let info = String::from_utf8_lossy(&graspmatch(&["db", "info", s(&f)]).stdout).into_owned();
    assert!(info.contains("franka"), "{info}");
    // A gripper from a TOML file.
    let toml = d.join("mine.toml");
    std::fs::write(&toml, "name = \"mine\"\nmax_opening_m = 0.07\nfinger_length_m = 0.04\npad_height_m = 0.02\nfinger_thickness_m = 0.01\npalm_depth_m = 0.04\npalm_width_m = 0.09\npalm_height_m = 0.05\n").expect("write");
    let g = d.join("mine.gmdb");
    let o = build(&objs, &g, &["--gripper", s(&toml)]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&graspmatch(&["db", "info", s(&g)]).stdout).contains("mine"));
}

#[test]
fn bad_inputs_exit_2_naming_the_problem_and_write_nothing() {
    let d = dir("bad");
    let bad_objects = objects("bad");
    let out = d.join("never.gmdb");
    // Parameter files with values that used to panic inside the sampler.
    let share = d.join("share.toml");
    std::fs::write(&share, "perturb_share = 1.5\n").expect("write");
    let offset = d.join("offset.toml");
    std::fs::write(&offset, "[sampling]\nmax_depth_offset_m = -0.01\n").expect("write");
    let cases: Vec<(Vec<String>, &str)> = vec![
        (
            vec![
                "--objects".into(),
                s(&bad_objects).into(),
                "--dataset".into(),
                s(&share).into(),
            ],
            "share.toml: perturb_share must be in [0, 1], got 1.5",
        ),
        (
            vec![
                "--objects".into(),
                s(&bad_objects).into(),
                "--dataset".into(),
                s(&offset).into(),
            ],
            "offset.toml: sampling.max_depth_offset_m",
        ),
        (
            vec!["--objects".into(), "/nonexistent/meshes".into()],
            "/nonexistent/meshes",
        ),
        (vec!["--objects".into(), s(&d).into()], "no .stl"),
        (
            vec![
                "--objects".into(),
                s(&bad_objects).into(),
                "--gripper".into(),
                "nope".into(),
            ],
            "nope",
        ),
        (
            vec![
                "--objects".into(),
                s(&bad_objects).into(),
                "--scale=-1".into(),
            ],
            "scale",
        ),
        (
            vec![
                "--objects".into(),
                s(&bad_objects).into(),
                "--labels".into(),
                "physics".into(),
                "--no-support-plane".into(),
            ],
            "support plane",
        ),
        (
            vec![
                "--objects".into(),
                s(&bad_objects).into(),
                "--labels".into(),
                "both".into(),
                "--trials".into(),
                "0".into(),
            ],
            "trial.trials",
        ),
        (
            vec![
                "--objects".into(),
                s(&bad_objects).into(),
                "--labels".into(),
                "both".into(),
                "--physics".into(),
                "/nonexistent/physics.toml".into(),
            ],
            "/nonexistent/physics.toml",
        ),
    ];
    for (extra, needle) in cases {
        let mut args: Vec<String> = vec!["build-db".into(), "--out".into(), s(&out).into()];
        args.extend(extra);
        let o = Command::new(env!("CARGO_BIN_EXE_graspmatch"))
            .args(&args)
            .output()
            .expect("runs");
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(needle), "{args:?}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    }
    let broken = d.join("broken.stl");
    std::fs::write(&broken, b"solid nothing useful").expect("write");
    let o = graspmatch(&["build-db", "--objects", s(&broken), "--out", s(&out)]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("broken.stl"));
    assert!(!out.exists());

    for (name, bytes) in [
        ("foreign.gmdb", b"hello world, no database".to_vec()),
        ("empty.gmdb", Vec::new()),
    ] {
        let p = d.join(name);
        std::fs::write(&p, bytes).expect("write");
        for cmd in ["info", "verify"] {
            let o = graspmatch(&["db", cmd, s(&p)]);
            assert_eq!(o.status.code(), Some(2));
            assert!(String::from_utf8_lossy(&o.stderr).contains(name));
        }
    }
}

/// kill -9 at any moment of a build leaves the previous complete database (or the new
/// complete one), never a broken file; the next build removes the killed one's temporary file.
#[test]
fn kill_9_at_any_moment_leaves_the_previous_complete_database() {
    let objs = objects("kill-9");
    let d = dir("kill-9");
    let out = d.join("x.gmdb");
    let build_args = |seed: &str| {
        vec![
            "build-db".to_string(),
            "--objects".into(),
            s(&objs).into(),
            "--out".into(),
            s(&out).into(),
            "--seed".into(),
            seed.into(),
        ]
    };
    let o = graspmatch(
        &build_args("1")
            .iter()
            .map(String::as_str)
            .collect::<Vec<_>>(),
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let old = std::fs::read(&out).expect("old");
    for (i, ms) in [30u64, 300, 900, 1800, 3500].into_iter().enumerate() {
        let mut child = Command::new(env!("CARGO_BIN_EXE_graspmatch"))
            .args(build_args(&(i + 2).to_string()))
            .stderr(std::process::Stdio::null())
            .spawn()
            .expect("spawn");
        std::thread::sleep(std::time::Duration::from_millis(ms));
        let _ = child.kill(); // SIGKILL: nothing of the process runs after it
        let _ = child.wait();
        let now = std::fs::read(&out).expect("a database is there");
        let v = graspmatch(&["db", "verify", s(&out)]);
        assert!(
            v.status.success(),
            "killed after {ms} ms: {}",
            String::from_utf8_lossy(&v.stderr)
        );
        if now != old {
            // The build finished before the kill: the new file, complete.
            assert!(String::from_utf8_lossy(&v.stdout).contains("ok"));
        }
    }
    // A build that runs to the end replaces it and leaves no temporary file of the killed.
    let o = graspmatch(
        &build_args("9")
            .iter()
            .map(String::as_str)
            .collect::<Vec<_>>(),
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let names: Vec<String> = std::fs::read_dir(&d)
        .expect("dir")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names, ["x.gmdb"], "{names:?}");
}

/// A build far too long to finish, sent `signal` (a `kill` flag) 400 ms after it starts.
fn signalled_build(objs: &Path, out: &Path, signal: &str) -> std::process::Child {
    let child = Command::new(env!("CARGO_BIN_EXE_graspmatch"))
        .args([
            "build-db",
            "--objects",
            s(objs),
            "--out",
            s(out),
            "--max-candidates",
            "100000",
            "--good",
            "100000",
        ])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("spawn");
    std::thread::sleep(std::time::Duration::from_millis(400));
    let _ = Command::new("kill")
        .args([signal, &child.id().to_string()])
        .status();
    child
}

/// A SIGBUS (what a memory-mapped database truncated under the process raises; here sent by
/// hand) ends the process with one error line and status 2, not death by the signal.
#[cfg(unix)]
#[test]
fn a_sigbus_is_one_error_line_and_exit_2() {
    let objs = objects("sigbus");
    let d = dir("sigbus");
    let child = signalled_build(&objs, &d.join("x.gmdb"), "-BUS");
    let o = child.wait_with_output().expect("wait");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("truncated or rewritten in place"), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
}

#[test]
fn ctrl_c_leaves_no_database() {
    let objs = objects("ctrl-c");
    let d = dir("interrupt");
    let out = d.join("x.gmdb");
    let child = signalled_build(&objs, &out, "-INT");
    let o = child.wait_with_output().expect("wait");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(130), "{err}");
    assert!(err.contains("interrupted"), "{err}");
    // One line: the error, nothing before it.
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(!out.exists());
    let leftovers = std::fs::read_dir(&d).expect("dir").count();
    assert_eq!(leftovers, 0);
}

#[test]
fn physics_labels_end_to_end() {
    let objs = objects("physics");
    let d = dir("physics");
    let both = d.join("both.gmdb");
    let o = build(&objs, &both, &["--labels", "both", "--trials", "2"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(out.contains("held") && out.contains("physics:"), "{out}");
    assert!(out.contains("trials/s"), "{out}");
    // Deterministic: the same seed gives the same file, physics included.
    let again = d.join("again.gmdb");
    assert!(
        build(&objs, &again, &["--labels", "both", "--trials", "2"])
            .status
            .success()
    );
    assert_eq!(
        std::fs::read(&both).expect("read"),
        std::fs::read(&again).expect("read")
    );

    let info = String::from_utf8_lossy(&graspmatch(&["db", "info", s(&both)]).stdout).into_owned();
    assert!(info.contains("labels        both"), "{info}");
    // The box (4 x 6 x 10 cm) is easy to hold: some of its grasps hold in physics, and no
    // more than its non-colliding grasps.
    let row = info
        .lines()
        .find(|l| l.starts_with("box.stl"))
        .expect("a row for the box");
    let n: Vec<usize> = row
        .split_whitespace()
        .skip(1)
        .take(4)
        .map(|x| x.parse().expect("count"))
        .collect();
    assert!(n[3] > 0 && n[3] <= n[0] + n[1], "{row}");

    let out_dir = d.join("exp");
    let o = graspmatch(&[
        "experiment",
        "labels",
        "--db",
        s(&both),
        "--out-dir",
        s(&out_dir),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let md = std::fs::read_to_string(out_dir.join("labels.md")).expect("labels.md");
    assert!(md.contains("| good (energy ≤ 10) |"), "{md}");
    assert!(md.contains("10–20"), "{md}");
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out_dir.join("labels.json")).expect("json"))
            .expect("valid json");
    let c = &json["all"]["confusion"];
    let total: u64 = ["good_held", "good_dropped", "bad_held", "bad_dropped"]
        .iter()
        .map(|k| c[k].as_u64().expect("count"))
        .sum();
    assert_eq!(total, 2 * (12 + 9), "{c}");
    assert!(
        graspmatch_render::RgbImage::read_png(&out_dir.join("labels.png"))
            .expect("png")
            .width()
            > 500
    );

    // A physics-labelled database matches with the physics shares; the ideal experiment
    // on it and on the `both` database with --match-labels physics agree.
    let phys = d.join("physics.gmdb");
    assert!(
        build(&objs, &phys, &["--labels", "physics", "--trials", "2"])
            .status
            .success()
    );
    let info = String::from_utf8_lossy(&graspmatch(&["db", "info", s(&phys)]).stdout).into_owned();
    assert!(info.contains("labels        physics"), "{info}");
    let ideal = |db: &Path, extra: &[&str], dir: &Path| -> serde_json::Value {
        let mut args = vec![
            "experiment",
            "ideal",
            "--db",
            s(db),
            "--protocol",
            "grasp",
            "--out-dir",
            s(dir),
        ];
        args.extend(extra);
        let o = graspmatch(&args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let name = std::fs::read_dir(dir)
            .expect("dir")
            .filter_map(|e| e.ok().map(|e| e.path()))
            .find(|p| p.extension().is_some_and(|x| x == "json"))
            .expect("a json report");
        serde_json::from_slice(&std::fs::read(name).expect("read")).expect("json")
    };
    let a = ideal(&phys, &[], &d.join("ideal-a"));
    let b = ideal(&both, &["--match-labels", "physics"], &d.join("ideal-b"));
    let m = ideal(&both, &[], &d.join("ideal-m"));
    let goods = |v: &serde_json::Value| -> Vec<bool> {
        v[0]["records"]
            .as_array()
            .expect("records")
            .iter()
            .map(|r| r["good"].as_bool().expect("bool"))
            .collect()
    };
    assert_eq!(goods(&a), goods(&b));
    assert_ne!(
        goods(&a),
        goods(&m),
        "physics and metric labels differ somewhere"
    );

    // Asking a metric-only database for physics labels fails, naming the file.
    let metric = d.join("metric.gmdb");
    assert!(build(&objs, &metric, &[]).status.success());
    let o = graspmatch(&[
        "experiment",
        "labels",
        "--db",
        s(&metric),
        "--out-dir",
        s(&out_dir),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(
        err.contains("metric.gmdb") && err.contains("physics"),
        "{err}"
    );
}

#[test]
fn db_size_reports_both_protocols_and_agrees_with_the_ideal_experiment() {
    let objs = objects("dbsize");
    let d = dir("dbsize");
    let db = d.join("db.gmdb");
    let o = build(&objs, &db, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let info = String::from_utf8_lossy(&graspmatch(&["db", "info", s(&db)]).stdout).into_owned();
    let o = graspmatch(&[
        "experiment",
        "ideal",
        "--db",
        s(&db),
        "--protocol",
        "grasp",
        "--mode",
        "exhaustive",
        "--preset",
        "relaxed",
        "--out-dir",
        s(&d.join("ideal")),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let ideal: serde_json::Value = serde_json::from_slice(
        &std::fs::read(
            std::fs::read_dir(d.join("ideal"))
                .expect("dir")
                .filter_map(|e| e.ok().map(|e| e.path()))
                .find(|p| p.extension().is_some_and(|x| x == "json"))
                .expect("a json report"),
        )
        .expect("read"),
    )
    .expect("json");
    let grids = ideal[0]["records"].as_array().expect("records").len();
    assert!(grids > 20, "{info}");
    let o = graspmatch(&[
        "experiment",
        "db-size",
        "--db",
        s(&db),
        "--sizes",
        "20",
        "--queries",
        "100000",
        "--preset",
        "relaxed",
        "--out-dir",
        s(&d.join("size")),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let md = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(
        md.contains("grasp out") && md.contains("object out"),
        "{md}"
    );
    let points: serde_json::Value =
        serde_json::from_slice(&std::fs::read(d.join("size/db-size.json")).expect("read"))
            .expect("json");
    let points = points.as_array().expect("points");
    // Two sizes (20 and the whole database), two protocols, two modes.
    assert_eq!(points.len(), 8, "{md}");
    // At the full size every grasp is a query and the sub-database is the database: the
    // exhaustive leave-one-grasp-out figures are the ideal experiment's, exactly.
    let full = points
        .iter()
        .find(|p| {
            p["db_grids"].as_u64() == Some(grids as u64)
                && p["mode"] == "exhaustive"
                && p["protocol"] == "leave_one_grasp_out"
        })
        .expect("the full-size point");
    let want = ideal[0]["groups"][0]["summary"]["roc_auc"]
        .as_f64()
        .expect("auc");
    let got = full["roc_auc"].as_f64().expect("auc");
    assert!((got - want).abs() < 1e-12, "db-size {got}, ideal {want}");
    // Leaving whole objects out of a two-object database is harder than one grasp.
    let object_out = points
        .iter()
        .find(|p| {
            p["db_grids"].as_u64() == Some(grids as u64)
                && p["mode"] == "exhaustive"
                && p["protocol"] == "leave_one_object_out"
        })
        .expect("object-out point");
    assert_ne!(object_out["roc_auc"], full["roc_auc"]);
}

/// The records of the one JSON report in `dir`.
fn ideal_records(dir: &std::path::Path) -> Vec<serde_json::Value> {
    let path = std::fs::read_dir(dir)
        .expect("dir")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .find(|p| p.extension().is_some_and(|x| x == "json"))
        .expect("a json report");
    let v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(path).expect("read")).expect("json");
    v[0]["records"].as_array().expect("records").clone()
}

#[test]
fn ideal_with_queries_from_another_database() {
    let objs = objects("cross");
    let d = dir("cross");
    let refined = d.join("refined.gmdb");
    let sampled = d.join("sampled.gmdb");
    for (db, extra) in [
        (&refined, &["--refine-steps", "24"][..]),
        (&sampled, &[][..]),
    ] {
        let o = build(&objs, db, extra);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let run =
        |db: &std::path::Path, queries: Option<&std::path::Path>, protocol: &str, out: &str| {
            let mut args = vec![
                "experiment",
                "ideal",
                "--db",
                s(db),
                "--protocol",
                protocol,
                "--preset",
                "relaxed",
                "--out-dir",
            ];
            let out = d.join(out);
            args.push(s(&out));
            if let Some(q) = queries {
                args.extend(["--queries", s(q)]);
            }
            let o = graspmatch(&args);
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
            ideal_records(&out)
        };
    // A database as its own query set, leaving each query's object out: the plain
    // leave-one-object-out experiment, score for score.
    let plain = run(&refined, None, "object", "plain");
    let same = run(&refined, Some(&refined), "object", "same");
    assert_eq!(plain.len(), same.len());
    for (a, b) in plain.iter().zip(&same) {
        assert_eq!(a["score"], b["score"]);
        assert_eq!(a["good"], b["good"]);
    }
    // The sampled grasps judged by the refined database: one record per sampled grasp,
    // the ground truth the sampled database's own.
    let cross = run(&refined, Some(&sampled), "object", "cross");
    let own = run(&sampled, None, "object", "own");
    assert_eq!(cross.len(), own.len());
    assert!(
        cross
            .iter()
            .zip(&own)
            .all(|(a, b)| a["good"] == b["good"] && a["quality"] == b["quality"])
    );
    assert!(
        cross
            .iter()
            .zip(&own)
            .any(|(a, b)| a["score"] != b["score"])
    );
}

#[test]
fn generalisation_experiment_runs_end_to_end_and_refuses_a_known_object() {
    let objects = objects("generalisation");
    let db_dir = dir("generalisation");
    let db = db_dir.join("train.gmdb");
    let o = build(&objects, &db, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // Test objects the database never held: a generated bottle and a box.
    let test = dir("generalisation-test");
    let o = graspmatch(&[
        "objects",
        "generate",
        "--count",
        "2",
        "--first",
        "13",
        "--seed",
        "4",
        "--out",
        s(&test),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out = dir("generalisation-out");
    let run = |objects: &Path| {
        graspmatch(&[
            "experiment",
            "generalisation",
            "--db",
            s(&db),
            "--objects",
            s(objects),
            "--planner",
            "6",
            "--perturbed",
            "2",
            "--random",
            "2",
            "--object-counts",
            "1",
            "--trials",
            "1",
            "--preset",
            "relaxed",
            "--out-dir",
            s(&out),
        ])
    };
    let o = run(&test);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("generalisation.json")).expect("report"))
            .expect("json");
    let trials = report["trials"].as_array().expect("trials");
    assert!(trials.len() >= 4, "{} trials", trials.len());
    // Two databases: one object, then both.
    assert_eq!(report["db_objects"], serde_json::json!([1, 2]));
    for t in trials {
        let held = t["held"].as_f64().expect("held");
        assert!((0.0..=1.0).contains(&held));
        assert_eq!(t["scores"].as_array().map(Vec::len), Some(2));
        // No calibration reads the score at nearby poses: it is not measured.
        assert!(t.get("nearby_matching").is_none(), "{t}");
    }
    let md = std::fs::read_to_string(out.join("generalisation.md")).expect("md");
    assert!(
        md.contains("| cylinder |") || md.contains("| box |"),
        "{md}"
    );
    assert!(out.join("generalisation-reliability.png").exists());
    // The planning benchmark on the same objects: single scenes and one clutter scene,
    // the first grasps executed in physics.
    let o = graspmatch(&[
        "experiment",
        "plan",
        "--db",
        s(&db),
        "--objects",
        s(&test),
        "--clutter",
        "1",
        "--top",
        "2",
        "--candidates",
        "60",
        "--trials",
        "1",
        "--holdable-tries",
        "8",
        "--out-dir",
        s(&out),
        "--save-scenes",
        s(&out.join("scenes")),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("plan.json")).expect("report"))
            .expect("json");
    let scenes = report["scenes"].as_array().expect("scenes");
    assert_eq!(scenes.len(), 3, "two single scenes and one of clutter");
    // Each scene saved: its result as in the report, its true meshes, and a view that
    // `plan` reads back.
    for (k, sc) in scenes.iter().enumerate() {
        let dir = out.join("scenes").join(format!("scene-{k:03}"));
        let saved: serde_json::Value =
            serde_json::from_slice(&std::fs::read(dir.join("result.json")).expect("result"))
                .expect("json");
        assert_eq!(&saved, sc);
        let objects = sc["objects"].as_array().expect("objects").len();
        for o in 0..objects {
            let mesh = Mesh::load(&dir.join(format!("object-{o}.stl")), 1.0).expect("mesh");
            assert!(
                mesh.bounds().0.z > -1e-3,
                "scene {k}: object {o} under the table"
            );
        }
        assert!(!dir.join(format!("object-{objects}.stl")).exists());
    }
    let replay = out.join("scenes").join("scene-000");
    let o = graspmatch(&[
        "plan",
        "--db",
        s(&db),
        "--depth",
        s(&replay.join("depth.png")),
        "--intrinsics",
        s(&replay.join("intrinsics.json")),
        "--camera-pose",
        s(&replay.join("camera_pose.json")),
        "--candidates",
        "60",
        "--write-empty",
        "--out",
        s(&replay.join("grasps.json")),
    ]);
    assert!(
        matches!(o.status.code(), Some(0 | 3)),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(replay.join("grasps.json").exists());
    assert_eq!(scenes[2]["clutter"], serde_json::json!(true));
    for sc in scenes {
        let grasps = sc["grasps"].as_array().expect("grasps");
        assert!(grasps.len() <= 2);
        assert!(grasps.is_empty() == sc["refusal"].is_string(), "{sc}");
        for g in grasps {
            assert!(g["held"].is_boolean() && g["collides"].is_boolean());
        }
        // Whether the object can be held is asked of single objects only, and a grasp of
        // the planner's that held says yes.
        let clutter = sc["clutter"] == serde_json::json!(true);
        assert_eq!(sc["holdable"].is_boolean(), !clutter, "{sc}");
        if grasps.iter().any(|g| g["held"] == serde_json::json!(true)) && !clutter {
            assert_eq!(sc["holdable"], serde_json::json!(true), "{sc}");
        }
    }
    let md = std::fs::read_to_string(out.join("plan.md")).expect("md");
    assert!(
        md.contains("| single objects |") && md.contains("| clutter |") && md.contains("holdable"),
        "{md}"
    );
    assert!(out.join("plan-topk.png").exists());
    // The physics export for the MuJoCo cross-check: bodies and rapier's verdicts.
    let export = out.join("crosscheck.json");
    let o = graspmatch(&[
        "experiment",
        "physics-export",
        "--objects",
        s(&test),
        "--per-object",
        "3",
        "--out",
        s(&export),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let x: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&export).expect("export")).expect("json");
    let bodies = x["objects"].as_array().expect("objects");
    assert!(!bodies.is_empty());
    for ob in bodies {
        let hulls = ob["hulls"].as_array().expect("hulls");
        assert!(
            !hulls.is_empty()
                && hulls
                    .iter()
                    .all(|h| h.as_array().is_some_and(|v| v.len() >= 4))
        );
        assert!(ob["mass_kg"].as_f64().is_some_and(|m| m > 0.0));
    }
    for g in x["grasps"].as_array().expect("grasps") {
        let verdict = g["rapier"].as_str().expect("verdict");
        assert!(
            ["held", "missed", "dropped"].contains(&verdict),
            "{verdict}"
        );
        assert!(
            g["object"]
                .as_u64()
                .is_some_and(|o| (o as usize) < bodies.len())
        );
    }
    assert!(x["trial"]["lift_m"].as_f64().is_some());
    // A mesh the database was built from is not a test object.
    let o = run(&objects.join("box.stl"));
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("box.stl"));
    // Calibration on the training objects (their own grasps left out), then the benchmark
    // reports the calibrated probability beside the other scores.
    let calibrate = |out_db: &Path, extra: &[&str]| {
        let mut args = vec![
            "db",
            "calibrate",
            "--db",
            s(&db),
            "--objects",
            s(&objects),
            "--out",
            s(out_db),
            "--planner",
            "10",
            "--perturbed",
            "4",
            "--random",
            "4",
            "--trials",
            "1",
            "--views",
            "2",
            "--preset",
            "relaxed",
        ];
        args.extend(extra);
        graspmatch(&args)
    };
    let cal = out.join("calibrated.gmdb");
    let o = calibrate(&cal, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // Then each calibration object is planned in new views (two each), its own grasps left
    // out, and the first grasps tried; four are too few for the map of what plan's
    // probability is worth, which says so.
    let said = String::from_utf8_lossy(&o.stdout);
    assert!(
        said.contains("the first grasps of 4 plans of the calibration objects held in")
            && said.contains("no map")
            && said.contains("at least 10"),
        "{said}"
    );
    let o = graspmatch(&["db", "verify", s(&cal)]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // The report of the fit: every grasp with its features beyond the grid, the model
    // reading them; refitted from its physics outcomes it is the same model.
    let rep = out.join("calibration-report");
    let o = calibrate(&out.join("cal-a.gmdb"), &["--report-dir", s(&rep)]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(rep.join("calibration.json")).expect("report"))
            .expect("json");
    // The plans' first grasps it tried to fit the selection map on, one a scene.
    let firsts = report["first_grasps"].as_array().expect("first grasps");
    assert_eq!(firsts.len(), 4, "{firsts:?}");
    assert!(firsts.iter().all(|g| {
        g["score"]
            .as_f64()
            .is_some_and(|p| (0.0..=1.0).contains(&p))
            && g["held"].is_boolean()
    }));
    let features: Vec<&str> = report["model"]["features"]
        .as_array()
        .expect("features")
        .iter()
        .filter_map(|f| f.as_str())
        .collect();
    assert!(
        features.contains(&"lever_arm")
            && features.contains(&"closing_up")
            && features.contains(&"nearby_matching"),
        "{features:?}"
    );
    // Its screen (what the planner ranks by) is the same fit without the nearby score and
    // the width under the pads; it reads the contacts' alignment.
    let screen: Vec<&str> = report["model"]["screen"]["features"]
        .as_array()
        .expect("screen features")
        .iter()
        .filter_map(|f| f.as_str())
        .collect();
    let not_screened = ["nearby_matching", "observed_width"];
    assert_eq!(screen.len() + 2, features.len(), "{screen:?}");
    assert!(
        not_screened
            .iter()
            .all(|f| features.contains(f) && !screen.contains(f))
            && screen.contains(&"contact_alignment"),
        "{screen:?}"
    );
    let trials = report["trials"].as_array().expect("trials");
    let nearby: Vec<(f64, f64)> = trials
        .iter()
        .map(|t| {
            let n = t["nearby_matching"].as_f64().expect("nearby");
            let m = t["scores"][0]["matching"].as_f64().expect("matching");
            (n, m)
        })
        .collect();
    assert!(nearby.iter().all(|&(n, _)| (0.0..=1.0).contains(&n)));
    assert!(
        nearby.iter().any(|&(n, m)| (n - m).abs() > 1e-6),
        "{nearby:?}"
    );
    let levers: Vec<f64> = trials
        .iter()
        .map(|t| t["holding"]["lever_arm_m"].as_f64().expect("lever"))
        .collect();
    assert!(
        levers.iter().all(|&l| (0.0..0.5).contains(&l)),
        "{levers:?}"
    );
    assert!(levers.iter().any(|&l| l > 0.005), "{levers:?}");
    // The pads' features are read for the planner's candidates, in [0, 1], and vary.
    for key in ["contact_alignment", "observed_width"] {
        let v: Vec<f64> = trials
            .iter()
            .map(|t| t["holding"][key].as_f64().expect(key))
            .collect();
        assert!(v.iter().all(|x| (0.0..=1.0).contains(x)), "{key}: {v:?}");
        assert!(v.iter().any(|&x| x > 0.2), "{key}: {v:?}");
    }
    let o = calibrate(
        &out.join("cal-b.gmdb"),
        &["--truth-from", s(&rep.join("calibration.json"))],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let model = |p: &Path| {
        let o = graspmatch(&["db", "info", s(p)]);
        String::from_utf8_lossy(&o.stdout)
            .lines()
            .find(|l| l.starts_with("calibration"))
            .map(str::to_owned)
    };
    assert!(model(&out.join("cal-a.gmdb")).is_some());
    assert_eq!(
        model(&out.join("cal-a.gmdb")),
        model(&out.join("cal-b.gmdb"))
    );
    assert_eq!(model(&out.join("cal-a.gmdb")), model(&cal));
    let o = graspmatch(&[
        "experiment",
        "generalisation",
        "--db",
        s(&cal),
        "--objects",
        s(&test),
        "--planner",
        "6",
        "--perturbed",
        "2",
        "--random",
        "2",
        "--object-counts",
        "1",
        "--trials",
        "1",
        "--preset",
        "relaxed",
        "--out-dir",
        s(&out),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let md = std::fs::read_to_string(out.join("generalisation.md")).expect("md");
    assert!(md.contains("calibrated AUC"), "{md}");
    // The physics outcomes of that run reused: the same truth, no trial run again.
    let first: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("generalisation.json")).expect("report"))
            .expect("json");
    // Its calibration reads the score at nearby poses: every grasp has it.
    for t in first["trials"].as_array().expect("trials") {
        let n = t["nearby_matching"].as_f64().expect("nearby");
        assert!((0.0..=1.0).contains(&n), "{t}");
    }
    let again = dir("generalisation-again");
    let o = graspmatch(&[
        "experiment",
        "generalisation",
        "--db",
        s(&cal),
        "--objects",
        s(&test),
        "--planner",
        "6",
        "--perturbed",
        "2",
        "--random",
        "2",
        "--object-counts",
        "1",
        "--preset",
        "relaxed",
        "--truth-from",
        s(&out.join("generalisation.json")),
        "--out-dir",
        s(&again),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let second: serde_json::Value =
        serde_json::from_slice(&std::fs::read(again.join("generalisation.json")).expect("report"))
            .expect("json");
    assert_eq!(first["trials"], second["trials"]);
    // Tuning before the fit: the database records the parameters chosen, and the chosen
    // setting's AUC as the tuning scored it (from the largest pool) is what matching with
    // those parameters gives.
    let tuned = out.join("tuned.gmdb");
    let report = dir("generalisation-tune");
    let o = graspmatch(&[
        "db",
        "calibrate",
        "--db",
        s(&db),
        "--objects",
        s(&objects),
        "--out",
        s(&tuned),
        "--planner",
        "10",
        "--perturbed",
        "4",
        "--random",
        "4",
        "--trials",
        "1",
        "--views",
        "2",
        "--preset",
        "relaxed",
        "--tune",
        "--tune-report",
        s(&report),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let t: serde_json::Value =
        serde_json::from_slice(&std::fs::read(report.join("tuning.json")).expect("tuning"))
            .expect("json");
    let (a, b) = (
        t["chosen_auc_all"].as_f64().expect("tuning's AUC"),
        t["matched_auc_all"].as_f64().expect("matching's AUC"),
    );
    assert!((a - b).abs() < 1e-9, "tuning {a} against matching {b}");
    assert!(
        t["tuning"]["tried"]
            .as_array()
            .is_some_and(|v| v.len() > 100)
    );
    let o = graspmatch(&["db", "info", s(&tuned)]);
    let info = String::from_utf8_lossy(&o.stdout);
    assert!(
        info.contains("calibration   fitted on") && info.contains("matching      "),
        "{info}"
    );
    if t["tuning"]["adopted"] == serde_json::json!(true) {
        assert!(info.contains("(tuned: "), "{info}");
    }
    // A test object is not a training object.
    let o = graspmatch(&[
        "db",
        "calibrate",
        "--db",
        s(&db),
        "--objects",
        s(&test),
        "--out",
        s(&cal),
    ]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn the_default_database_is_built_once_calibrated_and_used_without_db() {
    let cache = dir("default-cache");
    // Metric labels, a third of the grasps, one calibration view and one physics trial a
    // calibration grasp keep the test short; the default is physics labels, the builder's
    // grasps, two views and three trials.
    let dataset = cache.join("small.toml");
    std::fs::create_dir_all(&cache).expect("cache");
    std::fs::write(
        &dataset,
        "good_per_object = 20\nbad_per_object = 27\ncolliding_per_object = 4\nmax_candidates = 1500\n",
    )
    .expect("dataset");
    let run_default_with = |extra: &[&str]| {
        let mut args = vec![
            "db",
            "default",
            "--objects",
            "13",
            "--labels",
            "metric",
            "--trials",
            "1",
            "--views",
            "1",
            "--dataset",
            s(&dataset),
            "--cache",
            s(&cache),
        ];
        args.extend(extra);
        graspmatch(&args)
    };
    let run_default = || run_default_with(&[]);
    let o = run_default();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let names: Vec<String> = std::fs::read_dir(&cache)
        .expect("cache")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".gmdb"))
        .collect();
    // The file's name says it is not the default database: another dataset, one view.
    assert_eq!(names.len(), 1, "{names:?}");
    let name = &names[0];
    assert!(
        name.starts_with("default-pr2-metric-t1-d") && name.ends_with("-v1-13.gmdb"),
        "{name}"
    );
    let path = cache.join(name);
    assert!(path.exists());
    // The second time it is found, not built; standard output is the path alone (for
    // `--db "$(graspmatch db default)"`), what it found goes to standard error.
    let o = run_default();
    assert_eq!(
        String::from_utf8_lossy(&o.stdout).trim_end(),
        path.display().to_string()
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("cached") && !err.contains("earlier version"),
        "{err}"
    );
    let model_line = |p: &Path| {
        let o = graspmatch(&["db", "info", s(p)]);
        String::from_utf8_lossy(&o.stdout)
            .lines()
            .find(|l| l.starts_with("calibration"))
            .map(str::to_owned)
            .unwrap_or_default()
    };
    let fitted = model_line(&path);
    assert!(
        fitted.contains("lever_arm")
            && fitted.contains("nearby_matching")
            && fitted.contains("contact_alignment")
            && fitted.contains("observed_width"),
        "{fitted}"
    );
    // The screen `plan` ranks by reads the contacts' alignment, neither the nearby score
    // nor the width under the pads.
    let o = graspmatch(&["db", "info", s(&path)]);
    let info = String::from_utf8_lossy(&o.stdout);
    let screen = info
        .lines()
        .find(|l| l.trim_start().starts_with("plan ranks"))
        .unwrap_or_default();
    assert!(
        screen.contains("lever_arm")
            && !screen.contains("nearby_matching")
            && screen.contains("contact_alignment")
            && !screen.contains("observed_width"),
        "{info}"
    );
    // One cached by an earlier version (its model reads the scores alone) is used, with a
    // hint that --recalibrate fits the current model; --recalibrate does, keeping the grids.
    let current = std::fs::read(&path).expect("read");
    let db = graspmatch_db::Database::open(&path).expect("open");
    let mut build = db.metadata().build.clone();
    build["calibration"] = serde_json::json!({
        "features": ["matching", "baseline", "known_fraction"],
        "weights": [5.0, 2.0, 1.0], "bias": -4.0, "fitted_on": 100
    });
    let older = cache.join("older.tmp");
    graspmatch_db::copy_with_build(&db, build, &older).expect("copy");
    drop(db);
    std::fs::rename(&older, &path).expect("rename");
    let o = run_default();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("--recalibrate") && err.contains("earlier version"),
        "{err}"
    );
    assert!(!model_line(&path).contains("nearby_matching"));
    let o = run_default_with(&["--recalibrate"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        model_line(&path),
        fitted,
        "the same objects, scenes and trials"
    );
    let o = run_default();
    assert!(
        !String::from_utf8_lossy(&o.stderr).contains("earlier version"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(std::fs::read_dir(&cache).expect("cache").all(|e| {
        !e.expect("entry")
            .file_name()
            .to_string_lossy()
            .starts_with(".recalibrated")
    }));
    std::fs::write(&path, current).expect("restore");
    // A scene of a generated object it never held, and two grasps.
    let scan = dir("default-scan");
    let objs = dir("default-objs");
    let o = graspmatch(&[
        "objects",
        "generate",
        "--count",
        "1",
        "--first",
        "1",
        "--seed",
        "9",
        "--out",
        s(&objs),
    ]);
    assert!(o.status.success());
    let o = graspmatch(&[
        "scan",
        "--objects",
        s(&objs.join("gen_00001_cylinder.stl")),
        "--out-dir",
        s(&scan),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let grasps = scan.join("grasps.json");
    std::fs::write(
        &grasps,
        r#"{"frame": "world", "grasps": [
  {"id": "top", "position": [0.0, 0.0, 0.03], "orientation": [0.0, 0.70710678, 0.0, 0.70710678]},
  {"id": "air", "position": [0.3, 0.3, 0.3], "orientation": [0, 0, 0, 1]}]}"#,
    )
    .expect("write");
    let evaluate = |extra: &[&str]| {
        let mut args = vec!["evaluate", "--grasps", s(&grasps), "--cloud"];
        let cloud = scan.join("cloud.pcd");
        args.push(s(&cloud));
        args.extend(extra);
        let o = Command::new(env!("CARGO_BIN_EXE_graspmatch"))
            .args(&args)
            .env("GRASPMATCH_CACHE", cache.as_os_str())
            .output()
            .expect("runs");
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("json");
        v["scores"].as_array().expect("scores").clone()
    };
    let calibrated = evaluate(&[]);
    let hybrid = evaluate(&["--score", "hybrid"]);
    for (c, h) in calibrated.iter().zip(&hybrid) {
        let p = c["score"].as_f64().expect("score");
        assert!(p > 0.0 && p < 1.0, "{c}");
        assert_eq!(c["baseline"], h["baseline"]);
        // The calibration reads the score at the grasp's nearby poses; the hybrid does not.
        let n = c["nearby_matching"].as_f64().expect("nearby score");
        assert!((0.0..=1.0).contains(&n), "{c}");
        assert!(h.get("nearby_matching").is_none(), "{h}");
    }
    assert_ne!(calibrated[0]["score"], hybrid[0]["score"]);
    // Without a cache there is nothing to fall back on: one line saying how to get one.
    let empty = dir("empty-cache");
    let o = Command::new(env!("CARGO_BIN_EXE_graspmatch"))
        .args([
            "evaluate",
            "--grasps",
            s(&grasps),
            "--cloud",
            s(&scan.join("cloud.pcd")),
        ])
        .env("GRASPMATCH_CACHE", empty.as_os_str())
        .output()
        .expect("runs");
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("graspmatch db default"));
}

#[test]
fn the_benchmark_matches_with_the_labels_asked_for() {
    let objects = objects("labels-bench");
    let db_dir = dir("labels-bench");
    let db = db_dir.join("both.gmdb");
    let o = build(&objects, &db, &["--labels", "both", "--trials", "1"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let test = dir("labels-bench-test");
    let o = graspmatch(&[
        "objects",
        "generate",
        "--count",
        "1",
        "--first",
        "13",
        "--seed",
        "5",
        "--out",
        s(&test),
    ]);
    assert!(o.status.success());
    let matching = |labels: &str| -> Vec<f64> {
        let out = dir(&format!("labels-bench-{labels}"));
        let o = graspmatch(&[
            "experiment",
            "generalisation",
            "--db",
            s(&db),
            "--objects",
            s(&test),
            "--planner",
            "12",
            "--perturbed",
            "4",
            "--random",
            "0",
            "--object-counts",
            "0",
            "--trials",
            "1",
            "--preset",
            "relaxed",
            "--match-labels",
            labels,
            "--out-dir",
            s(&out),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let v: serde_json::Value = serde_json::from_slice(
            &std::fs::read(out.join("generalisation.json")).expect("report"),
        )
        .expect("json");
        v["trials"]
            .as_array()
            .expect("trials")
            .iter()
            .map(|t| t["scores"][0]["matching"].as_f64().expect("score"))
            .collect()
    };
    let (metric, physics) = (matching("metric"), matching("physics"));
    assert_eq!(metric.len(), physics.len());
    assert!(!metric.is_empty());
    assert_ne!(metric, physics, "the physics labels changed no score");
}

#[test]
fn out_never_replaces_an_input() {
    let objects = objects("out-is-input");
    let mesh = objects.join("box.stl");
    let before = std::fs::read(&mesh).expect("mesh");
    let o = graspmatch(&["build-db", "--objects", s(&objects), "--out", s(&mesh)]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--out is an input"));
    assert_eq!(std::fs::read(&mesh).expect("mesh"), before);
    let db_dir = dir("out-is-input");
    let db = db_dir.join("a.gmdb");
    let o = build(&objects, &db, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = graspmatch(&["db", "merge", s(&db), "--out", s(&db)]);
    assert_eq!(o.status.code(), Some(2));
    let o = graspmatch(&["db", "verify", s(&db)]);
    assert!(o.status.success());
}

/// A build split with `--shard K/N` and merged in order is the whole build, byte for byte,
/// physics labels included; a shard that names no file or a malformed one is refused.
#[test]
fn shards_merge_into_the_whole_build() {
    let objs = objects("shards");
    let d = dir("shards");
    let whole = d.join("whole.gmdb");
    let physics = ["--labels", "both", "--trials", "2"];
    let o = build(&objs, &whole, &physics);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mut parts = Vec::new();
    for k in 1..=2 {
        let part = d.join(format!("part{k}.gmdb"));
        let shard = format!("{k}/2");
        let mut extra = physics.to_vec();
        extra.extend(["--shard", &shard]);
        let o = build(&objs, &part, &extra);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        parts.push(part);
    }
    // Each shard holds one of the two objects.
    for p in &parts {
        let info = String::from_utf8_lossy(&graspmatch(&["db", "info", s(p)]).stdout).into_owned();
        assert_eq!(info.matches(".stl").count(), 1, "{info}");
    }
    let merged = d.join("merged.gmdb");
    let o = graspmatch(&[
        "db",
        "merge",
        s(&parts[0]),
        s(&parts[1]),
        "--out",
        s(&merged),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        std::fs::read(&whole).expect("read") == std::fs::read(&merged).expect("read"),
        "the merged shards differ from the whole build"
    );
    // Out of order, it is an ordinary merge: not the whole build's file.
    let swapped = d.join("swapped.gmdb");
    let o = graspmatch(&[
        "db",
        "merge",
        s(&parts[1]),
        s(&parts[0]),
        "--out",
        s(&swapped),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(std::fs::read(&whole).expect("read") != std::fs::read(&swapped).expect("read"));
    for (bad, why) in [
        ("3/2", "K/N"),
        ("0/2", "K/N"),
        ("x", "K/N"),
        ("1/3", "none"),
    ] {
        let out = d.join("bad.gmdb");
        let o = build(&objs, &out, &["--shard", bad]);
        assert_eq!(o.status.code(), Some(2), "--shard {bad}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(why), "--shard {bad}: {err}");
        assert!(!out.exists());
    }
}
