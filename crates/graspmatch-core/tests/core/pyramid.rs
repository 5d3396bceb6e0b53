//! The pyramid's cell mapping and downsampling rule.

use graspmatch_core::pyramid::{coarse_index, downsample};
use graspmatch_core::reference;
use graspmatch_core::{Cell, GridSpec, Pyramid, TriGrid};

#[test]
fn forty_to_twenty_five_mapping() {
    // Fine cell f belongs to the coarse cell holding its centre: floor((f + 0.5) * 25 / 40).
    let map: Vec<usize> = (0..40).map(|f| coarse_index(f, 40, 25)).collect();
    assert_eq!(&map[..8], &[0, 0, 1, 2, 2, 3, 4, 4]);
    assert_eq!(map[39], 24);
    // Monotone, onto, each coarse cell holds one or two fine cells.
    assert!(map.windows(2).all(|w| w[1] == w[0] || w[1] == w[0] + 1));
    for c in 0..25 {
        let k = map.iter().filter(|&&m| m == c).count();
        assert!((1..=2).contains(&k), "coarse {c} holds {k}");
    }
    // Integer ratios give plain blocks.
    assert!((0..40).all(|f| coarse_index(f, 40, 10) == f / 4));
    assert!((0..40).all(|f| coarse_index(f, 40, 5) == f / 8));
}

#[test]
fn rule_any_occupied_all_empty_else_unknown() {
    // 40 → 5: each coarse cell is a block of 8³ fine cells.
    let mut fine = TriGrid::empty(40);
    fine.set(0, 0, 0, Cell::Occupied); // coarse (0,0,0): occupied
    fine.set(8, 0, 0, Cell::Unknown); // coarse (1,0,0): one unknown → unknown
    fine.set(16, 0, 0, Cell::Unknown);
    fine.set(17, 0, 0, Cell::Occupied); // coarse (2,0,0): occupied beats unknown
    let c = downsample(&fine, 5);
    assert_eq!(c.get(0, 0, 0), Cell::Occupied);
    assert_eq!(c.get(1, 0, 0), Cell::Unknown);
    assert_eq!(c.get(2, 0, 0), Cell::Occupied);
    assert_eq!(c.get(3, 0, 0), Cell::Empty);
    assert_eq!(c.count_empty(), 125 - 3);
    // All unknown stays all unknown.
    assert!(downsample(&TriGrid::unknown(40), 25).is_all_unknown());
}

#[test]
fn pyramid_matches_geometric_reference_on_shapes() {
    use rand::SeedableRng;
    let spec = GridSpec::zhang2011();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    for _ in 0..4 {
        let scene = graspmatch_core::synth::SyntheticScene::random(&mut rng);
        let g = graspmatch_core::synth::single_view(&scene.perfect_grid(&spec), 2, false);
        let p = Pyramid::from_finest(&spec, g.clone()).expect("shape");
        for level in 1..spec.level_count() {
            assert_eq!(
                p.level(level),
                &reference::downsample(&spec, &g, level),
                "level {level}"
            );
        }
    }
}

#[test]
fn from_finest_checks_size() {
    let spec = GridSpec::zhang2011();
    assert!(Pyramid::from_finest(&spec, TriGrid::empty(25)).is_err());
    assert!(Pyramid::from_levels(&spec, vec![TriGrid::empty(40)]).is_err());
}
