//! The matcher on synthetic databases: against the references, across kernels and threads.

use graspmatch_core::reference;
use graspmatch_core::synth::{database_pyramids, query_pyramids};
use graspmatch_core::{
    GridDatabase, Gripper, GripperMask, Kernel, MatchConfig, MatchMode, Matcher, Pyramid, Status,
};

fn synthetic_db(count: usize, seed: u64) -> (MatchConfig, GridDatabase) {
    let config = MatchConfig::zhang2011();
    let spec = config.spec().expect("preset");
    let mut db = GridDatabase::new(spec.clone());
    for (p, label) in database_pyramids(&spec, &Gripper::pr2(), count, seed) {
        db.push(&p, label).expect("push");
    }
    (config, db)
}

fn queries(config: &MatchConfig, count: usize, seed: u64) -> Vec<Pyramid> {
    let spec = config.spec().expect("preset");
    query_pyramids(&spec, &Gripper::pr2(), count, seed)
}

#[test]
fn gripper_mask_covers_the_pr2_volume() {
    let spec = MatchConfig::zhang2011().spec().expect("preset");
    let mask = GripperMask::new(&spec, &Gripper::pr2());
    // Volume of the pr2 boxes over the fine cell volume gives the expected count, roughly.
    let volume: f32 = Gripper::pr2()
        .boxes()
        .all()
        .iter()
        .map(|b| b.volume_m3())
        .sum();
    let cells = volume / spec.cell_size_m(0).powi(3);
    let got = mask.count(0) as f32;
    assert!(
        (got - cells).abs() / cells < 0.25,
        "mask {got} vs volume {cells}"
    );
    // Every level has some gripper cells and not all of them.
    for level in 0..spec.level_count() {
        let n = spec.levels()[level];
        assert!(mask.count(level) > 0 && mask.count(level) < n * n * n);
    }
}

#[test]
fn pruned_and_exhaustive_equal_the_references() {
    let (config, db) = synthetic_db(300, 11);
    let view = db.view();
    let m = Matcher::new(view.clone(), config.clone(), &Gripper::pr2()).expect("matcher");
    let mut matched = 0;
    for q in queries(&config, 12, 99) {
        let levels = q.levels().to_vec();
        let want = reference::pruned(&config, m.mask(), &view, &levels);
        assert_eq!(m.pruned_pool(&q), want);
        let want = reference::exhaustive(&config, m.mask(), &view, &levels, 100);
        assert_eq!(m.exhaustive_pool(&q, 100), want);
        let e = m.evaluate(&q).expect("eval");
        if e.status == Status::Matched {
            matched += 1;
            let pool: Vec<(f64, f32)> =
                e.neighbours.iter().map(|n| (n.distance, n.label)).collect();
            assert!((e.score - reference::score(&pool)).abs() < 1e-12);
        }
    }
    assert!(
        matched > 0,
        "no query matched anything: the test would prove nothing"
    );
}

#[test]
fn both_limit_readings_and_rankings_equal_the_reference() {
    use graspmatch_core::{LimitTarget, RankBy};
    let (mut config, db) = synthetic_db(200, 5);
    for (limit, rank) in [
        (LimitTarget::RunningDistance, RankBy::RunningDistance),
        (LimitTarget::LevelDistance, RankBy::LevelDistance),
        (LimitTarget::RunningDistance, RankBy::LevelDistance),
    ] {
        config.limit_applies_to = limit;
        config.rank_by = rank;
        if limit == LimitTarget::RunningDistance {
            // Running limits that bind: cumulative versions of the paper's.
            for (l, v) in config.levels.iter_mut().zip([400.0, 60.0, 1.5, 0.09]) {
                l.limit = v;
            }
        }
        // Small pools so that ranking matters.
        for (l, k) in config.levels.iter_mut().zip([5, 20, 50, 100]) {
            l.keep = k;
        }
        let view = db.view();
        let m = Matcher::new(view.clone(), config.clone(), &Gripper::pr2()).expect("matcher");
        for q in queries(&config, 6, 3) {
            let want = reference::pruned(&config, m.mask(), &view, q.levels());
            assert_eq!(m.pruned_pool(&q), want, "{limit:?} {rank:?}");
        }
    }
}

