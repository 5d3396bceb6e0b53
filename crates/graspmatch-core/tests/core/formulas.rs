//! Each of the paper's formulas against a hand-computed expectation.

use graspmatch_core::score::{graspable_score, neighbour_weights};
use graspmatch_core::{
    Cell, GridDatabase, Gripper, GripperMask, Kernel, MatchConfig, MatchMode, Matcher, Pyramid,
    Status, TriGrid,
};

fn spec_and_mask() -> (graspmatch_core::GridSpec, GripperMask) {
    let spec = MatchConfig::zhang2011().spec().expect("preset is valid");
    let mask = GripperMask::new(&spec, &Gripper::pr2());
    (spec, mask)
}

/// Linear index of a cell whose centre is at the grasp centre region (inside the gripper).
fn centre_cell(n: usize) -> usize {
    let c = n / 2;
    c + n * (c + n * c)
}

#[test]
fn cell_distance_counts_only_occupied_against_empty() {
    // p = 1 for occupied/empty and empty/occupied, 0 whenever either side is unknown or
    // both agree. Four cells, one of each interesting pair, plus agreements.
    let n = 5;
    let mut q = TriGrid::unknown(n);
    let mut e = TriGrid::unknown(n);
    let pairs = [
        (Cell::Occupied, Cell::Empty),    // 1
        (Cell::Empty, Cell::Occupied),    // 1
        (Cell::Unknown, Cell::Occupied),  // 0
        (Cell::Occupied, Cell::Unknown),  // 0
        (Cell::Empty, Cell::Empty),       // 0
        (Cell::Occupied, Cell::Occupied), // 0
        (Cell::Unknown, Cell::Unknown),   // 0
    ];
    for (idx, (a, b)) in pairs.iter().enumerate() {
        q.set_linear(idx, *a);
        e.set_linear(idx, *b);
    }
    let c = Kernel::detect().counts(q.words(), e.words(), None);
    assert_eq!(c.total(), 2);
    let c = Kernel::portable().counts(q.words(), e.words(), None);
    assert_eq!(c.total(), 2);
}

#[test]
fn gripper_weight_is_nine_tenths_inside_one_tenth_outside() {
    // One mismatch inside the gripper volume (the grasp centre) and three in a corner of the
    // cube, far from the gripper: b = 0.9 * 1 + 0.1 * 3 = 1.2 at a gripper-weighted level.
    let config = MatchConfig::zhang2011();
    let (spec, mask) = spec_and_mask();
    let n = spec.finest();
    let mut q = TriGrid::unknown(n);
    let mut e = TriGrid::unknown(n);
    let inside = centre_cell(n);
    assert!(mask.contains(0, inside));
    for idx in [inside, 0, 1, 2] {
        q.set_linear(idx, Cell::Occupied);
        e.set_linear(idx, Cell::Empty);
    }
    assert!(!mask.contains(0, 0) && !mask.contains(0, 1) && !mask.contains(0, 2));
    let mut db = GridDatabase::new(spec.clone());
    let ep = Pyramid::from_levels(
        &spec,
        vec![
            e.clone(),
            TriGrid::unknown(25),
            TriGrid::unknown(10),
            TriGrid::unknown(5),
        ],
    )
    .expect("shapes");
    db.push(&ep, 1.0).expect("push");
    let qp = Pyramid::from_levels(
        &spec,
        vec![
            q,
            TriGrid::unknown(25),
            TriGrid::unknown(10),
            TriGrid::unknown(5),
        ],
    )
    .expect("shapes");
    let m = Matcher::new(db.view(), config, &Gripper::pr2()).expect("matcher");
    let b = m.level_distance(&qp, 0, 0);
    assert!((b - 1.2).abs() < 1e-12, "b = {b}");
    // d = w_40 * b_40 = 0.681 * 1.2 (the other levels are unknown).
    let d = m.total_distance(&qp, 0);
    assert!((d - 0.681 * 1.2).abs() < 1e-12, "d = {d}");
}

