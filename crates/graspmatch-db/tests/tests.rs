//! The database file: round trip, and refusal of every kind of bad file.

use std::path::PathBuf;

use graspmatch_core::synth::database_pyramids;
use graspmatch_core::{GridDatabase, GridSpec, Gripper, MatchConfig, Matcher};
use graspmatch_db::{Database, DbError, DbMetadata, EntryMeta, SourceMesh};

fn dir() -> PathBuf {
    // Under Cargo's target folder rather than the system's temporary one: shared by this
    // binary's tests, nothing removes it when they end, and `cargo clean` does.
    let d = std::path::Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("graspmatch-db-tests-{}", std::process::id()));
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
    meta.label_kind = "metric".into();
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

/// A section record of a file: (kind, offset, length), and where the record is.
fn sections(bytes: &[u8]) -> Vec<(u32, usize, usize, usize)> {
    let u32_at = |at: usize| u32::from_le_bytes(bytes[at..at + 4].try_into().expect("4"));
    let u64_at = |at: usize| u64::from_le_bytes(bytes[at..at + 8].try_into().expect("8"));
    (0..u32_at(12) as usize)
        .map(|i| {
            let r = 64 + 32 * i;
            (
                u32_at(r),
                u64_at(r + 8) as usize,
                u64_at(r + 16) as usize,
                r,
            )
        })
        .collect()
}

/// Recomputes every checksum of a damaged file, so that only the format's other rules can
/// catch the damage (the header's CRC covers bytes 0-63 with its own field zeroed, then the
/// section table).
fn reseal(bytes: &mut [u8]) {
    for (_, off, len, r) in sections(bytes) {
        let crc = crc32fast::hash(&bytes[off..off + len]);
        bytes[r + 4..r + 8].copy_from_slice(&crc.to_le_bytes());
    }
    let n = sections(bytes).len();
    let mut h = crc32fast::Hasher::new();
    let mut head = bytes[..64].to_vec();
    head[24..28].fill(0);
    h.update(&head);
    h.update(&bytes[64..64 + 32 * n]);
    let crc = h.finalize();
    bytes[24..28].copy_from_slice(&crc.to_le_bytes());
}

fn section_of(bytes: &[u8], kind: u32) -> (usize, usize, usize) {
    sections(bytes)
        .into_iter()
        .find(|s| s.0 == kind)
        .map(|(_, off, len, r)| (off, len, r))
        .expect("section present")
}

/// Replaces `from` by `to` (padded with spaces to the same length) in the metadata JSON.
fn edit_meta(bytes: &mut [u8], from: &str, to: &str) {
    let (off, len, _) = section_of(bytes, 1);
    let json = std::str::from_utf8(&bytes[off..off + len])
        .expect("utf-8")
        .to_string();
    let at = json
        .find(from)
        .unwrap_or_else(|| panic!("{from} in {json}"));
    assert!(to.len() <= from.len());
    let new = format!("{to}{}", " ".repeat(from.len() - to.len()));
    bytes[off + at..off + at + from.len()].copy_from_slice(new.as_bytes());
}

