//! Parameters: presets, TOML, validation.

use graspmatch_core::{LimitTarget, MatchConfig, NeighbourWeight, RankBy};

#[test]
fn toml_round_trip_and_partial_files() {
    let c = MatchConfig::zhang2011();
    let text = toml::to_string(&c).expect("serialise");
    let back: MatchConfig = toml::from_str(&text).expect("parse");
    assert_eq!(back, c);
    // A file that sets one thing keeps the paper's values for the rest.
    let partial: MatchConfig =
        toml::from_str("limit_applies_to = \"running_distance\"\nrank_by = \"level_distance\"")
            .expect("parse");
    assert_eq!(partial.limit_applies_to, LimitTarget::RunningDistance);
    assert_eq!(partial.rank_by, RankBy::LevelDistance);
    assert_eq!(partial.levels, c.levels);
    // Unknown keys are an error, not silently ignored.
    assert!(toml::from_str::<MatchConfig>("limits = [1, 2]").is_err());
}

#[test]
fn levels_in_any_order_are_sorted_finest_first() {
    let mut c = MatchConfig::zhang2011();
    c.levels.reverse();
    let v = c.validated().expect("valid");
    assert_eq!(
        v.levels.iter().map(|l| l.cells).collect::<Vec<_>>(),
        vec![40, 25, 10, 5]
    );
    assert_eq!(v.neighbours(), 100);
}

#[test]
fn invalid_values_are_rejected() {
    let mut c = MatchConfig::zhang2011();
    c.levels[0].weight = -1.0;
    assert!(c.validated().is_err());
    let mut c = MatchConfig::zhang2011();
    c.levels[1].keep = 0;
    assert!(c.validated().is_err());
    let mut c = MatchConfig::zhang2011();
    c.levels[2].limit = f64::NAN;
    assert!(c.validated().is_err());
    let mut c = MatchConfig::zhang2011();
    c.levels[3].cells = 40;
    assert!(c.validated().is_err());
    let mut c = MatchConfig::zhang2011();
    c.fallback_score = 2.0;
    assert!(c.validated().is_err());
    let mut c = MatchConfig::zhang2011();
    c.side_m = -0.1;
    assert!(c.validated().is_err());
}

#[test]
fn presets() {
    for name in MatchConfig::preset_names() {
        assert!(
            MatchConfig::preset(name)
                .expect("listed")
                .validated()
                .is_ok()
        );
    }
    let c = MatchConfig::preset("zhang2011-20cm").expect("preset");
    let spec = c.spec().expect("valid");
    assert!((spec.cell_size_m(0) - 0.005).abs() < 1e-6);
    assert!((spec.cell_size_m(3) - 0.040).abs() < 1e-6);
    assert!(MatchConfig::preset("nope").is_none());
    let sym = MatchConfig::preset("relaxed-symmetric").expect("preset");
    assert_eq!(sym.symmetry.flips().len(), 4);
    let mut plain = MatchConfig {
        symmetry: graspmatch_core::Symmetry::None,
        ..sym
    };
    for l in &mut plain.levels[1..] {
        l.keep /= 2;
    }
    assert_eq!(plain, MatchConfig::relaxed());
    // Parameter files without the field mean no symmetric copies (the paper's matching).
    let old: MatchConfig = toml::from_str("fallback_score = 0.5").expect("parse");
    assert_eq!(old.symmetry, graspmatch_core::Symmetry::None);
    assert_eq!(old.neighbour_weight, NeighbourWeight::Paper);
    assert!(!old.collision_veto);
    assert!(!MatchConfig::zhang2011().collision_veto && MatchConfig::relaxed().collision_veto);
    let sharp = MatchConfig::preset("relaxed-symmetric-sharp").expect("preset");
    assert_eq!(
        MatchConfig {
            neighbour_weight: NeighbourWeight::Paper,
            ..sharp
        },
        MatchConfig::relaxed_symmetric()
    );
}

#[test]
fn neighbour_weight_in_toml() {
    let c: MatchConfig =
        toml::from_str("[neighbour_weight]\nkind = \"exponential\"\nscale = 3.0").expect("parse");
    assert_eq!(
        c.neighbour_weight,
        NeighbourWeight::Exponential { scale: 3.0 }
    );
    let sharp = MatchConfig::relaxed_symmetric_sharp();
    let back: MatchConfig =
        toml::from_str(&toml::to_string(&sharp).expect("serialise")).expect("parse");
    assert_eq!(back, sharp);
    let paper: MatchConfig = toml::from_str("[neighbour_weight]\nkind = \"paper\"").expect("parse");
    assert_eq!(paper.neighbour_weight, NeighbourWeight::Paper);
    // A kernel without its scale, or an unknown kind, is an error.
    assert!(toml::from_str::<MatchConfig>("[neighbour_weight]\nkind = \"exponential\"").is_err());
    assert!(toml::from_str::<MatchConfig>("[neighbour_weight]\nkind = \"gauss\"").is_err());
    let none = MatchConfig {
        collision_veto_cells: 0,
        ..MatchConfig::relaxed()
    };
    assert!(none.validated().is_err());
    for scale in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let c = MatchConfig {
            neighbour_weight: NeighbourWeight::Exponential { scale },
            ..MatchConfig::zhang2011()
        };
        assert!(c.validated().is_err(), "scale {scale} accepted");
    }
}