#[test]
fn coarse_levels_weigh_every_cell_one() {
    // At the 10-cell level (not gripper-weighted) a mismatch in the gripper counts 1.
    let (spec, mask) = spec_and_mask();
    let mut q = TriGrid::unknown(10);
    let mut e = TriGrid::unknown(10);
    let inside = centre_cell(10);
    assert!(mask.contains(2, inside));
    q.set_linear(inside, Cell::Empty);
    e.set_linear(inside, Cell::Occupied);
    q.set_linear(0, Cell::Empty);
    e.set_linear(0, Cell::Occupied);
    let levels = |g10: TriGrid| {
        vec![
            TriGrid::unknown(40),
            TriGrid::unknown(25),
            g10,
            TriGrid::unknown(5),
        ]
    };
    let mut db = GridDatabase::new(spec.clone());
    db.push(
        &Pyramid::from_levels(&spec, levels(e)).expect("shapes"),
        0.0,
    )
    .expect("push");
    let m = Matcher::new(db.view(), MatchConfig::zhang2011(), &Gripper::pr2()).expect("matcher");
    let qp = Pyramid::from_levels(&spec, levels(q)).expect("shapes");
    assert_eq!(m.level_distance(&qp, 0, 2), 2.0);
    assert!((m.total_distance(&qp, 0) - 0.043 * 2.0).abs() < 1e-12);
}

#[test]
fn level_weights_are_the_papers() {
    let c = MatchConfig::zhang2011();
    let w: Vec<f64> = c.levels.iter().map(|l| l.weight).collect();
    assert_eq!(w, vec![0.681, 0.266, 0.043, 0.010]);
    // 0.681 = 40² / (40² + 25² + 10² + 5²), rounded: the weight of the 40-cell level.
    let sq: f64 = [40.0f64, 25.0, 10.0, 5.0].iter().map(|n| n * n).sum();
    for (l, n) in c.levels.iter().zip([40.0f64, 25.0, 10.0, 5.0]) {
        assert!((l.weight - n * n / sq).abs() < 1e-3, "level {n}");
    }
    let keep: Vec<usize> = c.levels.iter().map(|l| l.keep).collect();
    assert_eq!(keep, vec![100, 1000, 2000, 4000]);
    let limits: Vec<f64> = c.levels.iter().map(|l| l.limit).collect();
    assert_eq!(limits, vec![1000.0, 250.0, 27.0, 9.0]);
}

#[test]
fn neighbour_weight_formula() {
    // d = 2, 3, 6: dmin 2, dmax 6. w = (1 - (d-2)/4)² = 1, 0.5625, 0.
    let w = neighbour_weights(&[2.0, 3.0, 6.0]);
    assert_eq!(w, vec![1.0, 0.5625, 0.0]);
    // dmax = dmin: everyone weighs 1.
    assert_eq!(neighbour_weights(&[4.0, 4.0]), vec![1.0, 1.0]);
    assert_eq!(neighbour_weights(&[7.5]), vec![1.0]);
}

#[test]
fn exponential_neighbour_weight_formula() {
    use graspmatch_core::NeighbourWeight;
    // d = 2, 4, 12 with scale 2: w = exp(0), exp(-1), exp(-5), whatever the spread.
    let w = NeighbourWeight::Exponential { scale: 2.0 }.weights(&[2.0, 4.0, 12.0]);
    let want = [1.0, (-1.0f64).exp(), (-5.0f64).exp()];
    for (a, b) in w.iter().zip(want) {
        assert!((a - b).abs() < 1e-15, "{w:?}");
    }
    // The paper's variant is eq. 3.
    assert_eq!(
        NeighbourWeight::Paper.weights(&[2.0, 3.0, 6.0]),
        neighbour_weights(&[2.0, 3.0, 6.0])
    );
    assert!(NeighbourWeight::Paper.weights(&[]).is_empty());
}

#[test]
fn score_formula() {
    // Labels 1, 0, 1 with weights 1, 0.5625, 0: S = (1 + 0 + 0) / 1.5625 = 0.64.
    let s = graspable_score([(1.0, 1.0), (0.5625, 0.0), (0.0, 1.0)]).expect("non-empty");
    assert!((s - 0.64).abs() < 1e-12);
    assert_eq!(graspable_score(std::iter::empty()), None);
    // All good → 1, all bad → 0.
    assert_eq!(graspable_score([(0.3, 1.0), (1.0, 1.0)]), Some(1.0));
    assert_eq!(graspable_score([(0.3, 0.0), (1.0, 0.0)]), Some(0.0));
}