/// Damage that breaks a rule of the format, with every checksum recomputed afterwards:
/// opening refuses each with the rule it breaks, naming the file.
#[test]
fn damage_with_checksums_recomputed_is_refused_by_the_rule_it_breaks() {
    let (grids, entries, mut meta) = sample(6);
    meta.label_kind = "both".into();
    let path = dir().join("rules-good.gmdb");
    let physics = [0.0, 1.0, 0.5, 0.25, 1.0, 0.0];
    graspmatch_db::write_with_physics(&path, &grids, &entries, &meta, Some(&physics))
        .expect("write");
    let good = std::fs::read(&path).expect("read");
    let entry_field = |bytes: &mut Vec<u8>, entry: usize, field: usize, value: f32| {
        let (off, _, _) = section_of(bytes, 3);
        let at = off + 40 * entry + field;
        bytes[at..at + 4].copy_from_slice(&value.to_le_bytes());
    };
    type Damage = Box<dyn Fn(&mut Vec<u8>)>;
    let cases: Vec<(&str, Damage, &str)> = vec![
        (
            "nan-quality",
            Box::new(move |b| entry_field(b, 2, 36, f32::NAN)),
            "entry 2: quality NaN is not finite",
        ),
        (
            "nan-position",
            Box::new(move |b| entry_field(b, 1, 12, f32::NAN)),
            "entry 1: position",
        ),
        (
            "zero-quaternion",
            Box::new(move |b| entry_field(b, 0, 36 - 4, 0.0)),
            "entry 0: orientation [0.0, 0.0, 0.0, 0.0] is not a unit quaternion",
        ),
        (
            "object-index",
            Box::new(|b| {
                let (off, _, _) = section_of(b, 3);
                b[off + 40 * 3..off + 40 * 3 + 4].copy_from_slice(&7u32.to_le_bytes());
            }),
            "entry 3: object index 7 is past the 2 source meshes",
        ),
        (
            "physics-kind-without-section",
            Box::new(|b| {
                // The physics section's record becomes an unknown kind (skipped by readers).
                let (_, _, r) = section_of(b, 4);
                b[r..r + 4].copy_from_slice(&9u32.to_le_bytes());
            }),
            "label kind \"both\" needs a physics labels section",
        ),
        (
            "unknown-label-kind",
            Box::new(|b| edit_meta(b, "\"both\"", "\"bo\"")),
            "label kind \"bo\" is not one of",
        ),
        (
            "negative-gripper",
            Box::new(|b| {
                let (off, len, _) = section_of(b, 1);
                let json = std::str::from_utf8(&b[off..off + len])
                    .expect("utf-8")
                    .to_string();
                let key = "\"max_opening_m\":";
                let at = json.find(key).expect("opening") + key.len();
                let end = at + json[at..].find([',', '}']).expect("value end");
                edit_meta(b, &json[at - key.len()..end], &format!("{key}-1"));
            }),
            "gripper",
        ),
        (
            "overlapping-sections",
            Box::new(|b| {
                // The physics labels point at the labels' bytes (same length, same CRC).
                let (off, _, _) = section_of(b, 2);
                let (_, _, r) = section_of(b, 4);
                b[r + 8..r + 16].copy_from_slice(&(off as u64).to_le_bytes());
            }),
            "overlap",
        ),
        (
            "kind-listed-twice",
            Box::new(|b| {
                let (_, _, r) = section_of(b, 4);
                b[r..r + 4].copy_from_slice(&2u32.to_le_bytes());
            }),
            "listed twice",
        ),
        (
            "padding-bit",
            Box::new(|b| {
                // Level 1 has 25^3 = 15,625 cells: its last word of entry 0 has padding.
                let (off, _, _) = section_of(b, (1 << 16) + 1);
                let at = off + 8 * (15_625usize.div_ceil(64) - 1) + 7;
                b[at] |= 0x80;
            }),
            "padding bits set in entry 0, level 1",
        ),
        (
            "reserved-header",
            Box::new(|b| b[40] = 1),
            "reserved header bytes",
        ),
        (
            "reserved-record",
            Box::new(|b| {
                let (_, _, r) = section_of(b, 2);
                b[r + 30] = 1;
            }),
            "reserved bytes of section record",
        ),
    ];
    for (name, damage, want) in cases {
        let mut bad = good.clone();
        damage(&mut bad);
        reseal(&mut bad);
        let file = format!("rules-{name}.gmdb");
        let err = refused(&bad, &file);
        assert!(matches!(err, DbError::Corrupt { .. }), "{name}: {err}");
        assert!(err.to_string().contains(want), "{name}: {err}");
    }
    // Resealing alone changes nothing: the good file stays good.
    let mut same = good.clone();
    reseal(&mut same);
    assert_eq!(same, good);
}

