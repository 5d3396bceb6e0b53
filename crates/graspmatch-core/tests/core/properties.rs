//! Property tests: the fast kernels, pyramid and matcher against the plain references on
//! random grids, including all-unknown, all-empty, all-occupied and single-cell grids.

use graspmatch_core::pyramid::downsample;
use graspmatch_core::reference;
use graspmatch_core::{
    Cell, Encoding, EntryWords, GridDatabase, GridSpec, Gripper, GripperMask, Kernel, LevelCost,
    MatchConfig, MatchMode, Matcher, Pyramid, TriGrid,
};
use proptest::prelude::*;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// How a random grid is drawn.
#[derive(Debug, Clone, Copy)]
enum Kind {
    Noise { p_occ: f64, p_emp: f64 },
    AllUnknown,
    AllEmpty,
    AllOccupied,
    Single { state: Cell },
}

fn kind() -> impl Strategy<Value = Kind> {
    prop_oneof![
        4 => (0.0..1.0f64, 0.0..1.0f64).prop_map(|(a, b)| Kind::Noise { p_occ: a * 0.6, p_emp: (1.0 - a * 0.6) * b }),
        1 => Just(Kind::AllUnknown),
        1 => Just(Kind::AllEmpty),
        1 => Just(Kind::AllOccupied),
        1 => prop_oneof![Just(Cell::Occupied), Just(Cell::Empty)].prop_map(|state| Kind::Single { state }),
    ]
}

fn grid(n: usize, kind: Kind, seed: u64) -> TriGrid {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    match kind {
        Kind::AllUnknown => TriGrid::unknown(n),
        Kind::AllEmpty => TriGrid::empty(n),
        Kind::AllOccupied => TriGrid::from_fn(n, |_, _, _| Cell::Occupied),
        Kind::Single { state } => {
            let mut g = TriGrid::unknown(n);
            g.set_linear(rng.random_range(0..n * n * n), state);
            g
        }
        Kind::Noise { p_occ, p_emp } => TriGrid::from_fn(n, |_, _, _| {
            let u: f64 = rng.random();
            if u < p_occ {
                Cell::Occupied
            } else if u < p_occ + p_emp {
                Cell::Empty
            } else {
                Cell::Unknown
            }
        }),
    }
}

