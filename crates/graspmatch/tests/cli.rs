//! The binary end to end: exit statuses, one-line errors, JSON figures.

use std::process::{Command, Output};

fn graspmatch(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_graspmatch"))
        .args(args)
        .output()
        .expect("the binary runs")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn temp_file(name: &str, contents: &str) -> std::path::PathBuf {
    // Under Cargo's target folder rather than the system's temporary one: shared by this
    // binary's tests, nothing removes it when they end, and `cargo clean` does.
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("graspmatch-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let p = dir.join(name);
    std::fs::write(&p, contents).expect("write");
    p
}

#[test]
fn params_prints_the_preset_as_toml_that_reads_back() {
    let o = graspmatch(&["params"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8(o.stdout).expect("utf-8");
    assert!(text.contains("weight = 0.681"));
    let p = temp_file("roundtrip.toml", &text);
    let o = graspmatch(&["params", "--params", p.to_str().expect("utf-8 path")]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(String::from_utf8(o.stdout).expect("utf-8"), text);
}

#[test]
fn bad_parameter_files_exit_2_with_one_line_naming_the_file() {
    let cases = [
        ("syntax.toml", "side_m = = 3"),
        ("unknown-key.toml", "limits = [1, 2]"),
        ("negative.toml", "side_m = -0.12"),
        (
            "levels.toml",
            "[[levels]]\ncells = 40\nweight = 1.0\nkeep = 0\nlimit = 1.0\ngripper_weighted = true",
        ),
    ];
    for (name, text) in cases {
        let p = temp_file(name, text);
        let o = graspmatch(&["params", "--params", p.to_str().expect("utf-8 path")]);
        assert_eq!(o.status.code(), Some(2), "{name}");
        let err = stderr(&o);
        assert_eq!(err.trim_end().lines().count(), 1, "{name}: {err}");
        assert!(err.contains(name), "{name}: {err}");
    }
    let o = graspmatch(&["params", "--params", "/nonexistent/params.toml"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("/nonexistent/params.toml"));
    let o = graspmatch(&["params", "--preset", "nope"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("nope"));
}

#[test]
fn bad_usage_exits_2() {
    let o = graspmatch(&["no-such-command"]);
    assert_eq!(o.status.code(), Some(2));
    let o = graspmatch(&["bench", "match", "--db-grids", "0"]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn bench_match_json_has_the_tracked_figures() {
    let o = graspmatch(&[
        "bench",
        "match",
        "--grids",
        "60",
        "--queries",
        "12",
        "--exhaustive-queries",
        "11",
        "--reference-queries",
        "2",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("one JSON object");
    for key in [
        "db_grids",
        "threads",
        "queries_per_s",
        "reference_queries_per_s",
        "exhaustive_bytes_per_s",
        "exhaustive_single_pass_bytes_per_s",
        "memory_read_bytes_per_s",
        "bytes_per_entry",
    ] {
        assert!(v[key].as_f64().is_some_and(|x| x > 0.0), "{key}: {v}");
    }
    assert_eq!(v["db_grids"], 60);
    // Groups of several queries share a pass, and the benchmark checks them against one
    // scan a query (it fails otherwise).
    assert!(
        v["exhaustive_group"]
            .as_u64()
            .is_some_and(|g| (2..=8).contains(&g)),
        "{v}"
    );
    let ix = &v["index"];
    assert_eq!(ix["same_results"], true, "{v}");
    for key in [
        "queries_per_s",
        "single_thread_queries_per_s",
        "index_bytes",
        "counted_share",
    ] {
        assert!(
            ix[key].as_f64().is_some_and(|x| x > 0.0),
            "index {key}: {v}"
        );
    }
    assert!(
        ix["counted_share"].as_f64().is_some_and(|x| x <= 1.0),
        "{v}"
    );
    assert!(
        ix["recall_vs_exhaustive"]
            .as_f64()
            .is_some_and(|x| (0.0..=1.0).contains(&x)),
        "{v}"
    );
    // 40³, 25³, 10³ and 5³ cells, one bit each (perfect information: occupied or not),
    // padded to words, plus a 4-byte label.
    assert_eq!(
        v["bytes_per_entry"],
        8.0 * (1000.0 + 245.0 + 16.0 + 2.0) + 4.0
    );
}

#[test]
fn bench_plan_json_prints_stage_times() {
    let o = graspmatch(&[
        "bench",
        "plan",
        "--db-grids",
        "150",
        "--candidates",
        "40",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout).into_owned();
    let lines: Vec<serde_json::Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).expect("JSON line"))
        .collect();
    assert_eq!(lines.len(), 3, "zhang2011, relaxed, relaxed-symmetric");
    for v in lines {
        for key in [
            "ms_segmentation",
            "ms_sampling",
            "ms_extraction",
            "ms_matching",
            "ms_total",
        ] {
            assert!(v[key].as_f64().is_some_and(|x| x >= 0.0), "{key}: {v}");
        }
        assert!(v["candidates_scored"].as_u64().is_some_and(|n| n > 0));
    }
}

#[test]
fn objects_generate_is_deterministic_and_writes_a_manifest() {
    let base = std::env::temp_dir().join(format!("graspmatch-gen-{}", std::process::id()));
    let (a, b) = (base.join("a"), base.join("b"));
    for dir in [&a, &b] {
        let o = graspmatch(&[
            "objects",
            "generate",
            "--count",
            "4",
            "--first",
            "5",
            "--seed",
            "3",
            "--out",
            dir.to_str().expect("utf-8 path"),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
    }
    let names = [
        "gen_00005_bottle.stl",
        "gen_00006_mug.stl",
        "gen_00007_bowl.stl",
        "gen_00008_cutlery.stl",
    ];
    for name in names {
        let x = std::fs::read(a.join(name)).expect(name);
        assert!(x.len() > 84 + 50 * 1000, "{name}: {} bytes", x.len());
        assert_eq!(x, std::fs::read(b.join(name)).expect(name), "{name}");
    }
    let manifest: serde_json::Value =
        serde_json::from_slice(&std::fs::read(a.join("objects.json")).expect("manifest"))
            .expect("json");
    assert_eq!(manifest.as_array().map(Vec::len), Some(4));
    assert_eq!(manifest[1]["family"], "mug");
    let o = graspmatch(&[
        "objects",
        "generate",
        "--count",
        "0",
        "--out",
        a.to_str().expect("utf-8"),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let _ = std::fs::remove_dir_all(&base);
}

#[test]
fn bench_match_self_check_holds_for_every_preset() {
    // The bench compares the fast matcher with the plain reference (symmetric copies
    // included) and fails loudly if they disagree.
    for preset in [
        "zhang2011",
        "zhang2011-20cm",
        "relaxed",
        "relaxed-symmetric",
        "relaxed-symmetric-sharp",
    ] {
        let o = graspmatch(&[
            "bench",
            "match",
            "--preset",
            preset,
            "--db-grids",
            "600",
            "--queries",
            "10",
            "--exhaustive-queries",
            "2",
            "--reference-queries",
            "2",
            "--json",
        ]);
        assert!(o.status.success(), "{preset}: {}", stderr(&o));
    }
}

#[test]
fn a_closed_stdout_ends_quietly() {
    use std::io::Read;
    use std::process::Stdio;
    // `graspmatch params | head -c 1`: the reader goes away after one byte.
    let mut child = Command::new(env!("CARGO_BIN_EXE_graspmatch"))
        .args([
            "bench",
            "match",
            "--db-grids",
            "200",
            "--queries",
            "5",
            "--exhaustive-queries",
            "1",
            "--reference-queries",
            "1",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn");
    let mut out = child.stdout.take().expect("stdout");
    let mut one = [0u8; 1];
    let _ = out.read(&mut one);
    drop(out);
    let status = child.wait().expect("wait");
    let mut err = String::new();
    let _ = child
        .stderr
        .take()
        .expect("stderr")
        .read_to_string(&mut err);
    assert!(!err.contains("internal error"), "{err}");
    assert!(
        status.success() || status.code().is_none(),
        "{status:?}: {err}"
    );
}