/// A version-1 file's grids must not have a cell both occupied and empty: refused at open.
#[test]
fn a_cell_both_occupied_and_empty_is_refused_at_open() {
    let (grids, entries, meta) = sample(4);
    let mut tri = GridDatabase::new_tri(grids.spec().clone());
    for e in 0..grids.len() {
        tri.push(&grids.view().pyramid(e).expect("entry"), grids.labels()[e])
            .expect("push");
    }
    let path = dir().join("tri-rules.gmdb");
    graspmatch_db::write(&path, &tri, &entries, &meta).expect("write");
    let mut bad = std::fs::read(&path).expect("read");
    // Level 3 (5 cells a side, 2 words a half): entry 2's first cell set in both halves.
    let (off, _, _) = section_of(&bad, 16 + 3);
    let entry = off + 8 * 4 * 2;
    bad[entry] |= 1;
    bad[entry + 16] |= 1;
    reseal(&mut bad);
    let err = refused(&bad, "tri-both.gmdb");
    assert!(
        err.to_string()
            .contains("cells both occupied and empty in entry 2, level 3"),
        "{err}"
    );
}

/// A coarse level that is not the downsampling of its finest grid breaks the pruning's
/// exactness: `open` (one pass) lets it through, `verify_grids` (the full check) refuses it.
#[test]
fn verify_finds_a_coarse_level_that_is_not_the_finest_downsampled() {
    let (grids, entries, meta) = sample(5);
    let path = dir().join("levels-good.gmdb");
    graspmatch_db::write(&path, &grids, &entries, &meta).expect("write");
    assert_eq!(
        Database::open(&path)
            .expect("open")
            .verify_grids()
            .expect("ok"),
        5
    );
    let mut bad = std::fs::read(&path).expect("read");
    let (off, _, _) = section_of(&bad, (1 << 16) + 2);
    // Entry 3 of level 2 (10 cells a side, 16 words an entry): its first cell flipped.
    bad[off + 8 * 16 * 3] ^= 1;
    reseal(&mut bad);
    let damaged = dir().join("levels-bad.gmdb");
    std::fs::write(&damaged, &bad).expect("write");
    let db = Database::open(&damaged).expect("one pass finds nothing");
    let err = db.verify_grids().expect_err("the full check does");
    assert!(
        err.to_string()
            .contains("entry 3: level 2 (10 cells a side) is not the downsampling"),
        "{err}"
    );
}

/// A database read into memory is a snapshot: truncating or rewriting the file afterwards
/// changes nothing it returns (and never raises a signal).
#[test]
fn a_database_read_into_memory_survives_the_file_being_truncated() {
    let (path, grids, _) = written("snapshot.gmdb", 8);
    let db = Database::open_with(&path, graspmatch_db::Storage::Read).expect("open");
    assert!(!db.is_mapped());
    std::fs::OpenOptions::new()
        .write(true)
        .open(&path)
        .and_then(|f| f.set_len(100))
        .expect("truncate");
    let view = db.view().expect("view");
    for e in 0..8 {
        assert_eq!(
            view.pyramid(e).expect("entry"),
            grids.view().pyramid(e).expect("entry")
        );
    }
    assert!(Database::open(&path).is_err());
    let mapped = {
        let (p, _, _) = written("mapped.gmdb", 3);
        Database::open_with(&p, graspmatch_db::Storage::Map).expect("map")
    };
    assert!(mapped.is_mapped());
    assert_eq!(mapped.len(), 3);
}

