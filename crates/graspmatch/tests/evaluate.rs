//! `scan`, `evaluate` and `grid` end to end on generated meshes.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use glam::Vec3;
use graspmatch_geometry::Mesh;

fn graspmatch(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_graspmatch"))
        .args(args)
        .output()
        .expect("the binary runs")
}

fn s(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

mod common;
use common::Scratch;

fn dir(name: &str) -> Scratch {
    Scratch::new(&format!("graspmatch-eval-{name}"))
}

fn ok(o: &Output) -> String {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// A database of a box and a can, and a simulated scan of the box alone on the table, in a
/// scratch folder that lasts as long as the first of the three is kept.
fn setup(name: &str) -> (Scratch, PathBuf, PathBuf) {
    let d = dir(name);
    let objs = d.join("objects");
    std::fs::create_dir_all(&objs).expect("dir");
    Mesh::cuboid(Vec3::new(0.02, 0.03, 0.05))
        .write_stl(&objs.join("box.stl"))
        .expect("write");
    Mesh::cylinder(0.025, 0.1, 32)
        .write_stl(&objs.join("can.stl"))
        .expect("write");
    let db = d.join("db.gmdb");
    ok(&graspmatch(&[
        "build-db",
        "--objects",
        s(&objs),
        "--out",
        s(&db),
        "--good",
        "20",
        "--bad",
        "18",
        "--colliding",
        "4",
        "--max-candidates",
        "800",
    ]));
    let scan = d.join("scan");
    ok(&graspmatch(&[
        "scan",
        "--objects",
        s(&objs.join("box.stl")),
        "--noise",
        "none",
        "--out-dir",
        s(&scan),
    ]));
    (d, db, scan)
}

fn grasps_file(d: &Path, body: &str) -> PathBuf {
    let p = d.join(format!("grasps-{}.json", body.len()));
    std::fs::write(&p, body).expect("write");
    p
}

const GRASPS: &str = r#"{"frame": "world", "grasps": [
  {"id": "top", "position": [0.0, 0.0, 0.03], "orientation": [0.0, 0.70710678, 0.0, 0.70710678]},
  {"id": "below-table", "position": [0.0, 0.0, -0.4], "orientation": [0, 0, 0, 1]},
  {"id": "air", "position": [0.3, 0.3, 0.3], "orientation": [0, 0, 0, 1]}
]}"#;