fn pyramid(spec: &graspmatch_core::GridSpec, g: TriGrid) -> Pyramid {
    Pyramid::from_finest(spec, g).expect("shape")
}

#[test]
fn all_unknown_query_scores_half_without_matching() {
    let (spec, _) = spec_and_mask();
    let mut db = GridDatabase::new(spec.clone());
    db.push(&pyramid(&spec, TriGrid::empty(40)), 1.0)
        .expect("push");
    let m = Matcher::new(db.view(), MatchConfig::zhang2011(), &Gripper::pr2()).expect("matcher");
    for mode in [MatchMode::Pruned, MatchMode::Exhaustive] {
        let e = m
            .evaluate_with(&pyramid(&spec, TriGrid::unknown(40)), mode)
            .expect("eval");
        assert_eq!(e.status, Status::AllUnknown);
        assert_eq!(e.score, 0.5);
        assert_eq!(e.known_fraction, 0.0);
        assert!(e.neighbours.is_empty());
    }
}

#[test]
fn nothing_within_limits_scores_half() {
    // Database: all occupied. Query: all empty. At the 5-cell level b = 125 > 9.
    let (spec, _) = spec_and_mask();
    let full = TriGrid::from_fn(40, |_, _, _| Cell::Occupied);
    let mut db = GridDatabase::new(spec.clone());
    db.push(&pyramid(&spec, full), 1.0).expect("push");
    let m = Matcher::new(db.view(), MatchConfig::zhang2011(), &Gripper::pr2()).expect("matcher");
    let e = m
        .evaluate(&pyramid(&spec, TriGrid::empty(40)))
        .expect("eval");
    assert_eq!(e.status, Status::NoMatch);
    assert_eq!(e.score, 0.5);
    assert_eq!(e.known_fraction, 1.0);
    // Exhaustive mode has no limits: it matches and scores the one entry.
    let e = m
        .evaluate_with(&pyramid(&spec, TriGrid::empty(40)), MatchMode::Exhaustive)
        .expect("eval");
    assert_eq!(e.status, Status::Matched);
    assert_eq!(e.score, 1.0);
}

#[test]
fn score_of_three_neighbours_end_to_end() {
    // Query: the slab z < 0 (occupied) and empty above. Entries: the same slab (good, d=0),
    // a slab one fine cell higher (bad), and the empty grid (good, far).
    let (spec, _) = spec_and_mask();
    let slab = |top: usize| {
        TriGrid::from_fn(
            40,
            |_, _, k| if k < top { Cell::Occupied } else { Cell::Empty },
        )
    };
    let mut db = GridDatabase::new(spec.clone());
    db.push(&pyramid(&spec, slab(20)), 1.0).expect("push");
    db.push(&pyramid(&spec, slab(21)), 0.0).expect("push");
    db.push(&pyramid(&spec, slab(19)), 1.0).expect("push");
    let config = MatchConfig::zhang2011();
    let m = Matcher::new(db.view(), config, &Gripper::pr2()).expect("matcher");
    let q = pyramid(&spec, slab(20));
    let e = m.evaluate_with(&q, MatchMode::Exhaustive).expect("eval");
    assert_eq!(e.status, Status::Matched);
    let ids: Vec<u32> = e.neighbours.iter().map(|n| n.entry).collect();
    assert_eq!(ids[0], 0);
    assert_eq!(e.neighbours[0].distance, 0.0);
    // The hand computation from the distances the matcher reports:
    let d: Vec<f64> = e.neighbours.iter().map(|n| n.distance).collect();
    let labels: Vec<f64> = e.neighbours.iter().map(|n| n.label as f64).collect();
    let (dmin, dmax) = (d[0], d[2]);
    let w: Vec<f64> = d
        .iter()
        .map(|x| (1.0 - (x - dmin) / (dmax - dmin)).powi(2))
        .collect();
    let s = (0..3).map(|i| w[i] * labels[i]).sum::<f64>() / w.iter().sum::<f64>();
    assert!((e.score - s).abs() < 1e-12);
    // Slab at 21 vs query at 20: one layer of 40×40 = 1600 fine cells mismatch at level 40.
    let m40 = m.level_distance(&q, 1, 0);
    let layer_in = m.mask().count(0); // sanity: the mask is non-empty
    assert!(layer_in > 0);
    assert!(m40 > 0.1 * 1600.0 - 1e-9 && m40 < 0.9 * 1600.0 + 1e-9);
}

