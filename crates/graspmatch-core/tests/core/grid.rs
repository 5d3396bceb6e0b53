//! The bit-packed grid and its invariants.

use graspmatch_core::{Cell, GridSpec, TriGrid};

#[test]
fn set_get_round_trip_and_counts() {
    let n = 7;
    let mut g = TriGrid::unknown(n);
    g.set(1, 2, 3, Cell::Occupied);
    g.set(6, 6, 6, Cell::Empty);
    g.set(0, 0, 0, Cell::Empty);
    g.set(0, 0, 0, Cell::Unknown);
    assert_eq!(g.get(1, 2, 3), Cell::Occupied);
    assert_eq!(g.get(6, 6, 6), Cell::Empty);
    assert_eq!(g.get(0, 0, 0), Cell::Unknown);
    assert_eq!(g.count_occupied(), 1);
    assert_eq!(g.count_empty(), 1);
    assert_eq!(g.count_unknown(), n * n * n - 2);
    assert_eq!(g.index(1, 2, 3), 1 + 7 * (2 + 7 * 3));
}

#[test]
fn empty_grid_has_no_padding_bits() {
    for n in [1, 3, 5, 10, 25, 40] {
        let g = TriGrid::empty(n);
        assert_eq!(g.count_empty(), n * n * n);
        assert!(TriGrid::from_words(n, g.words().to_vec()).is_ok());
    }
}

#[test]
fn from_words_rejects_bad_data() {
    let n = 5; // 125 cells: 2 words a bitset, 3 padding bits
    let mut w = TriGrid::unknown(n).words().to_vec();
    w[0] = 1;
    w[2] = 1; // cell 0 both occupied and empty
    assert!(TriGrid::from_words(n, w).is_err());
    let mut w = TriGrid::unknown(n).words().to_vec();
    w[1] = 1 << 63; // padding
    assert!(TriGrid::from_words(n, w).is_err());
    assert!(TriGrid::from_words(n, vec![0; 3]).is_err());
}

#[test]
fn fusion_rule() {
    let mut a = TriGrid::unknown(2);
    let mut b = TriGrid::unknown(2);
    a.set_linear(0, Cell::Empty);
    b.set_linear(0, Cell::Occupied); // occupied wins
    a.set_linear(1, Cell::Empty); // empty where one saw free space
    b.set_linear(2, Cell::Occupied);
    a.fuse(&b).expect("same size");
    assert_eq!(a.get_linear(0), Cell::Occupied);
    assert_eq!(a.get_linear(1), Cell::Empty);
    assert_eq!(a.get_linear(2), Cell::Occupied);
    assert_eq!(a.get_linear(3), Cell::Unknown);
    assert!(a.fuse(&TriGrid::unknown(3)).is_err());
}

#[test]
fn cell_centres_follow_the_interface() {
    let spec = GridSpec::zhang2011();
    // -L/2 + (index + 0.5) * L / n
    let c = spec.cell_centre(0, [0, 20, 39]);
    assert!((c[0] - (-0.06 + 0.5 * 0.003)).abs() < 1e-6);
    assert!((c[1] - 0.0015).abs() < 1e-6);
    assert!((c[2] - (0.06 - 0.0015)).abs() < 1e-6);
    assert_eq!(spec.cell_of_point(0, [0.0, 0.0, 0.0]), Some([20, 20, 20]));
    assert_eq!(spec.cell_of_point(0, [0.06, -0.06, 0.0]), Some([39, 0, 20]));
    assert_eq!(spec.cell_of_point(0, [0.0601, 0.0, 0.0]), None);
    assert_eq!(spec.cell_of_point(0, [f32::NAN, 0.0, 0.0]), None);
}

#[test]
fn spec_validation() {
    assert!(GridSpec::new(0.12, vec![40, 25, 10, 5]).is_ok());
    assert!(GridSpec::new(0.0, vec![40]).is_err());
    assert!(GridSpec::new(f32::NAN, vec![40]).is_err());
    assert!(GridSpec::new(0.12, vec![]).is_err());
    assert!(GridSpec::new(0.12, vec![25, 40]).is_err());
    assert!(GridSpec::new(0.12, vec![40, 40]).is_err());
    assert!(GridSpec::new(0.12, vec![0]).is_err());
    assert!(GridSpec::new(0.12, vec![100_000]).is_err());
}