#[test]
fn evaluate_scores_every_grasp_in_order_from_depth_or_cloud() {
    let (_scratch, db, scan) = setup("main");
    let g = grasps_file(&scan, GRASPS);
    let depth = [
        "--depth",
        s(&scan.join("depth.png")),
        "--intrinsics",
        s(&scan.join("intrinsics.json")),
        "--camera-pose",
        s(&scan.join("camera_pose.json")),
    ]
    .map(String::from);
    let mut args: Vec<String> = ["evaluate", "--db", s(&db), "--grasps", s(&g)]
        .map(String::from)
        .to_vec();
    args.extend(depth.iter().cloned());
    // The default score is the hybrid; the matching score alone first.
    args.extend(["--score", "matching"].map(String::from));
    let a: Vec<&str> = args.iter().map(String::as_str).collect();
    let out = ok(&graspmatch(&a));
    let v: serde_json::Value = serde_json::from_str(&out).expect("scores JSON");
    let scores = v["scores"].as_array().expect("scores");
    let ids: Vec<&str> = scores
        .iter()
        .map(|x| x["id"].as_str().expect("id"))
        .collect();
    assert_eq!(ids, ["top", "below-table", "air"]);
    for x in scores {
        let sc = x["score"].as_f64().expect("score");
        assert!((0.0..=1.0).contains(&sc));
        assert!(x["known_fraction"].as_f64().is_some() && x["neighbours"].as_u64().is_some());
    }
    assert_eq!(scores[1]["status"], "all_unknown");
    assert_eq!(scores[1]["score"], 0.5);
    assert!(
        scores[0]["known_fraction"].as_f64().expect("f") > 0.2,
        "{}",
        scores[0]
    );
    // The same answer twice, and to a file.
    let outf = scan.join("scores.json");
    let mut b = a.clone();
    b.extend(["--out", s(&outf)]);
    ok(&graspmatch(&b));
    let again: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&outf).expect("read")).expect("json");
    assert_eq!(again, v);
    // The cloud written by the scan (its VIEWPOINT is the camera) gives a result too.
    let o = graspmatch(&[
        "evaluate",
        "--db",
        s(&db),
        "--grasps",
        s(&g),
        "--cloud",
        s(&scan.join("cloud.pcd")),
    ]);
    let c: serde_json::Value = serde_json::from_str(&ok(&o)).expect("json");
    assert_eq!(c["scores"][1]["status"], "all_unknown");
    let kf = |x: &serde_json::Value| x["scores"][0]["known_fraction"].as_f64().expect("f");
    assert!(
        (kf(&c) - kf(&v)).abs() < 0.1,
        "cloud {} vs depth {}",
        kf(&c),
        kf(&v)
    );
    // Exhaustive mode runs too.
    let mut e = a.clone();
    e.extend(["--mode", "exhaustive"]);
    let ex: serde_json::Value = serde_json::from_str(&ok(&graspmatch(&e))).expect("json");
    assert_eq!(ex["scores"][0]["status"], "matched");
    // Every score comes with the baseline's; by default (and with --score hybrid) the
    // score written is their mean.
    let h: Vec<&str> = a[..a.len() - 2].to_vec();
    let hy: serde_json::Value = serde_json::from_str(&ok(&graspmatch(&h))).expect("json");
    let mut explicit = h.clone();
    explicit.extend(["--score", "hybrid", "--preset", "relaxed-symmetric"]);
    let ex_hy: serde_json::Value = serde_json::from_str(&ok(&graspmatch(&explicit))).expect("json");
    assert_eq!(
        ex_hy, hy,
        "the defaults are relaxed-symmetric and the hybrid score"
    );
    for (m, x) in v["scores"]
        .as_array()
        .expect("scores")
        .iter()
        .zip(hy["scores"].as_array().expect("scores"))
    {
        let base = m["baseline"].as_f64().expect("a baseline score");
        assert!((0.0..=1.0).contains(&base));
        assert_eq!(x["baseline"].as_f64(), Some(base));
        let want = 0.5 * (m["score"].as_f64().expect("score") + base);
        assert!(
            (x["score"].as_f64().expect("score") - want).abs() < 1e-9,
            "{x}"
        );
    }
    // The grasp under the table sees nothing: the baseline, like matching, says 0.5.
    assert_eq!(v["scores"][1]["baseline"].as_f64(), Some(0.5));
    // With the collision veto, a grasp whose palm sits 4 mm into the box's seen top face
    // (the box lies 4 cm high) scores 0 as `collides`; the others are unchanged in kind.
    let into = grasps_file(
        &scan,
        r#"{"frame": "world", "grasps": [
  {"id": "into-top", "position": [0.0, 0.0, 0.015], "orientation": [0.0, 0.70710678, 0.0, 0.70710678]},
  {"id": "below-table", "position": [0.0, 0.0, -0.4], "orientation": [0, 0, 0, 1]},
  {"id": "air", "position": [0.3, 0.3, 0.3], "orientation": [0, 0, 0, 1]}
]}"#,
    );
    let mut vargs: Vec<String> = ["evaluate", "--db", s(&db), "--grasps", s(&into)]
        .map(String::from)
        .to_vec();
    vargs.extend(depth.iter().cloned());
    vargs.extend(["--preset", "relaxed-symmetric-sharp"].map(String::from));
    let va: Vec<&str> = vargs.iter().map(String::as_str).collect();
    let vetoed: serde_json::Value = serde_json::from_str(&ok(&graspmatch(&va))).expect("json");
    assert_eq!(vetoed["scores"][0]["status"], "collides", "{vetoed}");
    assert_eq!(vetoed["scores"][0]["score"], 0.0);
    assert_eq!(vetoed["scores"][1]["status"], "all_unknown");
    assert_ne!(vetoed["scores"][2]["status"], "collides");
    // The paper's matching does not veto it.
    let mut plain_args: Vec<&str> = va[..va.len() - 2].to_vec();
    plain_args.extend(["--preset", "zhang2011"]);
    let plain: serde_json::Value =
        serde_json::from_str(&ok(&graspmatch(&plain_args))).expect("json");
    assert_ne!(plain["scores"][0]["status"], "collides");
}

