//! Loading matching parameters from a preset or a TOML file, and `graspmatch params`.

use anyhow::{Context, bail};
use graspmatch_core::MatchConfig;

use crate::cli::{ParamsArgs, ParamsSource};

/// The TOML file `path` read as a `T`; errors name the file and say it is not `what`.
pub fn read_toml<T: serde::de::DeserializeOwned>(
    path: &std::path::Path,
    what: &str,
) -> anyhow::Result<T> {
    let text = std::fs::read_to_string(path).with_context(|| path.display().to_string())?;
    toml::from_str(&text)
        .map_err(|e| anyhow::anyhow!("{}: not valid {what}: {}", path.display(), e.message()))
}

/// The validated parameters `source` names, [`graspmatch_core::DEFAULT_PRESET`] when it
/// names none.
pub fn load(source: &ParamsSource) -> anyhow::Result<MatchConfig> {
    load_or(source, graspmatch_core::DEFAULT_PRESET)
}

/// The validated parameters `source` names, the preset `default` when it names none.
pub fn load_or(source: &ParamsSource, default: &str) -> anyhow::Result<MatchConfig> {
    let config = match &source.params {
        Some(path) => {
            let text =
                std::fs::read_to_string(path).with_context(|| format!("{}", path.display()))?;
            let config: MatchConfig = toml::from_str(&text)
                .map_err(|e| anyhow::anyhow!("{}", e.message()))
                .with_context(|| format!("{}: not valid matching parameters", path.display()))?;
            config
                .validated()
                .with_context(|| format!("{}", path.display()))?
        }
        None => {
            let name = source.preset.map_or(default, |p| p.name());
            match MatchConfig::preset(name) {
                Some(c) => c.validated()?,
                None => bail!(
                    "unknown preset '{name}' (known: {})",
                    MatchConfig::preset_names().join(", ")
                ),
            }
        }
    };
    Ok(config)
}

/// `graspmatch params`: prints the parameters as TOML.
pub fn print(args: ParamsArgs) -> anyhow::Result<()> {
    let config = load(&args.source)?;
    print!("{}", toml::to_string(&config)?);
    Ok(())
}

/// The parameters for matching against `db`: those `source` names when it names any, else
/// the ones the database records (version 2 on), else [`graspmatch_core::DEFAULT_PRESET`]
/// (`graspmatch_pipeline::settings::config_for_db`). A record that cannot be read is an
/// error naming the database.
pub fn load_for_db(
    source: &ParamsSource,
    db: &graspmatch_db::Database,
) -> anyhow::Result<MatchConfig> {
    if source.params.is_some() || source.preset.is_some() {
        return load(source);
    }
    Ok(graspmatch_pipeline::settings::config_for_db(db, None)?)
}

/// The calibration `db` records (`db calibrate`), if any; one that cannot be read is an
/// error naming the database.
pub fn calibration_for_db(
    db: &graspmatch_db::Database,
) -> anyhow::Result<Option<graspmatch_core::Calibration>> {
    Ok(graspmatch_pipeline::settings::calibration_for_db(db)?)
}

