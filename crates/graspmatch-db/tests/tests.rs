//! The database file: round trip, and refusal of every kind of bad file.

use std::path::PathBuf;

use graspmatch_core::synth::database_pyramids;
use graspmatch_core::{GridDatabase, GridSpec, Gripper, MatchConfig, Matcher};
use graspmatch_db::{Database, DbError, DbMetadata, EntryMeta, SourceMesh};

fn dir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("graspmatch-db-tests-{}", std::process::id()));
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

fn sample(count: usize) -> (GridDatabase, Vec<EntryMeta>, DbMetadata) {
    let spec = GridSpec::zhang2011();
    let mut grids = GridDatabase::new(spec.clone());
    let mut entries = Vec::new();
    for (i, (p, label)) in database_pyramids(&spec, &Gripper::pr2(), count, 3)
        .into_iter()
        .enumerate()
    {
        grids.push(&p, label).expect("push");
        entries.push(EntryMeta {
            object: (i % 2) as u32,
            stable_pose: (i % 3) as u32,
            position: [i as f32 * 0.01, 0.0, 0.1],
            orientation: [0.0, 0.0, 0.0, 1.0],
            quality: if label > 0.5 { 4.0 } else { 40.0 },
        });
    }
    let mut meta = DbMetadata::new(spec, Gripper::pr2());
    meta.sources = vec![
        SourceMesh {
            name: "a.stl".into(),
            digest: "00".into(),
            hash: "crc32".into(),
        },
        SourceMesh {
            name: "b.stl".into(),
            digest: "01".into(),
            hash: "crc32".into(),
        },
    ];
    (grids, entries, meta)
}

fn written(name: &str, count: usize) -> (PathBuf, GridDatabase, Vec<EntryMeta>) {
    let (grids, entries, meta) = sample(count);
    let path = dir().join(name);
    graspmatch_db::write(&path, &grids, &entries, &meta).expect("write");
    (path, grids, entries)
}

#[test]
fn round_trip_matches_like_the_in_memory_database() {
    let (path, grids, entries) = written("round.gmdb", 40);
    let db = Database::open(&path).expect("open");
    assert_eq!(db.len(), 40);
    assert_eq!(db.metadata().entries, 40);
    assert_eq!(db.metadata().sources.len(), 2);
    assert_eq!(db.entry(7), Some(entries[7]));
    assert_eq!(db.entry(40), None);
    assert_eq!(db.verify_grids().expect("verify"), 40);
    let view = db.view().expect("view");
    assert_eq!(view.labels(), grids.labels());
    for level in 0..4 {
        assert_eq!(view.level_words(level), grids.view().level_words(level));
    }
    let q = grids.view().pyramid(5).expect("entry");
    let a = Matcher::new(view, MatchConfig::zhang2011(), &Gripper::pr2())
        .expect("matcher")
        .evaluate(&q)
        .expect("eval");
    let b = Matcher::new(grids.view(), MatchConfig::zhang2011(), &Gripper::pr2())
        .expect("matcher")
        .evaluate(&q)
        .expect("eval");
    assert_eq!(a, b);
    // No temporary file is left beside it.
    let leftovers = std::fs::read_dir(dir())
        .expect("dir")
        .filter(|e| {
            e.as_ref().is_ok_and(|e| {
                e.file_name()
                    .to_string_lossy()
                    .starts_with(".round.gmdb.tmp-")
            })
        })
        .count();
    assert_eq!(leftovers, 0);
}

#[test]
fn same_inputs_give_byte_identical_files() {
    let (a, _, _) = written("same-a.gmdb", 10);
    let (b, _, _) = written("same-b.gmdb", 10);
    assert_eq!(
        std::fs::read(a).expect("read"),
        std::fs::read(b).expect("read")
    );
}

fn refused(bytes: &[u8], name: &str) -> DbError {
    let path = dir().join(name);
    std::fs::write(&path, bytes).expect("write");
    let err = Database::open(&path).expect_err("must be refused");
    assert!(err.to_string().contains(name), "{err}");
    assert_eq!(err.to_string().lines().count(), 1);
    err
}

#[test]
fn bad_files_are_refused_with_the_reason() {
    let (path, _, _) = written("good.gmdb", 6);
    let good = std::fs::read(&path).expect("read");

    assert!(matches!(
        refused(b"", "empty.gmdb"),
        DbError::Truncated { .. }
    ));
    assert!(matches!(
        refused(b"solid cube\nfacet", "foreign.gmdb"),
        DbError::Foreign { .. }
    ));
    assert!(matches!(
        refused(&good[..40], "short-header.gmdb"),
        DbError::Truncated { .. }
    ));
    assert!(matches!(
        refused(&good[..good.len() - 100], "truncated.gmdb"),
        DbError::Truncated { .. }
    ));

    let mut newer = good.clone();
    newer[8] = 9;
    assert!(matches!(
        refused(&newer, "newer.gmdb"),
        DbError::NewerVersion { found: 9, .. }
    ));

    // A flipped bit anywhere in the grids, labels or metadata fails a checksum.
    for at in [good.len() - 10, good.len() / 2, 400] {
        let mut bad = good.clone();
        bad[at] ^= 0x10;
        assert!(
            matches!(refused(&bad, "flipped.gmdb"), DbError::Corrupt { .. }),
            "byte {at}"
        );
    }
    let mut longer = good.clone();
    longer.extend_from_slice(&[0; 64]);
    assert!(matches!(
        refused(&longer, "longer.gmdb"),
        DbError::Corrupt { .. }
    ));
}