#[test]
fn grid_writes_a_ply_and_a_png() {
    let (_scratch, _, scan) = setup("grid");
    let g = grasps_file(&scan, GRASPS);
    let ply = scan.join("top.ply");
    let png = scan.join("top.png");
    let out = ok(&graspmatch(&[
        "grid",
        "--grasps",
        s(&g),
        "--id",
        "top",
        "--out-ply",
        s(&ply),
        "--out-png",
        s(&png),
        "--cloud",
        s(&scan.join("cloud.pcd")),
    ]));
    assert!(out.contains("occupied"), "{out}");
    let text = std::fs::read_to_string(&ply).expect("ply");
    assert!(text.contains("element vertex 64000"));
    assert!(graspmatch_render::RgbImage::read_png(&png).is_ok());
    let o = graspmatch(&[
        "grid",
        "--grasps",
        s(&g),
        "--id",
        "nope",
        "--out-png",
        s(&png),
        "--cloud",
        s(&scan.join("cloud.pcd")),
    ]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn bad_evaluate_inputs_exit_2_with_one_line() {
    let (_scratch, db, scan) = setup("bad");
    let cloud = scan.join("cloud.pcd");
    let good = grasps_file(&scan, GRASPS);
    let cases: Vec<(String, &str)> = vec![
        (r#"{"grasps": [{"id": "a", "position": [0,0,0], "orientation": [0,0,0,1]}, {"id": "a", "position": [0,0,0], "orientation": [0,0,0,1]}]}"#.into(), "more than once"),
        (r#"{"grasps": [{"id": "z", "position": [0,0,0], "orientation": [0,0,0,0]}]}"#.into(), "unit quaternion"),
        (r#"{"grasps": [{"id": "n", "position": [0,0], "orientation": [0,0,0,1]}]}"#.into(), "grasps file"),
        (r#"{"grasps": []}"#.into(), "no grasp"),
        ("not json".into(), "grasps file"),
    ];
    for (body, needle) in cases {
        let g = scan.join(format!("bad-{}.json", body.len()));
        std::fs::write(&g, &body).expect("write");
        let o = graspmatch(&[
            "evaluate",
            "--db",
            s(&db),
            "--grasps",
            s(&g),
            "--cloud",
            s(&cloud),
        ]);
        assert_eq!(o.status.code(), Some(2), "{body}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(needle) && err.contains(s(&g)), "{body}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    }
    // Another gripper or grid than the database's.
    let o = graspmatch(&[
        "evaluate",
        "--db",
        s(&db),
        "--grasps",
        s(&good),
        "--cloud",
        s(&cloud),
        "--gripper",
        "franka",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("franka"));
    let o = graspmatch(&[
        "evaluate",
        "--db",
        s(&db),
        "--grasps",
        s(&good),
        "--cloud",
        s(&cloud),
        "--preset",
        "zhang2011-20cm",
    ]);
    assert_eq!(o.status.code(), Some(2));
    // Depth flags without their partners, no sensor input, a cloud without a viewpoint.
    let o = graspmatch(&[
        "evaluate",
        "--db",
        s(&db),
        "--grasps",
        s(&good),
        "--depth",
        s(&scan.join("depth.png")),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let o = graspmatch(&["evaluate", "--db", s(&db), "--grasps", s(&good)]);
    assert_eq!(o.status.code(), Some(2));
    let ply = scan.join("noview.ply");
    std::fs::write(&ply, "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 0.1\n").expect("write");
    let o = graspmatch(&[
        "evaluate",
        "--db",
        s(&db),
        "--grasps",
        s(&good),
        "--cloud",
        s(&ply),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--viewpoint"));
    let o = graspmatch(&[
        "evaluate",
        "--db",
        s(&db),
        "--grasps",
        s(&good),
        "--cloud",
        s(&ply),
        "--viewpoint",
        "1,0,0.5",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // A cloud in millimetres is refused saying so, and read with --cloud-scale.
    let mm = scan.join("millimetres.ply");
    std::fs::write(&mm, "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 100\n50 0 100\n0 80 120\n").expect("write");
    let run = |extra: &[&str]| {
        let mut args = vec![
            "evaluate",
            "--db",
            s(&db),
            "--grasps",
            s(&good),
            "--cloud",
            s(&mm),
        ];
        args.extend(extra);
        graspmatch(&args)
    };
    let o = run(&["--viewpoint", "1000,0,500"]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("millimetres") && err.contains("--cloud-scale 0.001") && err.contains(s(&mm)),
        "{err}"
    );
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    let o = run(&["--viewpoint", "1000,0,500", "--cloud-scale", "0.001"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = run(&["--viewpoint", "1000,0,500", "--cloud-scale", "0"]);
    assert_eq!(o.status.code(), Some(2));
    // Nothing written on failure.
    let out = scan.join("never.json");
    let o = graspmatch(&[
        "evaluate",
        "--db",
        s(&db),
        "--grasps",
        s(&good),
        "--cloud",
        s(&ply),
        "--out",
        s(&out),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(!out.exists());
}

#[test]
fn demo_runs_on_a_fresh_checkout_and_writes_its_report() {
    let d = dir("demo");
    let out = d.join("graspmatch-demo");
    // Every step of the demo, on fewer grasps, trials, views and new objects (the full run
    // is the README's first command).
    let o = graspmatch(&["demo", "--quick", "--out-dir", s(&out)]);
    let text = ok(&o);
    assert!(
        text.contains("ideal grids, leave one grasp out") && text.contains("single-view"),
        "{text}"
    );
    assert!(
        text.contains("quality metric against physics trials") && text.contains("| good (energy"),
        "{text}"
    );
    for f in [
        "summary.md",
        "summary.json",
        "ideal-grasp-out.png",
        "ideal-object-out.svg",
        "single-view.png",
        "demo.gmdb",
        "labels.md",
        "labels.png",
    ] {
        assert!(out.join(f).exists(), "{f} missing");
    }
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).expect("read"))
            .expect("json");
    let reports = report.as_array().expect("array");
    assert_eq!(reports.len(), 6);
    for r in reports {
        let n = r["records"].as_array().expect("records").len();
        assert!(n > 20, "{}: {n} records", r["experiment"]);
        assert!(r["groups"][0]["summary"]["roc_auc"].as_f64().is_some());
    }
}

#[test]
fn plan_returns_grasps_that_evaluate_scores_the_same() {
    let (_scratch, db, scan) = setup("plan");
    let depth = s(&scan.join("depth.png")).to_string();
    let intr = s(&scan.join("intrinsics.json")).to_string();
    let cam = s(&scan.join("camera_pose.json")).to_string();
    let out = scan.join("planned.json");
    let png = scan.join("explain.png");
    let o = graspmatch(&[
        "plan",
        "--db",
        s(&db),
        "--preset",
        "relaxed",
        "--top",
        "5",
        "--candidates",
        "120",
        "--depth",
        &depth,
        "--intrinsics",
        &intr,
        "--camera-pose",
        &cam,
        "--out",
        s(&out),
        "--explain",
        "p0",
        "--explain-png",
        s(&png),
    ]);
    ok(&o);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("grasp p0") && err.contains("entry"), "{err}");
    assert!(graspmatch_render::RgbImage::read_png(&png).is_ok());
    let planned: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out).expect("read")).expect("json");
    let grasps = planned["grasps"].as_array().expect("grasps");
    assert!(!grasps.is_empty() && grasps.len() <= 5);
    let scores: Vec<f64> = grasps
        .iter()
        .map(|g| g["score"].as_f64().expect("score"))
        .collect();
    assert!(scores.windows(2).all(|w| w[0] >= w[1]), "{scores:?}");
    // The plan's output is a grasps file: evaluate gives the same scores for the same data.
    let o = graspmatch(&[
        "evaluate",
        "--db",
        s(&db),
        "--preset",
        "relaxed",
        "--grasps",
        s(&out),
        "--depth",
        &depth,
        "--intrinsics",
        &intr,
        "--camera-pose",
        &cam,
    ]);
    let ev: serde_json::Value = serde_json::from_str(&ok(&o)).expect("json");
    for (g, e) in grasps.iter().zip(ev["scores"].as_array().expect("scores")) {
        assert_eq!(g["id"], e["id"]);
        assert!(
            (g["score"].as_f64().expect("s") - e["score"].as_f64().expect("s")).abs() < 1e-9,
            "{g} vs {e}"
        );
    }
    // Ranked by the hybrid score (and with the symmetric preset): evaluate with the same
    // score and parameters gives the same numbers again.
    let hybrid_out = scan.join("planned-hybrid.json");
    let common = [
        "--db",
        s(&db),
        "--preset",
        "relaxed-symmetric",
        "--score",
        "hybrid",
        "--depth",
        &depth,
        "--intrinsics",
        &intr,
        "--camera-pose",
        &cam,
    ];
    let mut args = vec![
        "plan",
        "--top",
        "5",
        "--candidates",
        "120",
        "--out",
        s(&hybrid_out),
    ];
    args.extend(common);
    ok(&graspmatch(&args));
    let planned: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&hybrid_out).expect("read")).expect("json");
    let grasps = planned["grasps"].as_array().expect("grasps");
    assert!(!grasps.is_empty());
    let mut args = vec!["evaluate", "--grasps", s(&hybrid_out)];
    args.extend(common);
    let ev: serde_json::Value = serde_json::from_str(&ok(&graspmatch(&args))).expect("json");
    let ev = ev["scores"].as_array().expect("scores");
    let mut last = f64::INFINITY;
    for (g, e) in grasps.iter().zip(ev) {
        let score = g["score"].as_f64().expect("s");
        assert!(score <= last, "not sorted");
        last = score;
        assert!(
            (score - e["score"].as_f64().expect("s")).abs() < 1e-9,
            "{g} vs {e}"
        );
        // The hybrid is the mean of the two scores evaluate reports.
        let b = e["baseline"].as_f64().expect("baseline");
        assert!(score >= 0.5 * b - 1e-12 && score <= 0.5 * b + 0.5 + 1e-12);
    }
    // A region with nothing in it.
    let o = graspmatch(&[
        "plan",
        "--db",
        s(&db),
        "--region",
        "5,5,5,6,6,6",
        "--depth",
        &depth,
        "--intrinsics",
        &intr,
        "--camera-pose",
        &cam,
    ]);
    assert_eq!(o.status.code(), Some(2));
    // A 12 cm ball: no grasp. Exit status 3, the reason per object, and an empty grasps
    // file only when asked for.
    let ball_dir = scan.join("ball");
    std::fs::create_dir_all(&ball_dir).expect("dir");
    let ball = ball_dir.join("ball.stl");
    Mesh::sphere(0.06, 3).write_stl(&ball).expect("write");
    ok(&graspmatch(&[
        "scan",
        "--objects",
        s(&ball),
        "--out-dir",
        s(&ball_dir),
    ]));
    let cloud = s(&ball_dir.join("cloud.pcd")).to_string();
    let none = ball_dir.join("none.json");
    let run = |extra: &[&str]| {
        let mut args = vec!["plan", "--db", s(&db), "--cloud", &cloud, "--out", s(&none)];
        args.extend(extra);
        graspmatch(&args)
    };
    let o = run(&[]);
    assert_eq!(o.status.code(), Some(3));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("object 0") && err.contains("too wide"),
        "{err}"
    );
    assert!(!none.exists());
    let o = run(&["--write-empty"]);
    assert_eq!(o.status.code(), Some(3));
    let empty: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&none).expect("read")).expect("json");
    assert_eq!(empty["grasps"], serde_json::json!([]));
}
