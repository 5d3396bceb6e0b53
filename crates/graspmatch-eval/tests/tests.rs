//! Metrics against hand computations and plain references; plots are written and readable.

use graspmatch_eval::metrics::{
    Scored, above_threshold_curves, at_threshold, average_precision, roc_auc, wilson_interval,
};
use proptest::prelude::*;

fn s(score: f64, good: bool) -> Scored {
    Scored {
        score,
        good,
        quality: if good { 5.0 } else { 50.0 },
    }
}

#[test]
fn hand_computed_metrics() {
    // Good: 0.9, 0.6; bad: 0.7, 0.2. Pairs (good > bad): (0.9>0.7), (0.9>0.2), (0.6>0.2);
    // (0.6 < 0.7). AUC = 3/4.
    let v = [s(0.9, true), s(0.6, true), s(0.7, false), s(0.2, false)];
    assert_eq!(roc_auc(&v), Some(0.75));
    // Ranked: 0.9 g (P=1), 0.7 b, 0.6 g (P=2/3), 0.2 b: AP = (1 + 2/3) / 2.
    assert!((average_precision(&v).expect("ap") - (1.0 + 2.0 / 3.0) / 2.0).abs() < 1e-12);
    // At 0.65: bad kept {0.7} = 1/2; good discarded {0.6} = 1/2.
    let r = at_threshold(&v, 0.65);
    assert_eq!((r.false_positive_rate, r.false_negative_rate), (0.5, 0.5));
    // Ties count one half; one class only has no AUC.
    assert_eq!(roc_auc(&[s(0.5, true), s(0.5, false)]), Some(0.5));
    assert_eq!(roc_auc(&[s(0.5, true)]), None);
    let c = above_threshold_curves(&v);
    assert_eq!(c.len(), 101);
    assert_eq!(c[0], (0.0, 1.0, 1.0));
    assert_eq!(c[100].1, 0.0);
}

#[test]
fn wilson_intervals_of_hand_computed_shares() {
    // 8 of 10: the textbook (0.490, 0.943); 0 of 10: (0, 0.278); 53 of 65: (0.705, 0.891).
    let close = |a: (f64, f64), b: (f64, f64)| (a.0 - b.0).abs() < 1e-3 && (a.1 - b.1).abs() < 1e-3;
    assert!(close(wilson_interval(8, 10).expect("n"), (0.490, 0.943)));
    assert!(close(wilson_interval(0, 10).expect("n"), (0.0, 0.278)));
    assert!(close(wilson_interval(10, 10).expect("n"), (0.722, 1.0)));
    assert!(close(wilson_interval(53, 65).expect("n"), (0.705, 0.891)));
    assert_eq!(wilson_interval(0, 0), None);
    assert_eq!(wilson_interval(3, 2), None);
}

proptest! {
    /// The interval is the set of shares within 1.96 standard deviations of the observed
    /// one, by its definition: a share just inside each end satisfies it, just outside
    /// does not.
    #[test]
    fn wilson_intervals_equal_their_definition(n in 1usize..400, k in 0usize..400) {
        let k = k % (n + 1);
        let (lo, hi) = wilson_interval(k, n).expect("n > 0");
        let z = 1.959_963_984_540_054f64;
        let holds = |p: f64| (k as f64 / n as f64 - p).abs() <= z * (p * (1.0 - p) / n as f64).sqrt();
        prop_assert!(lo <= k as f64 / n as f64 && k as f64 / n as f64 <= hi);
        for (end, inward) in [(lo, 1.0), (hi, -1.0)] {
            if end > 1e-9 && end < 1.0 - 1e-9 {
                prop_assert!(holds(end + inward * 1e-6), "{k}/{n}: inside {end}");
                prop_assert!(!holds(end - inward * 1e-6), "{k}/{n}: outside {end}");
            }
        }
    }

    #[test]
    fn auc_equals_the_pairwise_definition(v in prop::collection::vec((0u8..11, any::<bool>()), 2..60)) {
        let v: Vec<Scored> = v.into_iter().map(|(x, g)| s(x as f64 / 10.0, g)).collect();
        let (mut num, mut den) = (0.0, 0.0);
        for a in v.iter().filter(|x| x.good) {
            for b in v.iter().filter(|x| !x.good) {
                den += 1.0;
                num += if a.score > b.score { 1.0 } else if a.score == b.score { 0.5 } else { 0.0 };
            }
        }
        let want = (den > 0.0).then(|| num / den);
        match (roc_auc(&v), want) {
            (Some(a), Some(b)) => prop_assert!((a - b).abs() < 1e-12),
            (a, b) => prop_assert_eq!(a, b),
        }
    }
}

#[test]
fn figures_are_written_as_png_and_svg() {
    // Under Cargo's target folder rather than the system's temporary one: shared by this
    // binary's tests, nothing removes it when they end, and `cargo clean` does.
    let d = std::path::Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("graspmatch-eval-{}", std::process::id()));
    std::fs::create_dir_all(&d).expect("dir");
    let v: Vec<Scored> = (0..200)
        .map(|i| s((i % 17) as f64 / 16.0, i % 3 == 0))
        .collect();
    graspmatch_eval::plots::write_figure(&d.join("fig"), "test figure", &v).expect("plot");
    let img = graspmatch_render::RgbImage::read_png(&d.join("fig.png")).expect("png");
    assert_eq!((img.width(), img.height()), (1500, 500));
    // Text and points were drawn: many non-white pixels, some green and some red.
    let green = img
        .pixels()
        .filter(|p| p.0[1] > 120 && p.0[0] < 100)
        .count();
    let red = img.pixels().filter(|p| p.0[0] > 180 && p.0[1] < 90).count();
    assert!(green > 50 && red > 50, "green {green} red {red}");
    let svg = std::fs::read_to_string(d.join("fig.svg")).expect("svg");
    assert!(svg.contains("<svg") && svg.contains("score threshold"));
    graspmatch_eval::plots::write_lines(
        &d.join("lines"),
        "t",
        "x",
        "y",
        true,
        &[("a".into(), vec![(1000.0, 0.5), (10000.0, 0.7)])],
    )
    .expect("lines");
    assert!(graspmatch_render::RgbImage::read_png(&d.join("lines.png")).is_ok());
}

