//! Loading matching parameters from a preset or a TOML file, and `graspmatch params`.

use anyhow::{Context, bail};
use graspmatch_core::MatchConfig;

use crate::cli::{ParamsArgs, ParamsSource};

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
        None => match MatchConfig::preset(&source.preset) {
            Some(c) => c.validated()?,
            None => bail!(
                "unknown preset '{}' (known: {})",
                source.preset,
                MatchConfig::preset_names().join(", ")
            ),
        },
    };
    Ok(config)
}

/// `graspmatch params`: prints the parameters as TOML.
pub fn print(args: ParamsArgs) -> anyhow::Result<()> {
    let config = load(&args.source)?;
    print!("{}", toml::to_string(&config)?);
    Ok(())
}