impl From<crate::cli::ScoreArg> for graspmatch_pipeline::ScoreKind {
    fn from(a: crate::cli::ScoreArg) -> Self {
        use crate::cli::ScoreArg;
        match a {
            ScoreArg::Matching => Self::Matching,
            ScoreArg::Hybrid => Self::Hybrid,
            ScoreArg::Probability => Self::Probability,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use graspmatch_core::{GridDatabase, Gripper, Pyramid, TriGrid};
    use graspmatch_db::{DbMetadata, EntryMeta};
    use graspmatch_pipeline::ScoreKind;
    use graspmatch_pipeline::settings::{SETTINGS_VERSION, plan_score_for_db, score_for_db};

    /// A one-grid database whose build record is `build`.
    fn db_with(name: &str, build: serde_json::Value) -> graspmatch_db::Database {
        let config = MatchConfig::zhang2011().validated().expect("valid");
        let spec = config.spec().expect("spec");
        let mut grids = GridDatabase::new(spec.clone());
        let p = Pyramid::from_finest(&spec, TriGrid::empty(spec.finest())).expect("pyramid");
        grids.push(&p, 1.0).expect("push");
        let mut meta = DbMetadata::new(spec, Gripper::pr2());
        meta.build = build;
        meta.sources
            .push(graspmatch_db::SourceMesh::synthetic("synthetic"));
        let path =
            std::env::temp_dir().join(format!("gm-params-{}-{name}.gmdb", std::process::id()));
        graspmatch_db::write(&path, &grids, &[EntryMeta::default()], &meta).expect("write");
        let db = graspmatch_db::Database::open(&path).expect("open");
        // The map stays valid once the name is gone (Unix); elsewhere a failed removal only
        // leaves the file behind.
        let _ = std::fs::remove_file(&path);
        db
    }

    fn none() -> ParamsSource {
        ParamsSource {
            preset: None,
            params: None,
        }
    }

    #[test]
    fn the_preset_flag_knows_every_preset_and_no_other() {
        use clap::ValueEnum;
        let names = MatchConfig::preset_names();
        assert_eq!(crate::cli::PresetArg::value_variants().len(), names.len());
        for name in names {
            let p = crate::cli::PresetArg::from_str(name, false).expect("a --preset value");
            assert_eq!(p.name(), *name);
            assert!(MatchConfig::preset(p.name()).is_some());
        }
    }

    #[test]
    fn recorded_settings_and_old_databases() {
        let recommended = MatchConfig::preset(graspmatch_core::DEFAULT_PRESET)
            .expect("preset")
            .validated()
            .expect("valid");
        let paper = MatchConfig::zhang2011().validated().expect("valid");
        // An old database recorded the then-default zhang2011: the new default applies.
        let old = db_with("old", serde_json::json!({ "matching": paper }));
        assert_eq!(load_for_db(&none(), &old).expect("old"), recommended);
        // A current one keeps what it records, even the paper's.
        let new = db_with(
            "new",
            serde_json::json!({ "matching": paper, "settings_version": SETTINGS_VERSION, "score": "matching" }),
        );
        assert_eq!(load_for_db(&none(), &new).expect("new"), paper);
        assert_eq!(
            score_for_db(None, &new).expect("score"),
            ScoreKind::Matching
        );
        assert_eq!(score_for_db(None, &old).expect("score"), ScoreKind::Hybrid);
        assert!(score_for_db(Some(ScoreKind::Probability), &old).is_err());
        // A calibration (fitted after the build) supersedes the build's "matching".
        let calibration = graspmatch_core::Calibration {
            features: vec![graspmatch_core::Feature::Matching],
            weights: vec![4.0],
            bias: -2.0,
            fitted_on: 100,
            screen: None,
            selected: None,
        };
        let calibrated = db_with(
            "calibrated",
            serde_json::json!({ "matching": paper, "settings_version": SETTINGS_VERSION,
                "score": "matching", "calibration": calibration }),
        );
        assert_eq!(
            score_for_db(None, &calibrated).expect("score"),
            ScoreKind::Probability
        );
        assert_eq!(
            score_for_db(Some(ScoreKind::Matching), &calibrated).expect("score"),
            ScoreKind::Matching
        );
        // Planning on it ranks by the build's matching score unless told otherwise.
        assert_eq!(
            plan_score_for_db(None, &calibrated).expect("score"),
            ScoreKind::Matching
        );
        assert_eq!(
            plan_score_for_db(Some(ScoreKind::Probability), &calibrated).expect("score"),
            ScoreKind::Probability
        );
        // A calibration that reads the scene (the object's lever) ranks better than the
        // matching score: planning ranks by it.
        let with_scene = db_with(
            "with-scene",
            serde_json::json!({ "matching": paper, "settings_version": SETTINGS_VERSION,
                "score": "matching", "calibration": graspmatch_core::Calibration {
                    features: vec![graspmatch_core::Feature::Matching, graspmatch_core::Feature::LeverArm],
                    weights: vec![4.0, -2.0],
                    ..calibration.clone()
                } }),
        );
        assert_eq!(
            plan_score_for_db(None, &with_scene).expect("score"),
            ScoreKind::Probability
        );
        assert_eq!(
            plan_score_for_db(Some(ScoreKind::Matching), &with_scene).expect("score"),
            ScoreKind::Matching
        );
        // A calibration fitted by a newer version (a feature this one does not know): the
        // database is scored as an uncalibrated one, and asking for the probability says why.
        let mut future = serde_json::to_value(&calibration).expect("json");
        future["features"] = serde_json::json!(["matching", "a_feature_of_the_future"]);
        future["weights"] = serde_json::json!([4.0, 1.0]);
        let newer = db_with(
            "newer",
            serde_json::json!({ "matching": paper, "settings_version": SETTINGS_VERSION,
                "calibration": future }),
        );
        assert_eq!(calibration_for_db(&newer).expect("passed over"), None);
        assert_eq!(
            score_for_db(None, &newer).expect("score"),
            ScoreKind::Hybrid
        );
        let e = score_for_db(Some(ScoreKind::Probability), &newer)
            .expect_err("the probability of a model it cannot read")
            .to_string();
        assert!(
            e.contains("a_feature_of_the_future") && e.contains("gm-params-"),
            "{e}"
        );
        // A feature it knows but a record it cannot read is still an error.
        let mut odd = serde_json::to_value(&calibration).expect("json");
        odd["weights"] = serde_json::json!(["four"]);
        let odd = db_with(
            "odd-calibration",
            serde_json::json!({ "matching": paper, "settings_version": SETTINGS_VERSION,
                "calibration": odd }),
        );
        assert!(calibration_for_db(&odd).is_err());
        // No record: the default. An unreadable record: an error naming the file.
        let bare = db_with("bare", serde_json::json!({}));
        assert_eq!(load_for_db(&none(), &bare).expect("bare"), recommended);
        let broken = db_with(
            "broken",
            serde_json::json!({ "matching": { "side_m": -1.0 } }),
        );
        let err = load_for_db(&none(), &broken)
            .expect_err("broken")
            .to_string();
        assert!(
            err.contains("gm-params-") && err.contains("--preset"),
            "{err}"
        );
        // A named preset always wins.
        let named = ParamsSource {
            preset: Some(crate::cli::PresetArg::Zhang2011),
            params: None,
        };
        assert_eq!(load_for_db(&named, &old).expect("named"), paper);
    }
}
