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
            let name = source.preset.as_deref().unwrap_or(default);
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

/// Version of the settings a database records (`build.settings_version`): 2 since the
/// defaults became the new-object benchmark's best; databases without it recorded
/// `zhang2011` because it was the default then, not because it was asked for.
pub const SETTINGS_VERSION: u64 = 2;

/// The parameters for matching against `db`: those `source` names when it names any, else
/// the ones the database records (version 2 on), else [`graspmatch_core::DEFAULT_PRESET`].
/// An older database's record is used only when it differs from the then-default
/// `zhang2011`. A record that cannot be read is an error naming the database.
pub fn load_for_db(
    source: &ParamsSource,
    db: &graspmatch_db::Database,
) -> anyhow::Result<MatchConfig> {
    if source.params.is_some() || source.preset.is_some() {
        return load(source);
    }
    let build = &db.metadata().build;
    let Some(recorded) = build.get("matching") else {
        return load(source);
    };
    let config = serde_json::from_value::<MatchConfig>(recorded.clone())
        .map_err(anyhow::Error::from)
        .and_then(|c| Ok(c.validated()?))
        .map_err(|e| {
            anyhow::anyhow!(
                "{}: the matching parameters it records cannot be used ({e}); name a --preset",
                db.path().display()
            )
        })?;
    let version = build
        .get("settings_version")
        .and_then(|v| v.as_u64())
        .unwrap_or(1);
    if version >= SETTINGS_VERSION || config != MatchConfig::zhang2011().validated()? {
        Ok(config)
    } else {
        load(source)
    }
}

/// The calibration `db` records (`db calibrate`), if any; one that cannot be read is an
/// error naming the database.
pub fn calibration_for_db(
    db: &graspmatch_db::Database,
) -> anyhow::Result<Option<graspmatch_core::Calibration>> {
    let Some(v) = db.metadata().build.get("calibration") else {
        return Ok(None);
    };
    serde_json::from_value::<graspmatch_core::Calibration>(v.clone())
        .map_err(anyhow::Error::from)
        .and_then(|c| Ok(c.validated()?))
        .map(Some)
        .map_err(|e| {
            anyhow::anyhow!(
                "{}: the calibration it records cannot be used ({e})",
                db.path().display()
            )
        })
}

/// The score to write or rank by: `arg` when given, else the one `db` records, else the
/// calibrated probability when `db` holds a calibration, else the hybrid (the best
/// uncalibrated score on the new-object benchmark). Asking for the probability of a
/// database without a calibration is an error.
pub fn score_for_db(
    arg: Option<crate::cli::ScoreArg>,
    db: &graspmatch_db::Database,
) -> anyhow::Result<crate::cli::ScoreArg> {
    use crate::cli::ScoreArg;
    let calibrated = calibration_for_db(db)?.is_some();
    let score =
        arg.unwrap_or_else(
            || match db.metadata().build.get("score").and_then(|v| v.as_str()) {
                Some("matching") => ScoreArg::Matching,
                Some("hybrid") if !calibrated => ScoreArg::Hybrid,
                _ if calibrated => ScoreArg::Probability,
                _ => ScoreArg::Hybrid,
            },
        );
    if score == ScoreArg::Probability && !calibrated {
        anyhow::bail!(
            "{}: --score probability needs a calibrated database (graspmatch db calibrate)",
            db.path().display()
        );
    }
    Ok(score)
}

#[cfg(test)]
mod tests {
    use super::*;
    use graspmatch_core::{GridDatabase, Gripper, Pyramid, TriGrid};
    use graspmatch_db::{DbMetadata, EntryMeta};

    /// A one-grid database whose build record is `build`.
    fn db_with(name: &str, build: serde_json::Value) -> graspmatch_db::Database {
        let config = MatchConfig::zhang2011().validated().expect("valid");
        let spec = config.spec().expect("spec");
        let mut grids = GridDatabase::new(spec.clone());
        let p = Pyramid::from_finest(&spec, TriGrid::empty(spec.finest())).expect("pyramid");
        grids.push(&p, 1.0).expect("push");
        let mut meta = DbMetadata::new(spec, Gripper::pr2());
        meta.build = build;
        let path =
            std::env::temp_dir().join(format!("gm-params-{}-{name}.gmdb", std::process::id()));
        graspmatch_db::write(&path, &grids, &[EntryMeta::default()], &meta).expect("write");
        graspmatch_db::Database::open(&path).expect("open")
    }

    fn none() -> ParamsSource {
        ParamsSource {
            preset: None,
            params: None,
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
            crate::cli::ScoreArg::Matching
        );
        assert_eq!(
            score_for_db(None, &old).expect("score"),
            crate::cli::ScoreArg::Hybrid
        );
        assert!(score_for_db(Some(crate::cli::ScoreArg::Probability), &old).is_err());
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
            preset: Some("zhang2011".into()),
            params: None,
        };
        assert_eq!(load_for_db(&named, &old).expect("named"), paper);
    }
}
