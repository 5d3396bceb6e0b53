//! The coarse index: matching with it gives the pools of matching without it, whatever the
//! database, the query, the copies, the limits, the keep counts and the entries left out;
//! an index read back from its parts is the same index, and a wrong one is refused.

use graspmatch_core::index::Node;
use graspmatch_core::{
    Cell, CoarseIndex, GridDatabase, Gripper, MatchConfig, MatchMode, Matcher, Pyramid, TriGrid,
};
use proptest::prelude::*;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A 12/7/5/3 grid of blobs around a random centre: databases whose coarse grids cluster,
/// with unknown cells when `unknown` (a database of `Encoding::Tri`).
fn blob(seed: u64, unknown: bool) -> TriGrid {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let c = [
        rng.random_range(2.0..10.0),
        rng.random_range(2.0..10.0),
        rng.random_range(2.0..10.0f64),
    ];
    let r: f64 = rng.random_range(1.0..6.0);
    TriGrid::from_fn(12, |i, j, k| {
        let d = ((i as f64 - c[0]).powi(2) + (j as f64 - c[1]).powi(2) + (k as f64 - c[2]).powi(2))
            .sqrt();
        if unknown && rng.random_bool(0.1) {
            Cell::Unknown
        } else if d < r {
            Cell::Occupied
        } else {
            Cell::Empty
        }
    })
}

fn config(keeps: [usize; 4], limits: [f64; 4], symmetric: bool, running: bool) -> MatchConfig {
    let mut c = MatchConfig::zhang2011();
    c.side_m = 0.1;
    for (i, (l, n)) in c.levels.iter_mut().zip([12, 7, 5, 3]).enumerate() {
        l.cells = n;
        l.keep = keeps[i];
        l.limit = limits[i];
    }
    if symmetric {
        c.symmetry = graspmatch_core::Symmetry::HalfTurnAndMirrors;
    }
    if running {
        c.limit_applies_to = graspmatch_core::LimitTarget::RunningDistance;
    }
    c
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(96))]

    #[test]
    fn indexed_matching_equals_the_full_scan(
        seeds in prop::collection::vec(0u64..40, 1..90),
        unknown: bool, leaf in 1usize..8,
        query_seed: u64, hide in 0.0..0.8f64,
        keeps in [1usize..20, 1usize..40, 1usize..60, 1usize..120],
        limits in [0.0..800.0f64, 0.0..200.0f64, 0.0..60.0f64, 0.0..27.0f64],
        symmetric: bool, running: bool,
        from in 0u32..90, len in 0u32..20,
    ) {
        let config = config(keeps, limits, symmetric, running);
        let spec = config.spec().expect("spec");
        // Seeds repeat (0..40), so the database holds identical grids: ties and leaves that
        // cannot be split.
        let mut db = GridDatabase::new(spec.clone());
        for (i, &s) in seeds.iter().enumerate() {
            let p = Pyramid::from_finest(&spec, blob(s, unknown)).expect("shape");
            db.push(&p, (i % 2) as f32).expect("push");
        }
        let plain = db.view();
        let index = CoarseIndex::build_with_leaf(&plain, leaf);
        prop_assert_eq!(index.len(), plain.len());
        let indexed = plain.clone().with_index(&index).expect("fits");
        let gripper = Gripper::pr2();
        let a = Matcher::new(plain, config.clone(), &gripper).expect("matcher");
        let b = Matcher::new(indexed, config, &gripper).expect("matcher");
        // A query seen in part: some cells hidden.
        let mut rng = ChaCha8Rng::seed_from_u64(query_seed);
        let seen = blob(query_seed % 50, false);
        let q = TriGrid::from_fn(12, |i, j, k| if rng.random_bool(hide) { Cell::Unknown } else { seen.get(i, j, k) });
        let q = Pyramid::from_finest(&spec, q).expect("shape");
        let excluded = from..from + len;
        prop_assert_eq!(
            b.pruned_pool_excluding(&q, excluded.clone()),
            a.pruned_pool_excluding(&q, excluded.clone())
        );
        let (ea, eb) = (
            a.evaluate_excluding(&q, MatchMode::Pruned, excluded.clone()).expect("eval"),
            b.evaluate_excluding(&q, MatchMode::Pruned, excluded).expect("eval"),
        );
        prop_assert_eq!(ea, eb);
    }

    #[test]
    fn an_index_read_back_is_the_same(seeds in prop::collection::vec(0u64..1000, 1..80), leaf in 1usize..6) {
        let spec = config([1; 4], [1.0; 4], false, false).spec().expect("spec");
        let mut db = GridDatabase::new(spec.clone());
        for &s in &seeds {
            db.push(&Pyramid::from_finest(&spec, blob(s, false)).expect("shape"), 1.0).expect("push");
        }
        let view = db.view();
        let index = CoarseIndex::build_with_leaf(&view, leaf);
        let again = CoarseIndex::from_parts(&view, index.order().to_vec(), index.nodes().to_vec()).expect("valid");
        prop_assert_eq!(&again, &index);
        prop_assert_eq!(CoarseIndex::build_with_leaf(&view, leaf), index);
    }
}