/// The index beside a database: written, read back equal, used by every view with the same
/// results, and set aside (with the reason) when damaged or stale; rewriting a small
/// database removes the stale one, writing a large one writes a fresh one.
#[test]
fn index_files_round_trip_and_are_refused_when_bad() {
    use graspmatch_core::CoarseIndex;
    use graspmatch_db::index::{INDEX_MIN_ENTRIES, index_path, read_index, write_index};
    let (grids, entries, meta) = sample(40);
    let path = dir().join("indexed.gmdb");
    graspmatch_db::write(&path, &grids, &entries, &meta).expect("write");
    let idx = index_path(&path);
    assert!(!idx.exists(), "a small database gets no index on its own");
    let db = Database::open(&path).expect("open");
    assert!(db.index().is_none() && db.index_problem().is_none());
    let (written, built) = write_index(&db).expect("index");
    assert_eq!(written, idx);
    assert_eq!(built, CoarseIndex::build(&db.view().expect("view")));
    let db = Database::open(&path).expect("open");
    assert_eq!(db.index(), Some(&built));
    assert!(db.view().expect("view").index().is_some(), "views carry it");
    // The same results with and without it.
    let config = MatchConfig::relaxed_symmetric();
    let with = Matcher::new(db.view().expect("view"), config.clone(), &Gripper::pr2()).expect("m");
    let without = Matcher::new(
        db.view().expect("view").without_index(),
        config,
        &Gripper::pr2(),
    )
    .expect("m");
    for e in 0..db.len() {
        let q = db.view().expect("view").pyramid(e).expect("pyramid");
        assert_eq!(with.pruned_pool(&q), without.pruned_pool(&q));
    }
    // Damage: each kind is refused by name, and the database still opens without it.
    let good = std::fs::read(&idx).expect("read");
    let cases: Vec<(&str, Vec<u8>)> = vec![
        ("magic", {
            let mut b = good.clone();
            b[0] ^= 1;
            b
        }),
        ("version", {
            let mut b = good.clone();
            b[8] = 9;
            b
        }),
        ("bytes", good[..good.len() - 1].to_vec()),
        ("checksum", {
            let mut b = good.clone();
            let at = b.len() - 3;
            b[at] ^= 0x40;
            b
        }),
        ("other grids", {
            let mut b = good.clone();
            b[32] ^= 1;
            b
        }),
        ("entries", {
            let mut b = good.clone();
            b[16] ^= 1;
            b
        }),
    ];
    for (what, bytes) in cases {
        std::fs::write(&idx, &bytes).expect("write");
        let db = Database::open(&path).expect("the database still opens");
        assert!(db.index().is_none(), "{what}");
        let problem = db.index_problem().unwrap_or_default().to_owned();
        assert!(problem.contains("indexed.gmdb.idx"), "{what}: {problem}");
        assert!(read_index(&db).is_err(), "{what}");
    }
    // A tree that is not one, under a valid checksum: refused by the structure check.
    let mut bad = good.clone();
    let order_end = 40 + 40 * 4;
    bad[order_end + 8..order_end + 12].copy_from_slice(&0u32.to_le_bytes()); // root's first child: itself
    let crc = crc32fast::hash(&bad[40..]);
    bad[36..40].copy_from_slice(&crc.to_le_bytes());
    std::fs::write(&idx, &bad).expect("write");
    assert!(
        Database::open(&path)
            .expect("open")
            .index_problem()
            .is_some()
    );
    // Rewriting the database (under the index threshold) removes the stale index.
    std::fs::write(&idx, &good).expect("write");
    let (fewer, e2, m2) = sample(30);
    graspmatch_db::write(&path, &fewer, &e2, &m2).expect("rewrite");
    assert!(!idx.exists());
    const { assert!(INDEX_MIN_ENTRIES > 40) };
}

/// A database of at least `INDEX_MIN_ENTRIES` entries is written with its index (small
/// grids, so that the test stays light).
#[test]
fn large_databases_are_written_with_an_index() {
    use graspmatch_core::{Cell, Pyramid, TriGrid};
    use graspmatch_db::index::{INDEX_MIN_ENTRIES, index_path};
    let spec = GridSpec::new(0.1, vec![4, 3, 2, 1]).expect("spec");
    let mut grids = GridDatabase::new(spec.clone());
    let mut entries = Vec::new();
    for i in 0..INDEX_MIN_ENTRIES {
        let g = TriGrid::from_fn(4, |x, y, z| {
            if (x + 4 * (y + 4 * z)) * 7919 % 64 < i % 64 {
                Cell::Occupied
            } else {
                Cell::Empty
            }
        });
        grids
            .push(&Pyramid::from_finest(&spec, g).expect("shape"), 1.0)
            .expect("push");
        entries.push(EntryMeta::default());
    }
    let mut meta = DbMetadata::new(spec, Gripper::pr2());
    meta.sources.push(SourceMesh::synthetic("pattern"));
    let path = dir().join("large.gmdb");
    graspmatch_db::write(&path, &grids, &entries, &meta).expect("write");
    let db = Database::open(&path).expect("open");
    assert!(index_path(&path).exists());
    assert_eq!(db.index().map(|i| i.len()), Some(INDEX_MIN_ENTRIES));
    std::fs::remove_file(index_path(&path)).ok();
    std::fs::remove_file(&path).ok();
}
