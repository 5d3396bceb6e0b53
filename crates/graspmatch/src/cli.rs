//! Command-line arguments (clap derive). Raw arguments only: turning them into validated
//! configurations is each command's first step.

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand};

/// Tells whether a parallel-jaw grasp will hold, by matching the voxel grid around it
/// against a database of simulated grasps (Zhang, Ciocarlie and Hsiao).
#[derive(Debug, Parser)]
#[command(name = "graspmatch", version, about, max_term_width = 100)]
pub struct Cli {
    /// More log output on standard error (-v info, -vv debug); GRASPMATCH_LOG overrides.
    #[arg(short, long, action = clap::ArgAction::Count, global = true)]
    pub verbose: u8,
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Measure speed: `bench match` prints query grids per second and scan bandwidth.
    #[command(subcommand)]
    Bench(BenchCommand),
    /// Print matching parameters (a preset, or a TOML file after validation) as TOML.
    Params(ParamsArgs),
}

/// Benchmarks.
#[derive(Debug, Subcommand)]
pub enum BenchCommand {
    /// Matching speed against a database of synthetic solid-shape grids.
    Match(BenchMatchArgs),
}

/// Where matching parameters come from.
#[derive(Debug, Args, Clone)]
pub struct ParamsSource {
    /// A preset: zhang2011 (default) or zhang2011-20cm.
    #[arg(long, default_value = "zhang2011", conflicts_with = "params")]
    pub preset: String,
    /// A TOML file of matching parameters; unset fields keep the zhang2011 values.
    #[arg(long, value_name = "TOML")]
    pub params: Option<PathBuf>,
}

/// Arguments of `graspmatch params`.
#[derive(Debug, Args)]
pub struct ParamsArgs {
    /// Where the parameters come from.
    #[command(flatten)]
    pub source: ParamsSource,
}

/// Arguments of `graspmatch bench match`.
#[derive(Debug, Args)]
pub struct BenchMatchArgs {
    /// Number of synthetic database grids (the paper's database had 13,225).
    #[arg(long, default_value_t = 13_225)]
    pub db_grids: usize,
    /// Query grids matched with the fast pruned matcher (per thread setting).
    #[arg(long, default_value_t = 2_000)]
    pub queries: usize,
    /// Query grids matched with the exhaustive scan.
    #[arg(long, default_value_t = 60)]
    pub exhaustive_queries: usize,
    /// Query grids matched with the plain reference matcher (slow).
    #[arg(long, default_value_t = 4)]
    pub reference_queries: usize,
    /// Threads for the parallel figures (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Seed of the synthetic database and queries.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Matching parameters.
    #[command(flatten)]
    pub source: ParamsSource,
}