#[test]
fn pruning_limits_and_keeps_by_hand() {
    // Entries differ from the (all-empty) query only at the 5-cell level's corner cells:
    // entry e has e+7 occupied cells there (and nothing known at finer levels), so
    // b_5 = 7, 8, 9, 10, 11. The limit 9 drops the last two. With keep = 2 at the 5-cell
    // level only entries 0 and 1 go on; the unknown finer levels add nothing, so the pool is
    // entries 0, 1 with d = 0.010 * 7 and 0.010 * 8.
    let mut config = MatchConfig::zhang2011();
    config.levels[3].keep = 2;
    let spec = config.spec().expect("preset");
    let unknown = |n| TriGrid::unknown(n);
    let mut db = GridDatabase::new(spec.clone());
    for e in 0..5 {
        let mut g5 = TriGrid::empty(5);
        for idx in 0..(7 + e) {
            g5.set_linear(idx, Cell::Occupied);
        }
        let p = Pyramid::from_levels(&spec, vec![unknown(40), unknown(25), unknown(10), g5])
            .expect("shapes");
        db.push(&p, (e % 2) as f32).expect("push");
    }
    let m = Matcher::new(db.view(), config.clone(), &Gripper::pr2()).expect("matcher");
    let q = Pyramid::from_levels(
        &spec,
        vec![unknown(40), unknown(25), unknown(10), TriGrid::empty(5)],
    )
    .expect("shapes");
    let pool = m.pruned_pool(&q);
    assert_eq!(pool.len(), 2);
    assert_eq!(pool[0].0, 0);
    assert_eq!(pool[1].0, 1);
    assert!((pool[0].1 - 0.07).abs() < 1e-12 && (pool[1].1 - 0.08).abs() < 1e-12);
    // Score: weights 1 and 0, labels 0 and 1 → S = 0.
    let e = m.evaluate(&q).expect("eval");
    assert_eq!(e.score, 0.0);
    // Without the keep, three entries pass the limit (b = 7, 8, 9).
    config.levels[3].keep = 4000;
    let m = Matcher::new(db.view(), config, &Gripper::pr2()).expect("matcher");
    assert_eq!(
        m.pruned_pool(&q).iter().map(|p| p.0).collect::<Vec<_>>(),
        vec![0, 1, 2]
    );
}