fn small_db(count: u64) -> GridDatabase {
    let spec = config([1; 4], [1.0; 4], false, false).spec().expect("spec");
    let mut db = GridDatabase::new(spec.clone());
    for s in 0..count {
        db.push(
            &Pyramid::from_finest(&spec, blob(s, false)).expect("shape"),
            1.0,
        )
        .expect("push");
    }
    db
}

#[test]
fn broken_parts_are_refused() {
    let db = small_db(30);
    let view = db.view();
    let index = CoarseIndex::build_with_leaf(&view, 2);
    let (order, nodes) = (index.order().to_vec(), index.nodes().to_vec());
    let mut twice = order.clone();
    twice[1] = twice[0];
    assert!(CoarseIndex::from_parts(&view, twice, nodes.clone()).is_err());
    let mut past = order.clone();
    past[0] = 30;
    assert!(CoarseIndex::from_parts(&view, past, nodes.clone()).is_err());
    assert!(CoarseIndex::from_parts(&view, order[1..].to_vec(), nodes.clone()).is_err());
    assert!(CoarseIndex::from_parts(&view, order.clone(), Vec::new()).is_err());
    // A child that does not split its parent's range, a loop, a child past the end.
    let mut uneven = nodes.clone();
    let l = uneven[0].left as usize;
    uneven[l].end += 1;
    assert!(CoarseIndex::from_parts(&view, order.clone(), uneven).is_err());
    let mut looped = nodes.clone();
    looped[0].left = 0;
    assert!(CoarseIndex::from_parts(&view, order.clone(), looped).is_err());
    let mut far = nodes.clone();
    far[0].right = nodes.len() as u32;
    assert!(CoarseIndex::from_parts(&view, order.clone(), far).is_err());
    let orphan: Vec<Node> = nodes
        .iter()
        .copied()
        .chain([Node {
            start: 0,
            end: 0,
            left: u32::MAX,
            right: u32::MAX,
        }])
        .collect();
    assert!(CoarseIndex::from_parts(&view, order.clone(), orphan).is_err());
    assert!(CoarseIndex::from_parts(&view, order, nodes).is_ok());
}

#[test]
fn an_index_of_other_grids_does_not_attach() {
    let (a, b) = (small_db(30), small_db(31));
    let index = CoarseIndex::build(&a.view());
    assert!(b.view().with_index(&index).is_err());
    let b30 = b.prefix_view(30);
    assert!(b30.clone().with_index(&index).is_ok(), "the same grids");
    let mut c = GridDatabase::new(a.spec().clone());
    for e in (0..30).rev() {
        let p = a.view().pyramid(e).expect("pyramid");
        c.push(&p, 1.0).expect("push");
    }
    assert!(
        c.view().with_index(&index).is_err(),
        "same grids, other order"
    );
}
