//! `--gripper NAME|FILE`: a preset or a TOML/JSON file of the gripper's quantities.

use graspmatch_core::Gripper;

/// The gripper `arg` names: a preset (`pr2`, `franka`, `robotiq-2f85`) or a `.toml` /
/// `.json` file with the fields of [`Gripper`].
pub fn load(arg: &str) -> anyhow::Result<Gripper> {
    Ok(graspmatch_pipeline::settings::load_gripper(arg)?)
}
