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

/// The validated parameters `source` names.
pub fn load(source: &ParamsSource) -> anyhow::Result<MatchConfig> {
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
            let name = source.preset.as_deref().unwrap_or("zhang2011");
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

/// The parameters for matching against `db`: those `source` names when it names any,
/// else the ones recorded in the database at build time, else the preset `zhang2011`.
pub fn load_for_db(
    source: &ParamsSource,
    db: &graspmatch_db::Database,
) -> anyhow::Result<MatchConfig> {
    if source.params.is_some() || source.preset.is_some() {
        return load(source);
    }
    let recorded = db
        .metadata()
        .build
        .get("matching")
        .and_then(|v| serde_json::from_value::<MatchConfig>(v.clone()).ok())
        .and_then(|c| c.validated().ok());
    Ok(match recorded {
        Some(c) => c,
        None => MatchConfig::zhang2011().validated()?,
    })
}