#[test]
fn baseline_scores_by_hand() {
    use graspmatch_core::{Cell, GridSpec, Gripper, TriGrid};
    use graspmatch_eval::baseline::Baseline;
    let spec = GridSpec::zhang2011();
    let b = Baseline::new(&spec, &Gripper::pr2());
    let n = spec.finest();
    let at = |p: [f32; 3]| spec.cell_of_point(0, p).expect("in grid");
    // Nothing seen: 0.5. Empty everywhere: nothing to hold, 0.
    assert_eq!(b.score(&TriGrid::unknown(n)), 0.5);
    assert_eq!(b.score(&TriGrid::empty(n)), 0.0);
    // A 3 cm slab across the closing region, free fingers: 1.
    let slab = TriGrid::from_fn(n, |i, j, k| {
        let c = spec.cell_centre(0, [i, j, k]);
        if c[1].abs() < 0.015 && c[0] > -0.021 {
            Cell::Occupied
        } else {
            Cell::Empty
        }
    });
    assert_eq!(b.score(&slab), 1.0);
    // The same with one occupied cell in a finger: the open gripper collides, 0.
    let mut hit = slab.clone();
    let f = at([0.0, 0.046, 0.0]);
    hit.set(f[0], f[1], f[2], Cell::Occupied);
    assert_eq!(b.score(&hit), 0.0);
}

#[test]
fn errors_by_energy_bin_count_by_hand() {
    use graspmatch_eval::experiments::Record;
    use graspmatch_eval::report::energy_bins;
    let r = |quality: f32, good: bool, score: f64| Record {
        entry: 0,
        object: 0,
        quality,
        good,
        score,
        status: graspmatch_core::Status::Matched,
        known_fraction: 1.0,
        view: 0,
        closing_seen: true,
        baseline: 0.5,
        nearest_good: None,
        nearest_same_object: None,
    };
    let records = [
        r(-1.0, false, 0.95), // colliding, kept
        r(-1.0, false, 0.10),
        r(0.5, true, 0.95),
        r(1.5, true, 0.50),   // discarded
        r(9.0, true, 0.20),   // discarded
        r(10.0, true, 0.99),  // exactly 10 is good: the 8–10 bin
        r(15.0, false, 0.90), // kept (0.9 counts as kept)
        r(150.0, false, 0.0),
    ];
    let refs: Vec<&Record> = records.iter().collect();
    let bins = energy_bins(&refs);
    let row = |name: &str| {
        bins.iter()
            .find(|b| b.energies == name)
            .unwrap_or_else(|| panic!("no bin {name}: {bins:?}"))
    };
    assert_eq!(bins.len(), 5, "{bins:?}");
    assert_eq!(
        (row("colliding").grasps, row("colliding").fp_at_0_9),
        (2, Some(0.5))
    );
    assert_eq!(row("colliding").fn_at_0_9, None);
    assert_eq!((row("0–2").good, row("0–2").fn_at_0_9), (2, Some(0.5)));
    assert_eq!((row("8–10").good, row("8–10").fn_at_0_9), (2, Some(0.5)));
    assert_eq!(row("10–20").fp_at_0_9, Some(1.0));
    assert_eq!(
        (row("≥ 100").grasps, row("≥ 100").fp_at_0_9),
        (1, Some(0.0))
    );
    assert_eq!(bins.iter().map(|b| b.grasps).sum::<usize>(), records.len());
}

#[test]
fn nearest_neighbour_shares_count_by_hand() {
    use graspmatch_eval::experiments::Record;
    use graspmatch_eval::report::nearest_neighbours;
    let r = |good: bool, nearest: Option<(bool, bool)>| Record {
        entry: 0,
        object: 0,
        quality: if good { 1.0 } else { 50.0 },
        good,
        score: 0.5,
        status: graspmatch_core::Status::Matched,
        known_fraction: 1.0,
        view: 0,
        closing_seen: true,
        baseline: 0.5,
        nearest_good: nearest.map(|n| n.0),
        nearest_same_object: nearest.map(|n| n.1),
    };
    let records = [
        r(true, Some((true, true))),
        r(true, Some((false, false))), // wrong, another object
        r(true, Some((false, true))),  // wrong, same object
        r(true, Some((true, false))),
        r(true, None), // no match: not counted
        r(false, Some((false, true))),
        r(false, Some((true, false))), // wrong
    ];
    let refs: Vec<&Record> = records.iter().collect();
    let n = nearest_neighbours(&refs);
    assert_eq!(n.good_with_bad_nearest, Some(0.5));
    assert_eq!(n.of_which_other_object, Some(0.5));
    assert_eq!(n.bad_with_good_nearest, Some(0.5));
    let none = nearest_neighbours(&refs[4..5]);
    assert_eq!(
        (
            none.good_with_bad_nearest,
            none.of_which_other_object,
            none.bad_with_good_nearest
        ),
        (None, None, None)
    );
}
