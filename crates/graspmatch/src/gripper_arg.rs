//! `--gripper NAME|FILE`: a preset or a TOML/JSON file of the gripper's quantities.

use std::path::Path;

use anyhow::{Context, bail};
use graspmatch_core::Gripper;

/// The gripper `arg` names: a preset (`pr2`, `franka`, `robotiq-2f85`) or a `.toml` /
/// `.json` file with the fields of [`Gripper`].
pub fn load(arg: &str) -> anyhow::Result<Gripper> {
    if let Some(g) = Gripper::preset(arg) {
        return Ok(g);
    }
    let path = Path::new(arg);
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase());
    let gripper: Gripper = match ext.as_deref() {
        Some("toml") => {
            let text = std::fs::read_to_string(path).with_context(|| arg.to_string())?;
            toml::from_str(&text)
                .map_err(|e| anyhow::anyhow!("{arg}: not a gripper: {}", e.message()))?
        }
        Some("json") => {
            let text = std::fs::read_to_string(path).with_context(|| arg.to_string())?;
            serde_json::from_str(&text).map_err(|e| anyhow::anyhow!("{arg}: not a gripper: {e}"))?
        }
        _ => bail!(
            "unknown gripper '{arg}': a preset ({}) or a .toml/.json file",
            Gripper::preset_names().join(", ")
        ),
    };
    gripper.validate().with_context(|| arg.to_string())?;
    Ok(gripper)
}