#[test]
fn kernels_agree() {
    let (config, db) = synthetic_db(150, 21);
    let fast = Matcher::new(db.view(), config.clone(), &Gripper::pr2()).expect("matcher");
    let slow = fast.clone().with_kernel(Kernel::portable());
    for q in queries(&config, 9, 4) {
        for mode in [MatchMode::Pruned, MatchMode::Exhaustive] {
            assert_eq!(
                fast.evaluate_with(&q, mode).expect("eval"),
                slow.evaluate_with(&q, mode).expect("eval")
            );
        }
    }
}

#[test]
fn results_do_not_depend_on_thread_count() {
    let (config, db) = synthetic_db(200, 8);
    let m = Matcher::new(db.view(), config.clone(), &Gripper::pr2()).expect("matcher");
    let qs = queries(&config, 16, 77);
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("pool");
    let three = rayon::ThreadPoolBuilder::new()
        .num_threads(3)
        .build()
        .expect("pool");
    let a = one
        .install(|| m.evaluate_many(&qs, MatchMode::Pruned))
        .expect("eval");
    let b = three
        .install(|| m.evaluate_many(&qs, MatchMode::Pruned))
        .expect("eval");
    assert_eq!(a, b);
}

#[test]
fn a_database_grid_finds_itself_first() {
    let (config, db) = synthetic_db(120, 2);
    let view = db.view();
    let m = Matcher::new(view.clone(), config, &Gripper::pr2()).expect("matcher");
    for entry in [0usize, 17, 63, 119] {
        let q = view.pyramid(entry).expect("entry");
        let e = m.evaluate(&q).expect("eval");
        assert_eq!(e.status, Status::Matched);
        let first = e.neighbours[0];
        assert_eq!(first.distance, 0.0);
        // Duplicates at distance 0 may come first by index; the entry itself is among them.
        assert!(
            e.neighbours
                .iter()
                .take_while(|n| n.distance == 0.0)
                .any(|n| n.entry as usize == entry)
        );
    }
}

#[test]
fn mismatched_shapes_are_errors() {
    let (config, db) = synthetic_db(3, 1);
    let mut other = config.clone();
    other.side_m = 0.2;
    assert!(Matcher::new(db.view(), other, &Gripper::pr2()).is_err());
    let m = Matcher::new(db.view(), config, &Gripper::pr2()).expect("matcher");
    let small = graspmatch_core::GridSpec::new(0.12, vec![20, 10]).expect("spec");
    let q = Pyramid::from_finest(&small, graspmatch_core::TriGrid::empty(20)).expect("shape");
    assert!(m.evaluate(&q).is_err());
}

#[test]
fn excluded_entries_are_never_neighbours() {
    let (config, db) = synthetic_db(150, 13);
    let view = db.view();
    let m = Matcher::new(view.clone(), config, &Gripper::pr2()).expect("matcher");
    for entry in [3u32, 40, 149] {
        let q = view.pyramid(entry as usize).expect("entry");
        for mode in [MatchMode::Pruned, MatchMode::Exhaustive] {
            let with = m.evaluate_with(&q, mode).expect("eval");
            assert!(with.neighbours.iter().any(|n| n.entry == entry));
            let without = m
                .evaluate_excluding(&q, mode, entry..entry + 1)
                .expect("eval");
            assert!(without.neighbours.iter().all(|n| n.entry != entry));
            let wide = m.evaluate_excluding(&q, mode, 0..150).expect("eval");
            assert_eq!(wide.status, Status::NoMatch);
        }
    }
}

#[test]
fn keep_counts_far_beyond_the_database_neither_panic_nor_allocate_by_them() {
    // A parameter file may say keep = 2^62 (or 1e9): the pools are bounded by the database,
    // never sized by the count asked for.
    let (_, db) = synthetic_db(30, 7);
    for keep in [1usize << 62, 1_000_000_000] {
        let mut config = MatchConfig::relaxed_symmetric();
        for l in &mut config.levels {
            l.keep = keep;
        }
        let m = Matcher::new(db.view(), config.clone(), &Gripper::pr2()).expect("matcher");
        for q in queries(&config, 3, 11) {
            for mode in [MatchMode::Pruned, MatchMode::Exhaustive] {
                let e = m.evaluate_with(&q, mode).expect("evaluate");
                assert!(e.neighbours.len() <= db.len());
                assert!((0.0..=1.0).contains(&e.score));
            }
        }
    }
}