#[test]
fn collision_veto_scores_zero_only_for_cells_in_a_finger_or_the_palm() {
    let (spec, _) = spec_and_mask();
    let n = spec.finest();
    let boxes = Gripper::pr2().boxes();
    let first = |f: &dyn Fn([f32; 3]) -> bool| {
        (0..n * n * n)
            .find(|&idx| f(spec.cell_centre(0, [idx % n, (idx / n) % n, idx / (n * n)])))
            .expect("such a cell")
    };
    let finger = first(&|c| boxes.fingers[1].contains(c) && boxes.body_contains(c));
    let palm = first(&|c| boxes.palm.contains(c) && boxes.body_contains(c));
    let closing = first(&|c| boxes.closing_region.contains(c));
    let mut db = GridDatabase::new(spec.clone());
    db.push(&pyramid(&spec, TriGrid::empty(n)), 1.0)
        .expect("push");
    let with_cell = |idx: usize| {
        let mut g = TriGrid::empty(n);
        g.set_linear(idx, Cell::Occupied);
        pyramid(&spec, g)
    };
    let veto = MatchConfig {
        collision_veto: true,
        collision_veto_cells: 1,
        ..MatchConfig::zhang2011()
    };
    let m = Matcher::new(db.view(), veto.clone(), &Gripper::pr2()).expect("matcher");
    for idx in [finger, palm] {
        let e = m.evaluate(&with_cell(idx)).expect("eval");
        assert_eq!((e.status, e.score), (Status::Collides, 0.0));
        assert!(e.neighbours.is_empty());
    }
    // Something between the fingers is what a grasp holds: matched as usual.
    let e = m.evaluate(&with_cell(closing)).expect("eval");
    assert_eq!((e.status, e.score), (Status::Matched, 1.0));
    // Needing 4 cells, one is let through (sensor noise) and four in the finger are not.
    let four = Matcher::new(
        db.view(),
        MatchConfig {
            collision_veto_cells: 4,
            ..veto
        },
        &Gripper::pr2(),
    )
    .expect("matcher");
    assert_eq!(
        four.evaluate(&with_cell(finger)).expect("eval").status,
        Status::Matched
    );
    let in_finger: Vec<usize> = (0..n * n * n)
        .filter(|&idx| {
            let c = spec.cell_centre(0, [idx % n, (idx / n) % n, idx / (n * n)]);
            boxes.fingers[0].contains(c) && boxes.body_contains(c)
        })
        .take(4)
        .collect();
    let mut g = TriGrid::empty(n);
    for &idx in &in_finger {
        g.set_linear(idx, Cell::Occupied);
    }
    let e = four.evaluate(&pyramid(&spec, g)).expect("eval");
    assert_eq!((e.status, e.score), (Status::Collides, 0.0));
    // Without the veto (the paper's matching) the finger cell is matched too.
    let plain = Matcher::new(db.view(), MatchConfig::zhang2011(), &Gripper::pr2()).expect("m");
    assert_eq!(
        plain.evaluate(&with_cell(finger)).expect("eval").status,
        Status::Matched
    );
}

#[test]
fn gripper_regions_nest_and_the_matcher_weighs_by_its_region() {
    use graspmatch_core::{GridSpec, GripperRegion};
    let spec = GridSpec::zhang2011();
    let g = Gripper::pr2();
    let closing = GripperMask::for_region(&spec, &g, GripperRegion::ClosingRegion);
    let volume = GripperMask::for_region(&spec, &g, GripperRegion::Volume);
    let grown0 = GripperMask::for_region(&spec, &g, GripperRegion::Grown { margin_m: 0.0 });
    let grown = GripperMask::for_region(&spec, &g, GripperRegion::Grown { margin_m: 0.01 });
    assert_eq!(volume, GripperMask::new(&spec, &g));
    assert_eq!(grown0, volume);
    for level in 0..spec.level_count() {
        let cells = spec.levels()[level].pow(3);
        for i in 0..cells {
            assert!(!closing.contains(level, i) || volume.contains(level, i));
            assert!(!volume.contains(level, i) || grown.contains(level, i));
        }
    }
    assert!(closing.count(0) < volume.count(0) && volume.count(0) < grown.count(0));
    // A cell in the palm (behind the closing region): inside the volume, outside the
    // closing region; one mismatch there costs 0.9 or 0.1 by the region matched with.
    let n = spec.finest();
    let [i, j, k] = spec
        .cell_of_point(0, [-0.04, 0.0, 0.0])
        .expect("in the cube");
    let mut q = TriGrid::unknown(n);
    let palm = q.index(i, j, k);
    assert!(volume.contains(0, palm) && !closing.contains(0, palm));
    let mut e = TriGrid::unknown(n);
    q.set_linear(palm, Cell::Occupied);
    e.set_linear(palm, Cell::Empty);
    let mut db = GridDatabase::new(spec.clone());
    db.push(&Pyramid::from_finest(&spec, e).expect("shape"), 1.0)
        .expect("push");
    let qp = Pyramid::from_finest(&spec, q).expect("shape");
    for (region, want) in [
        (GripperRegion::Volume, 0.9),
        (GripperRegion::ClosingRegion, 0.1),
    ] {
        let config = MatchConfig {
            gripper_region: region,
            ..MatchConfig::zhang2011()
        };
        let m = Matcher::new(db.view(), config, &g).expect("matcher");
        let b = m.level_distance(&qp, 0, 0);
        assert!((b - want).abs() < 1e-12, "{region:?}: b = {b}");
    }
}