fn zhang() -> (GridSpec, GripperMask) {
    let spec = GridSpec::zhang2011();
    let mask = GripperMask::new(&spec, &Gripper::pr2());
    (spec, mask)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn kernels_equal_reference_at_every_level(level in 0usize..4, ka in kind(), kb in kind(), sa: u64, sb: u64) {
        let (spec, mask) = zhang();
        let n = spec.levels()[level];
        let (a, b) = (grid(n, ka, sa), grid(n, kb, sb));
        let (ri, ro) = reference::mismatches(&a, &b, Some((&mask, level)));
        for k in [Kernel::detect(), Kernel::portable()] {
            let c = k.counts(a.words(), b.words(), Some(mask.level(level)));
            prop_assert_eq!((c.inside, c.outside), (ri, ro));
            let c = k.counts(a.words(), b.words(), None);
            prop_assert_eq!(c.total(), ri + ro);
        }
    }

    /// The kernels read a perfect-information entry from its occupied bits alone and count
    /// what the reference counts on the whole grid, bounded or not.
    #[test]
    fn perfect_entries_equal_reference(level in 0usize..4, ka in kind(), kb in kind(), sa: u64, sb: u64, frac in 0.0..1.5f64) {
        let (spec, mask) = zhang();
        let n = spec.levels()[level];
        let a = grid(n, ka, sa);
        let b = grid(n, kb, sb);
        // The entry with every unknown cell made empty: fully known.
        let b = TriGrid::from_fn(n, |i, j, k| match b.get(i, j, k) {
            Cell::Unknown => Cell::Empty,
            c => c,
        });
        let perfect = EntryWords { encoding: Encoding::Perfect, words: b.occupied_words() };
        let (ri, ro) = reference::mismatches(&a, &b, Some((&mask, level)));
        let cost = LevelCost { inside: 0.9, outside: 0.1 };
        let full = graspmatch_core::MismatchCounts { inside: ri, outside: ro };
        let bound = cost.distance(full) * frac;
        for k in [Kernel::detect(), Kernel::portable()] {
            let c = k.counts(a.words(), perfect, Some(mask.level(level)));
            prop_assert_eq!((c.inside, c.outside), (ri, ro));
            prop_assert_eq!(k.counts(a.words(), perfect, None).total(), ri + ro);
            let got = k.counts_bounded(a.words(), perfect, Some(mask.level(level)), cost, bound);
            prop_assert_eq!(got, (cost.distance(full) <= bound).then_some(full));
            let mut totals = Vec::new();
            let two: Vec<u64> = b.occupied_words().iter().chain(b.occupied_words()).copied().collect();
            k.totals_each(a.words(), EntryWords { encoding: Encoding::Perfect, words: &two }, &mut totals);
            prop_assert_eq!(totals, vec![ri + ro; 2]);
        }
    }

    #[test]
    fn batch_kernels_equal_reference(level in 0usize..4, ka in kind(), sa: u64,
        entries in prop::collection::vec((kind(), any::<u64>()), 0..12)) {
        let (spec, _) = zhang();
        let n = spec.levels()[level];
        let q = grid(n, ka, sa);
        let es: Vec<_> = entries.iter().map(|&(k, s)| grid(n, k, s)).collect();
        let words: Vec<u64> = es.iter().flat_map(|g| g.words().iter().copied()).collect();
        let want: Vec<u32> = es.iter().map(|e| {
            let (i, o) = reference::mismatches(&q, e, None);
            i + o
        }).collect();
        let (_, mask) = zhang();
        let split: Vec<(u32, u32)> = es.iter().map(|e| reference::mismatches(&q, e, Some((&mask, level)))).collect();
        // The same entries with every unknown cell made empty, as occupied bits only.
        let known: Vec<TriGrid> = es.iter().map(|e| TriGrid::from_fn(n, |i, j, kk| match e.get(i, j, kk) {
            Cell::Unknown => Cell::Empty,
            c => c,
        })).collect();
        let occ: Vec<u64> = known.iter().flat_map(|g| g.occupied_words().iter().copied()).collect();
        let known_split: Vec<(u32, u32)> = known.iter().map(|e| reference::mismatches(&q, e, Some((&mask, level)))).collect();
        for k in [Kernel::detect(), Kernel::portable()] {
            let mut got = vec![7];
            k.totals_each(q.words(), words.as_slice().into(), &mut got);
            prop_assert_eq!(&got, &want);
            let mut counts = Vec::new();
            k.counts_each(q.words(), words.as_slice().into(), Some(mask.level(level)), &mut counts);
            let got: Vec<(u32, u32)> = counts.iter().map(|c| (c.inside, c.outside)).collect();
            prop_assert_eq!(&got, &split);
            let perfect = EntryWords { encoding: Encoding::Perfect, words: &occ };
            k.counts_each(q.words(), perfect, Some(mask.level(level)), &mut counts);
            let got: Vec<(u32, u32)> = counts.iter().map(|c| (c.inside, c.outside)).collect();
            prop_assert_eq!(&got, &known_split);
        }
    }

    #[test]
    fn bounded_kernel_is_exact(level in 0usize..4, ka in kind(), kb in kind(), sa: u64, sb: u64, frac in 0.0..1.5f64) {
        let (spec, mask) = zhang();
        let n = spec.levels()[level];
        let (a, b) = (grid(n, ka, sa), grid(n, kb, sb));
        let cost = LevelCost { inside: 0.9, outside: 0.1 };
        let full = Kernel::detect().counts(a.words(), b.words(), Some(mask.level(level)));
        let bound = cost.distance(full) * frac;
        for k in [Kernel::detect(), Kernel::portable()] {
            let got = k.counts_bounded(a.words(), b.words(), Some(mask.level(level)), cost, bound);
            if cost.distance(full) <= bound {
                prop_assert_eq!(got, Some(full));
            } else {
                prop_assert_eq!(got, None);
            }
        }
    }

    #[test]
    fn pyramid_equals_reference(k in kind(), seed: u64, small in any::<bool>()) {
        let spec = if small { GridSpec::new(0.1, vec![12, 7, 5, 3]).expect("spec") } else { GridSpec::zhang2011() };
        let g = grid(spec.finest(), k, seed);
        let p = Pyramid::from_finest(&spec, g.clone()).expect("shape");
        for level in 1..spec.level_count() {
            prop_assert_eq!(p.level(level), &reference::downsample(&spec, &g, level));
            prop_assert_eq!(&downsample(&g, spec.levels()[level]), p.level(level));
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn bit_parallel_downsampling_equals_cellwise(n_f in 2usize..90, frac in 0.05f64..0.95, k in kind(), seed: u64) {
        let n_c = ((n_f as f64 * frac) as usize).clamp(1, n_f - 1);
        let g = grid(n_f, k, seed);
        prop_assert_eq!(downsample(&g, n_c), graspmatch_core::pyramid::downsample_cellwise(&g, n_c));
    }
}

/// A small random matching setup on a 12/7/5/3 grid.
fn small_setup(db_kinds: &[(Kind, u64, bool)], config: &MatchConfig) -> GridDatabase {
    let spec = config.spec().expect("spec");
    let mut db = GridDatabase::new(spec.clone());
    for &(k, s, good) in db_kinds {
        db.push(
            &Pyramid::from_finest(&spec, grid(spec.finest(), k, s)).expect("shape"),
            if good { 1.0 } else { 0.0 },
        )
        .expect("push");
    }
    db
}

fn small_config(
    keeps: [usize; 4],
    limits: [f64; 4],
    running: bool,
    rank_level: bool,
) -> MatchConfig {
    let mut c = MatchConfig::zhang2011();
    c.side_m = 0.1;
    for (i, (l, n)) in c.levels.iter_mut().zip([12, 7, 5, 3]).enumerate() {
        l.cells = n;
        l.keep = keeps[i];
        l.limit = limits[i];
    }
    if running {
        c.limit_applies_to = graspmatch_core::LimitTarget::RunningDistance;
    }
    if rank_level {
        c.rank_by = graspmatch_core::RankBy::LevelDistance;
    }
    c
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn matcher_equals_reference(
        entries in prop::collection::vec((kind(), any::<u64>(), any::<bool>()), 1..40),
        qk in kind(), qs: u64,
        keeps in [1usize..30, 1usize..30, 1usize..30, 1usize..30],
        limits in [0.0..800.0f64, 0.0..200.0f64, 0.0..100.0f64, 0.0..40.0f64],
        running: bool, rank_level: bool,
        sharp in prop::option::of(0.05..50.0f64),
        coarsest in 0u8..3,
    ) {
        let mut config = small_config(keeps, limits, running, rank_level);
        // The coarsest level as the presets have it (a plain count, pruned by counting), or
        // gripper-weighted, or weightless (both pruned the general way).
        match coarsest {
            1 => config.levels[3].gripper_weighted = true,
            2 => config.levels[3].weight = 0.0,
            _ => {}
        }
        if let Some(scale) = sharp {
            config.neighbour_weight = graspmatch_core::NeighbourWeight::Exponential { scale };
        }
        let db = small_setup(&entries, &config);
        let view = db.view();
        let m = Matcher::new(view.clone(), config.clone(), &Gripper::pr2()).expect("matcher");
        let spec = config.spec().expect("spec");
        let q = Pyramid::from_finest(&spec, grid(12, qk, qs)).expect("shape");
        prop_assert_eq!(m.pruned_pool(&q), reference::pruned(&config, m.mask(), &view, q.levels()));
        let k = keeps[0];
        prop_assert_eq!(m.exhaustive_pool(&q, k), reference::exhaustive(&config, m.mask(), &view, q.levels(), k));
        for mode in [MatchMode::Pruned, MatchMode::Exhaustive] {
            let e = m.evaluate_with(&q, mode).expect("eval");
            prop_assert!((0.0..=1.0).contains(&e.score));
            if !e.neighbours.is_empty() {
                let pool: Vec<(f64, f32)> = e.neighbours.iter().map(|n| (n.distance, n.label)).collect();
                let want = match sharp {
                    None => reference::score(&pool),
                    Some(scale) => reference::score_exponential(&pool, scale),
                };
                prop_assert!((e.score - want).abs() < 1e-12);
                // The nearest neighbour weighs 1, none more, and no farther one more than a
                // nearer one (the pool is in rank order, which need not be by distance).
                let nearest = e.neighbours.iter().map(|n| n.distance).fold(f64::INFINITY, f64::min);
                for a in &e.neighbours {
                    prop_assert!((0.0..=1.0).contains(&a.weight));
                    if a.distance == nearest {
                        prop_assert_eq!(a.weight, 1.0);
                    }
                    for b in &e.neighbours {
                        if a.distance < b.distance {
                            prop_assert!(a.weight >= b.weight);
                        }
                    }
                }
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn flips_equal_the_cellwise_reference(n in 1usize..70, k in kind(), seed: u64, fy: bool, fz: bool) {
        let g = grid(n, k, seed);
        let want = TriGrid::from_fn(n, |i, j, kk| {
            g.get(i, if fy { n - 1 - j } else { j }, if fz { n - 1 - kk } else { kk })
        });
        let got = g.flipped(fy, fz);
        prop_assert_eq!(&got, &want);
        prop_assert_eq!(got.flipped(fy, fz), g.clone());
        prop_assert_eq!(got.count_occupied(), g.count_occupied());
        prop_assert_eq!(got.count_empty(), g.count_empty());
    }

    /// With symmetric copies, every entry stands at the nearest of its distances to the
    /// copies: exhaustively, the k nearest by that distance (the plain reference over all
    /// entries); pruned, the pairs of entry and copy pruned together.
    #[test]
    fn symmetric_matching_equals_the_reference(
        entries in prop::collection::vec((kind(), any::<u64>(), any::<bool>()), 1..30),
        qk in kind(), qs: u64, k in 1usize..12, half_turn_only: bool,
        keeps in [1usize..30, 1usize..30, 1usize..30, 1usize..30],
        limits in [0.0..800.0f64, 0.0..200.0f64, 0.0..100.0f64, 0.0..40.0f64],
        running: bool, rank_level: bool,
    ) {
        let mut config = small_config(keeps, limits, running, rank_level);
        config.levels[0].keep = k;
        config.symmetry = if half_turn_only {
            graspmatch_core::Symmetry::HalfTurn
        } else {
            graspmatch_core::Symmetry::HalfTurnAndMirrors
        };
        let db = small_setup(&entries, &config);
        let view = db.view();
        let m = Matcher::new(view.clone(), config.clone(), &Gripper::pr2()).expect("matcher");
        let spec = config.spec().expect("spec");
        let q = Pyramid::from_finest(&spec, grid(12, qk, qs)).expect("shape");
        let copies: Vec<Vec<TriGrid>> = config
            .symmetry
            .flips()
            .iter()
            .map(|&(fy, fz)| q.levels().iter().map(|g| g.flipped(fy, fz)).collect())
            .collect();
        let mut want: Vec<(u32, f64)> = (0..view.len())
            .map(|e| {
                let d = copies
                    .iter()
                    .map(|c| reference::total_distance(&config, m.mask(), &view, c, e))
                    .fold(f64::INFINITY, f64::min);
                (e as u32, d)
            })
            .collect();
        want.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
        want.truncate(k);
        let e = m.evaluate_with(&q, MatchMode::Exhaustive).expect("eval");
        if !q.finest().is_all_unknown() {
            let got: Vec<(u32, f64)> = e.neighbours.iter().map(|n| (n.entry, n.distance)).collect();
            prop_assert_eq!(got.len(), want.len());
            for (g, w) in got.iter().zip(&want) {
                prop_assert_eq!(g.0, w.0);
                prop_assert!((g.1 - w.1).abs() < 1e-9);
            }
            // Pruned: the (entry, copy) pairs share the keep counts (the reference).
            let union = reference::pruned_copies(&config, m.mask(), &view, &copies);
            let e = m.evaluate_with(&q, MatchMode::Pruned).expect("eval");
            let got: Vec<(u32, f64)> = e.neighbours.iter().map(|n| (n.entry, n.distance)).collect();
            prop_assert_eq!(got.len(), union.len());
            for (g, w) in got.iter().zip(&union) {
                prop_assert_eq!(g.0, w.0);
                prop_assert!((g.1 - w.1).abs() < 1e-9);
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn collision_veto_equals_the_cellwise_test(k in kind(), seed: u64, sparse in 0usize..4, need in 1u32..6) {
        let mut config = MatchConfig::zhang2011();
        config.collision_veto = true;
        config.collision_veto_cells = need;
        let spec = config.spec().expect("spec");
        let n = spec.finest();
        let mut g = grid(n, k, seed);
        // Sparse grids too, so that both verdicts are drawn often.
        if sparse > 0 {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            g = TriGrid::from_fn(n, |_, _, _| {
                if rng.random_bool(0.0002 * sparse as f64) { Cell::Occupied } else { Cell::Empty }
            });
        }
        let boxes = Gripper::pr2().boxes();
        let mut hits = 0u32;
        for kk in 0..n {
            for j in 0..n {
                for i in 0..n {
                    hits += u32::from(g.get(i, j, kk) == Cell::Occupied
                        && boxes.body_contains(spec.cell_centre(0, [i, j, kk])));
                }
            }
        }
        let want = hits >= need;
        let mut db = GridDatabase::new(spec.clone());
        db.push(&Pyramid::from_finest(&spec, TriGrid::empty(n)).expect("shape"), 1.0).expect("push");
        let m = Matcher::new(db.view(), config, &Gripper::pr2()).expect("matcher");
        let q = Pyramid::from_finest(&spec, g).expect("shape");
        prop_assert_eq!(m.collides(&q), want);
        let e = m.evaluate_with(&q, MatchMode::Exhaustive).expect("eval");
        if want {
            prop_assert_eq!((e.status, e.score), (graspmatch_core::Status::Collides, 0.0));
        } else {
            prop_assert!(e.status != graspmatch_core::Status::Collides);
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    /// Leaving a range of entries out (the leave-one-out protocols) gives the pool of a
    /// database without them, pruned and exhaustive, with or without symmetric copies.
    #[test]
    fn excluding_entries_equals_a_database_without_them(
        entries in prop::collection::vec((kind(), any::<u64>(), any::<bool>()), 2..30),
        qk in kind(), qs: u64, from in 0usize..30, len in 0usize..12,
        keeps in [1usize..30, 1usize..30, 1usize..30, 1usize..30],
        symmetric: bool,
    ) {
        let mut config = small_config(keeps, [800.0, 200.0, 100.0, 40.0], false, false);
        if symmetric {
            config.symmetry = graspmatch_core::Symmetry::HalfTurnAndMirrors;
        }
        let (a, b) = (from.min(entries.len()), (from + len).min(entries.len()));
        let db = small_setup(&entries, &config);
        let kept: Vec<_> = entries[..a].iter().chain(&entries[b..]).copied().collect();
        let spec = config.spec().expect("spec");
        let q = Pyramid::from_finest(&spec, grid(12, qk, qs)).expect("shape");
        let m = Matcher::new(db.view(), config.clone(), &Gripper::pr2()).expect("matcher");
        let back = |e: u32| if (e as usize) < a { e } else { e + (b - a) as u32 };
        for mode in [MatchMode::Pruned, MatchMode::Exhaustive] {
            let got = m.evaluate_excluding(&q, mode, a as u32..b as u32).expect("eval");
            if kept.is_empty() {
                prop_assert!(got.neighbours.is_empty());
                continue;
            }
            let small = small_setup(&kept, &config);
            let ms = Matcher::new(small.view(), config.clone(), &Gripper::pr2()).expect("matcher");
            let want = ms.evaluate_with(&q, mode).expect("eval");
            let got: Vec<(u32, f64)> = got.neighbours.iter().map(|n| (n.entry, n.distance)).collect();
            let want: Vec<(u32, f64)> = want.neighbours.iter().map(|n| (back(n.entry), n.distance)).collect();
            prop_assert_eq!(got, want);
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(32))]

    /// `evaluate_many` in exhaustive mode scans the database once for a group of queries:
    /// every evaluation equals the query's own scan, and its pool the reference's, with or
    /// without symmetric copies, the collision veto on or off, and groups of any size
    /// (queries with no known cell are scored without a scan among the others).
    #[test]
    fn exhaustive_groups_equal_one_scan_a_query(
        entries in prop::collection::vec((kind(), any::<u64>(), any::<bool>()), 1..30),
        queries in prop::collection::vec((kind(), any::<u64>(), any::<bool>()), 1..20),
        keeps in [1usize..30, 1usize..30, 1usize..30, 1usize..30],
        symmetric: bool, veto: bool,
    ) {
        let mut config = small_config(keeps, [800.0, 200.0, 100.0, 40.0], false, false);
        if symmetric {
            config.symmetry = graspmatch_core::Symmetry::HalfTurnAndMirrors;
        }
        config.collision_veto = veto;
        let db = small_setup(&entries, &config);
        let view = db.view();
        let m = Matcher::new(view.clone(), config.clone(), &Gripper::pr2()).expect("matcher");
        let spec = config.spec().expect("spec");
        let qs: Vec<Pyramid> = queries
            .iter()
            .map(|&(k, s, unknown)| {
                let g = if unknown { TriGrid::unknown(12) } else { grid(12, k, s) };
                Pyramid::from_finest(&spec, g).expect("shape")
            })
            .collect();
        let many = m.evaluate_many(&qs, MatchMode::Exhaustive).expect("eval");
        prop_assert_eq!(many.len(), qs.len());
        for (q, got) in qs.iter().zip(&many) {
            let one = m.evaluate_with(q, MatchMode::Exhaustive).expect("eval");
            prop_assert_eq!(got, &one);
            if !symmetric && got.status == graspmatch_core::Status::Matched {
                let k = config.neighbours();
                let want = reference::exhaustive(&config, m.mask(), &view, q.levels(), k);
                let pool: Vec<(u32, f64)> = got.neighbours.iter().map(|n| (n.entry, n.distance)).collect();
                prop_assert_eq!(pool, want);
            }
        }
    }
}