#[test]
fn writer_checks_its_inputs() {
    let (grids, entries, meta) = sample(3);
    let path = dir().join("mismatch.gmdb");
    assert!(graspmatch_db::write(&path, &grids, &entries[..2], &meta).is_err());
    let mut other = meta.clone();
    other.spec = GridSpec::new(0.2, vec![40, 25, 10, 5]).expect("spec");
    assert!(graspmatch_db::write(&path, &grids, &entries, &other).is_err());
    assert!(!path.exists());
    let missing = PathBuf::from("/nonexistent-dir/x.gmdb");
    let err = graspmatch_db::write(&missing, &grids, &entries, &meta).expect_err("no such folder");
    assert!(err.to_string().contains("/nonexistent-dir/x.gmdb"));
}

#[test]
fn physics_labels_round_trip_and_choose_the_matching_labels() {
    let (grids, entries, mut meta) = sample(30);
    meta.label_kind = "both".into();
    let physics: Vec<f32> = (0..30).map(|i| (i % 4) as f32 / 3.0).collect();
    let path = dir().join("physics.gmdb");
    graspmatch_db::write_with_physics(&path, &grids, &entries, &meta, Some(&physics))
        .expect("write");
    let db = Database::open(&path).expect("open");
    assert!(db.has_physics());
    assert_eq!(db.physics_labels().expect("read"), Some(&physics[..]));
    assert_eq!(
        db.labels(graspmatch_db::LabelSet::Physics)
            .expect("physics"),
        &physics[..]
    );
    // "both" stores the metric's labels for matching.
    assert_eq!(
        db.labels(graspmatch_db::LabelSet::Stored).expect("stored"),
        grids.labels()
    );
    assert_eq!(
        db.labels(graspmatch_db::LabelSet::Metric).expect("metric"),
        grids.labels()
    );
    let v = db
        .view_for(graspmatch_db::LabelSet::Physics)
        .expect("physics view");
    assert_eq!(v.labels(), &physics[..]);
    assert_eq!(v.level_words(0), grids.view().level_words(0));

    // A physics-labelled database derives the metric's labels from each entry's quality.
    let (mut pgrids, entries, mut meta) = sample(30);
    meta.label_kind = "physics".into();
    let mut relabelled = GridDatabase::new(pgrids.spec().clone());
    for (e, &p) in physics.iter().enumerate() {
        relabelled
            .push(&pgrids.view().pyramid(e).expect("entry"), p)
            .expect("push");
    }
    pgrids = relabelled;
    let path = dir().join("physics-only.gmdb");
    graspmatch_db::write_with_physics(&path, &pgrids, &entries, &meta, Some(&physics))
        .expect("write");
    let db = Database::open(&path).expect("open");
    let metric = db.labels(graspmatch_db::LabelSet::Metric).expect("metric");
    let want: Vec<f32> = entries
        .iter()
        .map(|e| if e.quality <= 10.0 { 1.0 } else { 0.0 })
        .collect();
    assert_eq!(metric, &want[..]);

    // Without a physics section, asking for physics labels names the file.
    let (plain, _, _) = written("no-physics.gmdb", 5);
    let db = Database::open(&plain).expect("open");
    assert!(!db.has_physics());
    let err = db
        .labels(graspmatch_db::LabelSet::Physics)
        .expect_err("no physics");
    assert!(err.to_string().contains("no-physics.gmdb"), "{err}");
}

#[test]
fn physics_labels_outside_zero_one_are_refused() {
    let (grids, entries, meta) = sample(4);
    let path = dir().join("bad-physics.gmdb");
    let err = graspmatch_db::write_with_physics(
        &path,
        &grids,
        &entries,
        &meta,
        Some(&[0.0, 1.5, 0.0, 0.0]),
    )
    .expect_err("1.5 is no share");
    assert!(err.to_string().contains("1.5"), "{err}");
    assert!(!path.exists());
    let err = graspmatch_db::write_with_physics(&path, &grids, &entries, &meta, Some(&[0.0]))
        .expect_err("one label for four grids");
    assert!(err.to_string().contains("physics labels"), "{err}");
}

