//! The physics trial's parameters from `--physics` and `--trials` (the labelling itself is
//! `graspmatch_pipeline::build::label_datasets`).

use graspmatch_physics::PhysicsParams;

use crate::cli::PhysicsArgs;

/// The physics parameters of `args`: the file's, or the defaults, with overrides applied.
pub fn load_params(args: &PhysicsArgs) -> anyhow::Result<PhysicsParams> {
    let mut p = match &args.file {
        Some(path) => crate::params::read_toml(path, "physics parameters")?,
        None => PhysicsParams::default(),
    };
    if let Some(n) = args.trials {
        p.trial.trials = n;
    }
    p.validate().map_err(|e| match &args.file {
        Some(path) => anyhow::anyhow!("{}: {e}", path.display()),
        None => anyhow::anyhow!("{e}"),
    })?;
    Ok(p)
}
