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
    /// Build a feature database from object meshes (OBJ, STL, PLY; a folder means every
    /// mesh in it).
    BuildDb(BuildDbArgs),
    /// Write a PNG picture of one database grid (occupied cells as cubes, the gripper
    /// outlined), like the paper's Fig. 1(c, d).
    Render(RenderArgs),
    /// Inspect, check or merge database files.
    #[command(subcommand)]
    Db(DbCommand),
}

/// Arguments of `graspmatch build-db`.
#[derive(Debug, Args)]
pub struct BuildDbArgs {
    /// Mesh files or folders of them.
    #[arg(long, required = true, num_args = 1..)]
    pub objects: Vec<PathBuf>,
    /// The database file to write.
    #[arg(long)]
    pub out: PathBuf,
    /// Gripper: a preset (pr2, franka, robotiq-2f85) or a TOML/JSON file.
    #[arg(long, default_value = "pr2")]
    pub gripper: String,
    /// Seed of every random choice: the same inputs and seed give a byte-identical file.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Factor from the mesh files' units to metres (0.001 for millimetres).
    #[arg(long, default_value_t = 1.0)]
    pub scale: f32,
    /// Free-floating objects, no support plane (as in the paper).
    #[arg(long)]
    pub no_support_plane: bool,
    /// Good grasps kept per object (default 67).
    #[arg(long)]
    pub good: Option<usize>,
    /// Bad grasps kept per object, spread over the bad range (default 90).
    #[arg(long)]
    pub bad: Option<usize>,
    /// Colliding grasps kept per object (default 10).
    #[arg(long)]
    pub colliding: Option<usize>,
    /// Candidates evaluated per object at most (default 4000).
    #[arg(long)]
    pub max_candidates: Option<usize>,
    /// A TOML file of dataset parameters (sampling, quality metric, quotas).
    #[arg(long, value_name = "TOML")]
    pub dataset: Option<PathBuf>,
    /// Grid spec (and matching parameters recorded with it).
    #[command(flatten)]
    pub source: ParamsSource,
}

/// `graspmatch db ...`.
#[derive(Debug, Subcommand)]
pub enum DbCommand {
    /// Print a summary: counts, grid, gripper, and good/bad/colliding grasps per object.
    Info {
        /// The database file.
        db: PathBuf,
    },
    /// Check every checksum and every grid.
    Verify {
        /// The database file.
        db: PathBuf,
    },
    /// Merge databases with the same grid, gripper and labels into one.
    Merge(DbMergeArgs),
}

/// Arguments of `graspmatch db merge`.
#[derive(Debug, Args)]
pub struct DbMergeArgs {
    /// The databases to merge, in order.
    #[arg(required = true, num_args = 1..)]
    pub inputs: Vec<PathBuf>,
    /// The merged database to write.
    #[arg(long)]
    pub out: PathBuf,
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
    /// A database file to match against (queries are made from its entries); without it,
    /// a synthetic database of --db-grids grids.
    #[arg(long)]
    pub db: Option<PathBuf>,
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

/// Arguments of `graspmatch render`.
#[derive(Debug, Args)]
pub struct RenderArgs {
    /// The database file.
    #[arg(long)]
    pub db: PathBuf,
    /// Index of the entry to draw (`db info` lists the objects; entries are in build order).
    #[arg(long)]
    pub entry: usize,
    /// Pyramid level: 0 is the finest.
    #[arg(long, default_value_t = 0)]
    pub level: usize,
    /// The PNG file to write.
    #[arg(long)]
    pub out: PathBuf,
    /// Image side, pixels.
    #[arg(long, default_value_t = 640)]
    pub size: u32,
    /// Also draw empty cells (small green dots).
    #[arg(long)]
    pub show_empty: bool,
}