#[test]
fn merge_carries_physics_labels_and_refuses_a_mix() {
    let (grids, entries, mut meta) = sample(6);
    meta.label_kind = "both".into();
    let a = dir().join("merge-pa.gmdb");
    let b = dir().join("merge-pb.gmdb");
    let pa = [0.0, 1.0, 0.5, 0.25, 1.0, 0.0];
    let pb = [1.0, 1.0, 0.0, 0.0, 0.75, 0.5];
    graspmatch_db::write_with_physics(&a, &grids, &entries, &meta, Some(&pa)).expect("a");
    graspmatch_db::write_with_physics(&b, &grids, &entries, &meta, Some(&pb)).expect("b");
    let out = dir().join("merge-p.gmdb");
    let dbs = [
        Database::open(&a).expect("a"),
        Database::open(&b).expect("b"),
    ];
    graspmatch_db::merge(&dbs, &out).expect("merge");
    let m = Database::open(&out).expect("merged");
    let want: Vec<f32> = pa.iter().chain(&pb).copied().collect();
    assert_eq!(m.physics_labels().expect("read"), Some(&want[..]));
    // A database without physics labels does not merge with one that has them.
    let c = dir().join("merge-pc.gmdb");
    graspmatch_db::write(&c, &grids, &entries, &meta).expect("c");
    let dbs = [
        Database::open(&a).expect("a"),
        Database::open(&c).expect("c"),
    ];
    assert!(graspmatch_db::merge(&dbs, &dir().join("merge-mixed.gmdb")).is_err());
}

/// Perfect-information grids are written as occupied bits only (format version 2, half
/// the grid bytes) and match exactly like the same grids stored `[occupied | empty]`
/// (version 1, as before); a grid with an unknown cell keeps a database in version 1.
#[test]
fn perfect_encoding_halves_the_grids_and_matches_the_same() {
    use graspmatch_core::{Encoding, MatchMode, Pyramid, TriGrid};
    let (grids, entries, meta) = sample(30);
    assert_eq!(grids.encoding(), Encoding::Perfect);
    let mut tri = GridDatabase::new_tri(grids.spec().clone());
    for e in 0..grids.len() {
        tri.push(&grids.view().pyramid(e).expect("entry"), grids.labels()[e])
            .expect("push");
    }
    let (pp, tp) = (dir().join("perfect.gmdb"), dir().join("tri.gmdb"));
    graspmatch_db::write(&pp, &grids, &entries, &meta).expect("write");
    graspmatch_db::write(&tp, &tri, &entries, &meta).expect("write");
    let (p, t) = (
        Database::open(&pp).expect("open"),
        Database::open(&tp).expect("open"),
    );
    assert_eq!(p.encoding(), Encoding::Perfect);
    assert_eq!(t.encoding(), Encoding::Tri);
    let version = |path: &PathBuf| {
        let b = std::fs::read(path).expect("read");
        u32::from_le_bytes([b[8], b[9], b[10], b[11]])
    };
    assert_eq!((version(&pp), version(&tp)), (2, 1));
    let (pv, tv) = (p.view().expect("view"), t.view().expect("view"));
    assert_eq!(2 * pv.grid_bytes_per_entry(), tv.grid_bytes_per_entry());
    assert_eq!(p.verify_grids().expect("verify"), 30);
    let pm = Matcher::new(
        pv.clone(),
        MatchConfig::relaxed_symmetric(),
        &Gripper::pr2(),
    )
    .expect("matcher");
    let tm = Matcher::new(
        tv.clone(),
        MatchConfig::relaxed_symmetric(),
        &Gripper::pr2(),
    )
    .expect("matcher");
    for e in 0..30 {
        assert_eq!(pv.pyramid(e).expect("p"), tv.pyramid(e).expect("t"));
        // A query with unknown cells: the entry with its far half hidden.
        let g = pv.grid(0, e).expect("grid");
        let n = g.n();
        let hidden = TriGrid::from_fn(n, |i, j, k| {
            if k < n / 2 {
                g.get(i, j, k)
            } else {
                graspmatch_core::Cell::Unknown
            }
        });
        let q = Pyramid::from_finest(pv.spec(), hidden).expect("query");
        for mode in [MatchMode::Pruned, MatchMode::Exhaustive] {
            assert_eq!(
                pm.evaluate_with(&q, mode).expect("p"),
                tm.evaluate_with(&q, mode).expect("t")
            );
        }
    }
    // One unknown cell and the whole database is stored `[occupied | empty]`.
    let mut mixed = grids.clone();
    let unknown = Pyramid::from_finest(grids.spec(), TriGrid::unknown(40)).expect("pyramid");
    mixed.push(&unknown, 0.0).expect("push");
    assert_eq!(mixed.encoding(), Encoding::Tri);
    for e in 0..30 {
        assert_eq!(
            mixed.view().pyramid(e).expect("m"),
            grids.view().pyramid(e).expect("g")
        );
    }
}
