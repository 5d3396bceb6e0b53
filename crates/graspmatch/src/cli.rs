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
    /// Score the grasps of a grasps file from sensor data against a database.
    Evaluate(EvaluateArgs),
    /// Propose candidate grasps from sensor data, score them, and write the best K.
    Plan(PlanArgs),
    /// Write the grid extracted from sensor data around one grasp (PLY of cells, PNG).
    Grid(GridArgs),
    /// Simulate a depth camera looking at meshes resting on a table: depth PNG,
    /// intrinsics, camera pose and a PCD cloud.
    Scan(ScanArgs),
    /// The paper's experiments and more: ideal grids, single-view scans, database size,
    /// pruning. Each writes a JSON report, a Markdown summary and plots.
    #[command(subcommand)]
    Experiment(ExperimentCommand),
    /// The main job on an embedded default: builds a small database from generated
    /// household shapes, runs small versions of both experiments, and writes the report
    /// and plots to ./graspmatch-demo/.
    Demo(DemoArgs),
    /// Inspect, check or merge database files.
    #[command(subcommand)]
    Db(DbCommand),
    /// Object meshes for databases: `objects generate` writes procedural household shapes.
    #[command(subcommand)]
    Objects(ObjectsCommand),
}

/// `graspmatch objects ...`.
#[derive(Debug, Subcommand)]
pub enum ObjectsCommand {
    /// Write watertight meshes (binary STL, metres) of household-like shapes: boxes,
    /// cylinders, balls, capsules, superquadrics, bottles, mugs, bowls, cutlery, markers,
    /// scissors-like tools, L/T/U brackets and blobs, 2 to 25 cm, with a manifest
    /// (objects.json: family, density, size, mass). The same seed gives the same files.
    Generate(GenerateArgs),
}

/// Arguments of `graspmatch objects generate`.
#[derive(Debug, Args)]
pub struct GenerateArgs {
    /// How many objects (the families take turns).
    #[arg(long, default_value_t = 100)]
    pub count: u64,
    /// Index of the first object: `--first 100 --count 100` continues a set of 100.
    #[arg(long, default_value_t = 0)]
    pub first: u64,
    /// Seed of the whole set.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// The folder to write into (made if missing).
    #[arg(long)]
    pub out: PathBuf,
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
    /// Build only shard K of N (`K/N`, 1 ≤ K ≤ N): the K-th of N contiguous runs of the
    /// mesh files in sorted order. `db merge` of shards 1 to N, in order, writes the file
    /// the whole build writes, byte for byte (docs/database-build.md).
    #[arg(long, value_name = "K/N")]
    pub shard: Option<Shard>,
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
    /// Downhill steps of local optimisation per good grasp, as a grasp planner's last step
    /// (default 0: keep the grasps as sampled; 128 gives a planner-style database whose own
    /// grasps match far better and arbitrary grasps worse; docs/database-build.md).
    #[arg(long)]
    pub refine_steps: Option<usize>,
    /// A TOML file of dataset parameters (sampling, quality metric, quotas).
    #[arg(long, value_name = "TOML")]
    pub dataset: Option<PathBuf>,
    /// Which labels the database matches with: the quality metric's verdict, the share of
    /// physics trials that held, or both stored (matching with the metric unless a query
    /// asks for `--labels physics`).
    #[arg(long, value_enum, default_value = "metric")]
    pub labels: LabelsArg,
    /// Physics trial parameters.
    #[command(flatten)]
    pub physics: PhysicsArgs,
    /// The score the database recommends to `evaluate` and `plan` (recorded in it).
    /// Default: `matching` when it matches with physics labels, else `hybrid` (the better of
    /// the two on the new-object benchmark in each case).
    #[arg(long, value_enum)]
    pub score: Option<ScoreArg>,
    /// Grid spec (and matching parameters recorded with it).
    #[command(flatten)]
    pub source: ParamsSource,
}

/// `evaluate --score`.
#[derive(Debug, Clone, Copy, clap::ValueEnum, PartialEq, Eq)]
pub enum ScoreArg {
    /// The graspable feature score (the paper's).
    Matching,
    /// The mean of the graspable feature score and the baseline's.
    Hybrid,
    /// The calibrated probability that the grasp holds (databases made by `db calibrate`).
    Probability,
}

/// `--preset`: a named set of matching parameters (`graspmatch_core::MatchConfig::preset`).
#[derive(Debug, Clone, Copy, clap::ValueEnum, PartialEq, Eq)]
pub enum PresetArg {
    /// The paper's parameters.
    #[value(name = "zhang2011")]
    Zhang2011,
    /// The paper's on a 20 cm cube.
    #[value(name = "zhang2011-20cm")]
    Zhang201120cm,
    /// 8× looser limits, a pool of 20, the collision veto.
    #[value(name = "relaxed")]
    Relaxed,
    /// `relaxed` matching each query's half turn and mirror images (the default).
    #[value(name = "relaxed-symmetric")]
    RelaxedSymmetric,
    /// `relaxed-symmetric` with a sharp neighbour weight.
    #[value(name = "relaxed-symmetric-sharp")]
    RelaxedSymmetricSharp,
}

impl PresetArg {
    /// Its name, as `MatchConfig::preset` knows it.
    pub fn name(self) -> &'static str {
        match self {
            PresetArg::Zhang2011 => "zhang2011",
            PresetArg::Zhang201120cm => "zhang2011-20cm",
            PresetArg::Relaxed => "relaxed",
            PresetArg::RelaxedSymmetric => "relaxed-symmetric",
            PresetArg::RelaxedSymmetricSharp => "relaxed-symmetric-sharp",
        }
    }
}

/// `--noise`: the simulated depth camera's noise model.
#[derive(Debug, Clone, Copy, clap::ValueEnum, PartialEq, Eq)]
pub enum NoiseArg {
    /// A perfect camera.
    None,
    /// A Kinect-class structured-light camera (1.5 mm at 1 m, 1 mm steps, 1 % dropout).
    Kinect,
    /// A stereo camera like the paper's: noisier, and blind along depth edges.
    Stereo,
}

impl NoiseArg {
    /// The noise model.
    pub fn model(self) -> graspmatch_sensor::simulate::NoiseModel {
        use graspmatch_sensor::simulate::NoiseModel;
        match self {
            NoiseArg::None => NoiseModel::none(),
            NoiseArg::Kinect => NoiseModel::kinect(),
            NoiseArg::Stereo => NoiseModel::stereo(),
        }
    }
}

/// `build-db --labels`.
#[derive(Debug, Clone, Copy, clap::ValueEnum, PartialEq, Eq)]
pub enum LabelsArg {
    /// The quality metric: 1 for energy in [0, 10], else 0.
    Metric,
    /// The share of physics trials that held.
    Physics,
    /// Both: the metric's labels for matching, the physics ones stored beside them.
    Both,
}

/// `experiment plan --resting`.
#[derive(Debug, Clone, Copy, clap::ValueEnum, PartialEq, Eq)]
pub enum RestingArg {
    /// The most probable of its stable poses, in every scene of an object (a shallow bowl
    /// upside down).
    MostProbable,
    /// One of its three most probable stable poses drawn by probability for each scene.
    Drawn,
}

impl From<RestingArg> for graspmatch_eval::planning::Resting {
    fn from(r: RestingArg) -> Self {
        match r {
            RestingArg::MostProbable => Self::MostProbable,
            RestingArg::Drawn => Self::Drawn,
        }
    }
}

/// Physics trial parameters on the command line.
#[derive(Debug, Clone, Args)]
pub struct PhysicsArgs {
    /// A TOML file of physics parameters (`[object]` and `[trial]` tables; docs/physics.md).
    #[arg(long = "physics", value_name = "TOML")]
    pub file: Option<PathBuf>,
    /// Trials per grasp (the nominal pose, then perturbed ones); overrides the file.
    #[arg(long)]
    pub trials: Option<u32>,
}

/// Which of a database's label sets a query matches with.
#[derive(Debug, Clone, Copy, clap::ValueEnum, PartialEq, Eq, Default)]
pub enum MatchLabelsArg {
    /// The labels the database was built to match with.
    #[default]
    Stored,
    /// The quality metric's verdict.
    Metric,
    /// The share of physics trials that held (databases built with physics labels).
    Physics,
}

impl MatchLabelsArg {
    /// The database's label set this names.
    pub fn set(self) -> graspmatch_db::LabelSet {
        match self {
            MatchLabelsArg::Stored => graspmatch_db::LabelSet::Stored,
            MatchLabelsArg::Metric => graspmatch_db::LabelSet::Metric,
            MatchLabelsArg::Physics => graspmatch_db::LabelSet::Physics,
        }
    }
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
    /// Build the coarse index beside a database (DB.idx): pruned matching then counts only
    /// the entries that can be kept at the coarsest level, with the same results. Written
    /// by build-db and db merge for databases of 50,000 grids or more, where it pays.
    Index {
        /// The database file.
        db: PathBuf,
    },
    /// Build, once, a general-purpose calibrated database for a gripper from generated
    /// household objects, kept in a cache folder; later runs print its path. `evaluate`
    /// and `plan` use it when no --db is given.
    Default(DefaultDbArgs),
    /// Fit the probability that a grasp holds on training objects (one noisy view each,
    /// physics trials, their own grasps left out of matching) and write the database with
    /// the model in it: `evaluate` and `plan` then score by it (`--score probability`).
    Calibrate(CalibrateArgs),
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
    /// Grid extraction speed: one simulated 640x480 view, many grasps; and `evaluate` end
    /// to end.
    Extract(BenchExtractArgs),
    /// Planning speed: one simulated 640x480 view of three objects to the top 10 grasps,
    /// time per stage.
    Plan(BenchPlanArgs),
    /// Physics trial speed on one core and on all, against a 5x finer time step (the
    /// reference), with the labels' agreement between the two.
    Physics(BenchPhysicsArgs),
    /// Matching time and memory against database size (synthetic solid-shape grids, one
    /// growing database): pruned with the paper's and the default settings, exhaustive.
    Scaling(BenchScalingArgs),
}

/// Arguments of `graspmatch bench scaling`.
#[derive(Debug, Args)]
pub struct BenchScalingArgs {
    /// Database sizes, grids, comma-separated (each a prefix of the next).
    #[arg(long, value_delimiter = ',', default_values_t = [10_000usize, 100_000, 1_000_000])]
    pub sizes: Vec<usize>,
    /// Queries matched pruned at each size.
    #[arg(long, default_value_t = 400)]
    pub queries: usize,
    /// Queries matched exhaustively at each size.
    #[arg(long, default_value_t = 8)]
    pub exhaustive_queries: usize,
    /// Seed of the synthetic grids.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Folder for scaling.json, scaling.md and scaling.png/.svg.
    #[arg(long)]
    pub out_dir: PathBuf,
}

/// Arguments of `graspmatch bench physics`.
#[derive(Debug, Args)]
pub struct BenchPhysicsArgs {
    /// Mesh files or folders; without them, the demo's generated household shapes.
    #[arg(long, num_args = 1..)]
    pub objects: Vec<PathBuf>,
    /// Grasps per object (half good, half bad by the metric, where the object has them).
    #[arg(long, default_value_t = 16)]
    pub grasps: usize,
    /// Physics parameters.
    #[command(flatten)]
    pub physics: PhysicsArgs,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// Arguments of `graspmatch bench plan`.
#[derive(Debug, Args)]
pub struct BenchPlanArgs {
    /// A database; without it, a synthetic one of --db-grids grids.
    #[arg(long)]
    pub db: Option<PathBuf>,
    /// Size of the synthetic database (grids; `--grids` is the same).
    #[arg(long, visible_alias = "grids", default_value_t = 13_225)]
    pub db_grids: usize,
    /// Candidates to score.
    #[arg(long, default_value_t = 500)]
    pub candidates: usize,
    /// Print one JSON object per parameter set instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// Arguments of `graspmatch bench extract`.
#[derive(Debug, Args)]
pub struct BenchExtractArgs {
    /// Grasps to extract grids for.
    #[arg(long, default_value_t = 100)]
    pub grasps: usize,
    /// A database for the end-to-end `evaluate` timing; without it, a synthetic one of
    /// --db-grids grids.
    #[arg(long)]
    pub db: Option<PathBuf>,
    /// Size of the synthetic database for the end-to-end timing.
    #[arg(long, default_value_t = 13_225)]
    pub db_grids: usize,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// Arguments of `graspmatch evaluate`.
#[derive(Debug, Args)]
pub struct EvaluateArgs {
    /// The database file (default: the one `graspmatch db default` built for the gripper).
    #[arg(long)]
    pub db: Option<PathBuf>,
    /// The grasps file.
    #[arg(long)]
    pub grasps: PathBuf,
    /// Where to write the scores (default: standard output).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Refuse a database built for another gripper (a preset name or a file).
    #[arg(long)]
    pub gripper: Option<String>,
    /// What `score` is: the graspable feature score, or its mean with the database-free
    /// baseline's (`hybrid`). Default: the one the database records, else `hybrid`. The
    /// baseline's own score is always written beside it.
    #[arg(long, value_enum)]
    pub score: Option<ScoreArg>,
    /// Matching mode.
    #[arg(long, value_enum, default_value = "pruned")]
    pub mode: ModeArg,
    /// Sensor input.
    #[command(flatten)]
    pub sensor: crate::sensor_args::SensorArgs,
    /// Which of the database's labels to match with: those it was built with, the quality
    /// metric's, or the physics trials' (databases built with `--labels both` hold both).
    #[arg(long, value_enum, default_value = "stored")]
    pub match_labels: MatchLabelsArg,
    /// Matching parameters (default: those the database was built with).
    #[command(flatten)]
    pub source: ParamsSource,
}

/// `--mode`.
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum ModeArg {
    /// The paper's hierarchical pruning.
    Pruned,
    /// Exact k nearest neighbours over the whole database.
    Exhaustive,
}

/// Arguments of `graspmatch grid`.
#[derive(Debug, Args)]
pub struct GridArgs {
    /// The grasps file.
    #[arg(long)]
    pub grasps: PathBuf,
    /// The id of the grasp (default: the first).
    #[arg(long)]
    pub id: Option<String>,
    /// A PLY file of the known cells' centres (gripper frame), coloured by state.
    #[arg(long)]
    pub out_ply: Option<PathBuf>,
    /// A PNG picture of the grid (occupied red, unknown blue).
    #[arg(long)]
    pub out_png: Option<PathBuf>,
    /// Gripper drawn in the picture (preset or file).
    #[arg(long, default_value = "pr2")]
    pub gripper: String,
    /// Sensor input.
    #[command(flatten)]
    pub sensor: crate::sensor_args::SensorArgs,
    /// Grid spec.
    #[command(flatten)]
    pub source: ParamsSource,
}

/// Arguments of `graspmatch scan`.
#[derive(Debug, Args)]
pub struct ScanArgs {
    /// Meshes to place on the table, each in its most probable resting pose.
    #[arg(long, required = true, num_args = 1..)]
    pub objects: Vec<PathBuf>,
    /// Factor from the mesh files' units to metres.
    #[arg(long, default_value_t = 1.0)]
    pub scale: f32,
    /// Where the camera is, x,y,z in the table frame (the table is z = 0).
    #[arg(long, default_value = "0.6,-0.3,0.5", value_parser = crate::sensor_args::parse_vec3_arg)]
    pub eye: glam::Vec3,
    /// What it looks at.
    #[arg(long, default_value = "0,0,0.05", value_parser = crate::sensor_args::parse_vec3_arg)]
    pub target: glam::Vec3,
    /// Noise model of the simulated depth camera.
    #[arg(long, value_enum, default_value = "kinect")]
    pub noise: NoiseArg,
    /// Seed of the noise.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Folder to write depth.png, intrinsics.json, camera_pose.json and cloud.pcd into.
    #[arg(long)]
    pub out_dir: PathBuf,
}

/// Where matching parameters come from.
#[derive(Debug, Args, Clone)]
pub struct ParamsSource {
    /// A preset: relaxed-symmetric (the default: the best on objects the database never
    /// held), zhang2011 (the paper's), zhang2011-20cm, relaxed (8× looser
    /// limits, a pool of 20, and a score of 0 for grasps whose open gripper hits an occupied
    /// cell), relaxed-symmetric (relaxed, also matching each query's half turn and mirror
    /// images: the most accurate on sampled databases, 4× the matching cost), or
    /// relaxed-symmetric-sharp (that with a sharp neighbour weight: for planner-style
    /// databases built with --refine-steps); see README.
    #[arg(long, value_enum, conflicts_with = "params")]
    pub preset: Option<PresetArg>,
    /// A TOML file of matching parameters; unset fields keep the zhang2011 (paper's) values.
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
    #[arg(long, alias = "grids", default_value_t = 13_225)]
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

/// `graspmatch experiment ...`.
#[derive(Debug, Subcommand)]
pub enum ExperimentCommand {
    /// Paper IV.A: every database grasp's ideal grid (surface occupied, interior unknown,
    /// outside empty) matched against the rest of the database.
    Ideal(IdealArgs),
    /// Paper IV.B: simulated single-view scans of each object; 8 good and 8 bad grasps a
    /// scan; grids from the scan; leave-one-object-out.
    SingleView(SingleViewArgs),
    /// Accuracy and speed as the database grows (pruned and exhaustive).
    DbSize(DbSizeArgs),
    /// What the pruning schedule costs against the exhaustive k nearest neighbours.
    Pruning(PruningArgs),
    /// The new-object benchmark: test objects the database does not hold, one noisy view a
    /// scene, grasps from the planner, perturbed and at random, physics trials on the true
    /// mesh as the truth; ROC AUC, AP, top-1 per scene, calibration, per family and against
    /// the number of objects in the database.
    Generalisation(GeneralisationArgs),
    /// The quality metric against physics trials: confusion table, share held per quality
    /// bin, the paper's "energy 10 to 20 often succeeds" checked (needs a database built
    /// with `--labels physics` or `both`).
    Labels(LabelsExperimentArgs),
    /// The planning benchmark: `plan` with its defaults on single-view scenes of test
    /// objects the database does not hold, alone and in clutter; the first grasps executed
    /// in physics on the true meshes; top-1 and top-5 held, scenes without a grasp, time
    /// per scene, per family.
    Plan(PlanExperimentArgs),
    /// Grasps of test objects tried in the physics trial, written with the convex parts,
    /// poses, masses and the trial's parameters, for `scripts/mujoco_crosscheck.py` to run
    /// the same trials in MuJoCo.
    PhysicsExport(PhysicsExportArgs),
}

/// Arguments of `experiment physics-export`.
#[derive(Debug, Args)]
pub struct PhysicsExportArgs {
    /// Meshes (files or folders).
    #[arg(long, required = true, num_args = 1..)]
    pub objects: Vec<PathBuf>,
    /// Factor from the meshes' units to metres.
    #[arg(long, default_value_t = 1.0)]
    pub scale: f32,
    /// Grasps tried per object (three in four planner candidates, the rest perturbed).
    #[arg(long, default_value_t = 8)]
    pub per_object: usize,
    /// Gripper preset or file.
    #[arg(long, default_value = "pr2")]
    pub gripper: String,
    /// Seed of the views and grasps.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Physics trial parameters.
    #[command(flatten)]
    pub physics: PhysicsArgs,
    /// The JSON file to write.
    #[arg(long)]
    pub out: PathBuf,
}

/// Arguments of `experiment plan`.
#[derive(Debug, Args)]
pub struct PlanExperimentArgs {
    /// The database (default: the one `graspmatch db default` built); it must not hold the
    /// test objects (checked by file digest).
    #[arg(long)]
    pub db: Option<PathBuf>,
    /// Test meshes (files or folders): objects the database was not built from.
    #[arg(long, required = true, num_args = 1..)]
    pub objects: Vec<PathBuf>,
    /// Factor from the meshes' units to metres.
    #[arg(long, default_value_t = 1.0)]
    pub scale: f32,
    /// Single-object scenes (views) per object.
    #[arg(long, default_value_t = 1)]
    pub views: usize,
    /// Clutter scenes (3-6 test objects each, near or touching).
    #[arg(long, default_value_t = 10)]
    pub clutter: usize,
    /// Antipodal grasps of each single object's true mesh tried in physics, at most, to
    /// tell objects the gripper cannot hold at all from the planner's misses (0: not asked)
    #[arg(long, default_value_t = 48)]
    pub holdable_tries: usize,
    /// Also write each scene into this folder (`scene-NNN/`: depth.png, intrinsics.json,
    /// camera_pose.json as `scan` writes them, the true meshes placed as object-K.stl, and
    /// result.json with the grasps executed), to replay one with `plan --depth`.
    #[arg(long)]
    pub save_scenes: Option<PathBuf>,
    /// Grasps executed per scene, best first.
    #[arg(long, default_value_t = 5)]
    pub top: usize,
    /// Candidates `plan` scores per scene.
    #[arg(long, default_value_t = 500)]
    pub candidates: usize,
    /// The score grasps are ranked by (default: the database's).
    #[arg(long, value_enum)]
    pub score: Option<ScoreArg>,
    /// Noise model of the simulated depth camera.
    #[arg(long, value_enum, default_value = "kinect")]
    pub noise: NoiseArg,
    /// Seed of the scenes and trials.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Which stable pose each object rests in.
    #[arg(long, value_enum, default_value = "most-probable")]
    pub resting: RestingArg,
    /// Physics trial parameters.
    #[command(flatten)]
    pub physics: PhysicsArgs,
    /// Which of the database's labels to match with.
    #[arg(long, value_enum, default_value = "stored")]
    pub match_labels: MatchLabelsArg,
    /// Matching parameters (default: the database's).
    #[command(flatten)]
    pub source: ParamsSource,
    /// Where to write plan.md, plan.json and the plot.
    #[arg(long, default_value = "experiments")]
    pub out_dir: PathBuf,
}

/// The scenes and grasps of the new-object benchmark (and of calibration).
#[derive(Debug, Clone, Args)]
pub struct SceneArgs {
    /// Factor from the meshes' units to metres.
    #[arg(long, default_value_t = 1.0)]
    pub scale: f32,
    /// Scenes (views) per object.
    #[arg(long, default_value_t = 1)]
    pub views: usize,
    /// Planner candidates scored (and tried) per scene.
    #[arg(long, default_value_t = 32)]
    pub planner: usize,
    /// Perturbed planner candidates per scene.
    #[arg(long, default_value_t = 12)]
    pub perturbed: usize,
    /// Random grasps per scene.
    #[arg(long, default_value_t = 12)]
    pub random: usize,
    /// Noise model of the simulated depth camera.
    #[arg(long, value_enum, default_value = "kinect")]
    pub noise: NoiseArg,
    /// Seed of the scenes, grasps and trials.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Physics trial parameters.
    #[command(flatten)]
    pub physics: PhysicsArgs,
    /// Which of the database's labels to match with.
    #[arg(long, value_enum, default_value = "stored")]
    pub match_labels: MatchLabelsArg,
    /// Matching parameters (default: the database's).
    #[command(flatten)]
    pub source: ParamsSource,
}

/// Arguments of `experiment generalisation`.
#[derive(Debug, Args)]
pub struct GeneralisationArgs {
    /// The database (it must not hold the test objects: checked by file digest).
    #[arg(long, required_unless_present = "from_json")]
    pub db: Option<PathBuf>,
    /// Test meshes (files or folders): objects the database was not built from.
    #[arg(long, required_unless_present = "from_json", num_args = 1..)]
    pub objects: Vec<PathBuf>,
    /// Write the report and plots again from a generalisation.json of an earlier run,
    /// running nothing.
    #[arg(long, value_name = "JSON", conflicts_with_all = ["db", "objects"])]
    pub from_json: Option<PathBuf>,
    /// Take the physics outcomes from a generalisation.json of an earlier run of the same
    /// scenes (same objects, seed and scene parameters): grasps found there by scene and
    /// exact pose are not tried again, so a run that changes only the database or the
    /// matching takes minutes instead of the trials' time.
    #[arg(long, value_name = "JSON", conflicts_with = "from_json")]
    pub truth_from: Option<PathBuf>,
    /// Sub-database sizes, in objects (the whole database is always scored too).
    #[arg(long, value_delimiter = ',', default_values_t = vec![10usize, 100, 1000])]
    pub object_counts: Vec<usize>,
    /// Where to write generalisation.md, generalisation.json and the plots.
    #[arg(long, default_value = "experiments")]
    pub out_dir: PathBuf,
    /// Scenes, grasps, physics and matching.
    #[command(flatten)]
    pub scenes: SceneArgs,
}

/// Arguments of `db default`.
#[derive(Debug, Args)]
pub struct DefaultDbArgs {
    /// Gripper preset (pr2, franka, robotiq-2f85).
    #[arg(long, default_value = "pr2")]
    pub gripper: String,
    /// Generated objects it is built from (100 with physics labels take about 25 minutes on
    /// 2 cores; with metric labels, 1,000 take about an hour).
    #[arg(long, default_value_t = 100)]
    pub objects: u64,
    /// The labels it matches with: the share of physics trials that held (the default: on
    /// new objects 90 objects so labelled beat 1,005 labelled by the metric, README) or the
    /// quality metric's (about 6 times faster to build).
    #[arg(long, value_enum, default_value = "physics")]
    pub labels: LabelsArg,
    /// The cache folder (default: $GRASPMATCH_CACHE, else $XDG_CACHE_HOME/graspmatch, else
    /// ~/.cache/graspmatch).
    #[arg(long)]
    pub cache: Option<PathBuf>,
    /// Build again even if the cached database exists.
    #[arg(long)]
    pub rebuild: bool,
    /// Fit the calibration again on the cached database (a few minutes: its grids are kept),
    /// e.g. after an upgrade whose model reads more of the scene.
    #[arg(long, conflicts_with = "rebuild")]
    pub recalibrate: bool,
    /// Tune the cell distance and the neighbour vote on the calibration objects before
    /// fitting (`db calibrate --tune`).
    #[arg(long)]
    pub tune: bool,
    /// Physics trials per grasp, for the labels and the calibration (default: the physics
    /// parameters' 3). Fewer is faster and noisier; another count names another cached file
    /// (`default-pr2-physics-t1-100.gmdb`), used without `--db` only when no default one is.
    #[arg(long)]
    pub trials: Option<u32>,
    /// A TOML file of dataset parameters (grasps per object, sampling, quality metric), as
    /// for `build-db`: a smaller database builds faster, a larger one may match better.
    /// Another dataset names another cached file (`...-physics-d<digest>-100.gmdb`).
    #[arg(long, value_name = "TOML")]
    pub dataset: Option<PathBuf>,
    /// Noisy views of each calibration object (default 2); another count names another
    /// cached file (`...-v1-100.gmdb`).
    #[arg(long)]
    pub views: Option<usize>,
}

/// Arguments of `db calibrate`.
#[derive(Debug, Args)]
pub struct CalibrateArgs {
    /// The database.
    #[arg(long)]
    pub db: PathBuf,
    /// Training meshes the database was built from (matched by digest): each is scanned,
    /// its grasps tried in physics, and matched with its own grasps left out.
    #[arg(long, required = true, num_args = 1..)]
    pub objects: Vec<PathBuf>,
    /// The calibrated database to write (a copy of --db with the model in its record).
    #[arg(long)]
    pub out: PathBuf,
    /// Before fitting, choose the region of the gripper frame that weighs more in the cell
    /// distance, its weight, the neighbour pool and the neighbour weight on these objects
    /// (leave-objects-out cross-validation); the database then records the parameters
    /// chosen, which `evaluate` and `plan` use.
    #[arg(long)]
    pub tune: bool,
    /// Where to write the tuning's report (tuning.md, tuning.json).
    #[arg(long, requires = "tune")]
    pub tune_report: Option<PathBuf>,
    /// A calibration.json of an earlier run on the same objects and scenes: its physics
    /// outcomes are reused (grasps found there by scene and exact pose are not tried again).
    #[arg(long, value_name = "JSON")]
    pub truth_from: Option<PathBuf>,
    /// Where to write calibration.json: the model and every grasp it was fitted on.
    #[arg(long, value_name = "DIR")]
    pub report_dir: Option<PathBuf>,
    /// Scenes, grasps, physics and matching.
    #[command(flatten)]
    pub scenes: SceneArgs,
}

/// Arguments of `experiment labels`.
#[derive(Debug, Args)]
pub struct LabelsExperimentArgs {
    /// The database, built with physics labels.
    #[arg(long)]
    pub db: PathBuf,
    /// Where to write labels.md, labels.json and the plot.
    #[arg(long, default_value = "experiments")]
    pub out_dir: PathBuf,
}

/// `--protocol`.
#[derive(Debug, Clone, Copy, clap::ValueEnum, PartialEq, Eq)]
pub enum ProtocolArg {
    /// Leave the grasp itself out (the paper's protocol).
    Grasp,
    /// Leave every grasp of the same object out.
    Object,
    /// Both, one report each.
    Both,
}

impl ProtocolArg {
    /// Whether `protocol` is one of those asked for.
    pub fn includes(self, protocol: graspmatch_eval::experiments::Protocol) -> bool {
        use graspmatch_eval::experiments::Protocol;
        match self {
            ProtocolArg::Both => true,
            ProtocolArg::Grasp => protocol == Protocol::LeaveOneGraspOut,
            ProtocolArg::Object => protocol == Protocol::LeaveOneObjectOut,
        }
    }
}

/// Arguments of `experiment ideal`.
#[derive(Debug, Args)]
pub struct IdealArgs {
    /// The database.
    #[arg(long)]
    pub db: PathBuf,
    /// Leave-one-out protocol.
    #[arg(long, value_enum, default_value = "both")]
    pub protocol: ProtocolArg,
    /// Matching mode.
    #[arg(long, value_enum, default_value = "pruned")]
    pub mode: ModeArg,
    /// Score every N-th database grasp (1: all).
    #[arg(long, default_value_t = 1)]
    pub stride: usize,
    /// Take the queries from this database instead (built from the same meshes, e.g. with
    /// `--refine-steps 0`): leave one object out then leaves out `--db`'s grasps of the
    /// query's mesh, leave one grasp out nothing.
    #[arg(long, value_name = "DB")]
    pub queries: Option<PathBuf>,
    /// Where to write the report (.md, .json) and the plots.
    #[arg(long, default_value = "experiments")]
    pub out_dir: PathBuf,
    /// Which of the database's labels to match with: those it was built with, the quality
    /// metric's, or the physics trials' (databases built with `--labels both` hold both).
    #[arg(long, value_enum, default_value = "stored")]
    pub match_labels: MatchLabelsArg,
    /// Matching parameters (default: the database's).
    #[command(flatten)]
    pub source: ParamsSource,
}

/// Arguments of `experiment single-view`.
#[derive(Debug, Args)]
pub struct SingleViewArgs {
    /// The database.
    #[arg(long)]
    pub db: PathBuf,
    /// The meshes the database was built from (files or folders), matched by file name and
    /// checked by digest.
    #[arg(long, required = true, num_args = 1..)]
    pub objects: Vec<PathBuf>,
    /// Factor from the mesh files' units to metres (as given to build-db).
    #[arg(long, default_value_t = 1.0)]
    pub scale: f32,
    /// Scans per object.
    #[arg(long, default_value_t = 3)]
    pub views: usize,
    /// Good and bad grasps per scan (each).
    #[arg(long, default_value_t = 8)]
    pub per_class: usize,
    /// Noise model of the simulated depth camera.
    #[arg(long, value_enum, default_value = "kinect")]
    pub noise: NoiseArg,
    /// Seed of the grasp choice and the noise.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Leave-one-out protocol (grasp or object).
    #[arg(long, value_enum, default_value = "object")]
    pub protocol: ProtocolArg,
    /// Where to write the report (.md, .json) and the plots.
    #[arg(long, default_value = "experiments")]
    pub out_dir: PathBuf,
    /// Which of the database's labels to match with: those it was built with, the quality
    /// metric's, or the physics trials' (databases built with `--labels both` hold both).
    #[arg(long, value_enum, default_value = "stored")]
    pub match_labels: MatchLabelsArg,
    /// Matching parameters (default: the database's).
    #[command(flatten)]
    pub source: ParamsSource,
}

/// Arguments of `experiment db-size`.
#[derive(Debug, Args)]
pub struct DbSizeArgs {
    /// The database (sub-databases are drawn from it).
    #[arg(long)]
    pub db: PathBuf,
    /// Database sizes (those above the database's size are skipped).
    #[arg(long, value_delimiter = ',', default_values_t = vec![1000usize, 3000, 10000, 30000, 100000])]
    pub sizes: Vec<usize>,
    /// Ideal queries per size.
    #[arg(long, default_value_t = 400)]
    pub queries: usize,
    /// What each query leaves out of the sub-database: the grasp itself (the paper's
    /// protocol), its whole object, or both.
    #[arg(long, value_enum, default_value = "both")]
    pub protocol: ProtocolArg,
    /// Seed of the sub-databases and queries.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Where to write the report and plots.
    #[arg(long, default_value = "experiments")]
    pub out_dir: PathBuf,
    /// Matching parameters (default: the database's).
    #[command(flatten)]
    pub source: ParamsSource,
}

/// Arguments of `experiment pruning`.
#[derive(Debug, Args)]
pub struct PruningArgs {
    /// The database.
    #[arg(long)]
    pub db: PathBuf,
    /// Score every N-th database grasp.
    #[arg(long, default_value_t = 5)]
    pub stride: usize,
    /// Where to write the report and plots.
    #[arg(long, default_value = "experiments")]
    pub out_dir: PathBuf,
    /// Matching parameters (default: the database's).
    #[command(flatten)]
    pub source: ParamsSource,
}

/// Arguments of `graspmatch demo`.
#[derive(Debug, Args)]
pub struct DemoArgs {
    /// Where to write everything.
    #[arg(long, default_value = "graspmatch-demo")]
    pub out_dir: PathBuf,
    /// Seed of the whole demo.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// A smaller run of every step (a third of the grasps, one physics trial each, one
    /// view an object, four new objects): a smoke test of the whole pipeline; its figures
    /// are not the demo's.
    #[arg(long)]
    pub quick: bool,
}

/// Arguments of `graspmatch plan`.
#[derive(Debug, Args)]
pub struct PlanArgs {
    /// The database file (default: the one `graspmatch db default` built for the gripper).
    #[arg(long)]
    pub db: Option<PathBuf>,
    /// How many grasps to return, best first.
    #[arg(long, default_value_t = 10)]
    pub top: usize,
    /// Candidates to score, at most (collision-free against what was seen and against
    /// unseen space next to observed surfaces).
    #[arg(long, default_value_t = 500)]
    pub candidates: usize,
    /// The least score a returned grasp must have; objects whose every candidate scores
    /// below it are refused (default: 0.2 when ranking by calibrated probability, else 0).
    #[arg(long)]
    pub min_score: Option<f64>,
    /// When no grasp is found (exit status 3), still write a grasps file with no grasps.
    #[arg(long)]
    pub write_empty: bool,
    /// A PNG of the scene from near the sensor with the returned grasps' open grippers
    /// drawn on the observed points (the first green, the others orange).
    #[arg(long, value_name = "PNG")]
    pub scene_png: Option<PathBuf>,
    /// Where to write the grasps file (default: standard output).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Only grasp points inside this box: xmin,ymin,zmin,xmax,ymax,zmax (world frame).
    #[arg(long, value_parser = parse_region, allow_hyphen_values = true)]
    pub region: Option<Region>,
    /// Only grasp this object cluster (0 = the largest).
    #[arg(long)]
    pub cluster: Option<usize>,
    /// Explain a returned grasp (its id, e.g. p0): print its nearest database matches.
    #[arg(long)]
    pub explain: Option<String>,
    /// With --explain: a PNG of the query grid beside its best matches (paper's Fig. 2).
    #[arg(long)]
    pub explain_png: Option<PathBuf>,
    /// The score grasps are ranked by and written with: the graspable feature score
    /// (`matching`, the paper's) or its mean with the database-free baseline's (`hybrid`).
    /// Default: the one the database records, else `hybrid`.
    #[arg(long, value_enum)]
    pub score: Option<ScoreArg>,
    /// Seed of the candidate sampling.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Sensor input.
    #[command(flatten)]
    pub sensor: crate::sensor_args::SensorArgs,
    /// Which of the database's labels to match with: those it was built with, the quality
    /// metric's, or the physics trials' (databases built with `--labels both` hold both).
    #[arg(long, value_enum, default_value = "stored")]
    pub match_labels: MatchLabelsArg,
    /// Matching parameters (default: the database's).
    #[command(flatten)]
    pub source: ParamsSource,
}

/// One of `count` deterministic pieces of a database build (`--shard K/N`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// Which piece, 1 to `count`.
    pub index: usize,
    /// How many pieces.
    pub count: usize,
}

impl Shard {
    /// The files of this shard among `len` sorted mesh files: a contiguous run, so that the
    /// shards in order hold the files in order.
    pub fn range(&self, len: usize) -> std::ops::Range<usize> {
        let at = |k: usize| k * len / self.count;
        at(self.index - 1)..at(self.index)
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl std::str::FromStr for Shard {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let bad = || format!("{s:?} is not K/N with 1 <= K <= N (e.g. 2/8)");
        let (k, n) = s.split_once('/').ok_or_else(bad)?;
        let index: usize = k.trim().parse().map_err(|_| bad())?;
        let count: usize = n.trim().parse().map_err(|_| bad())?;
        if index == 0 || index > count || count > 1 << 20 {
            return Err(bad());
        }
        Ok(Self { index, count })
    }
}

#[cfg(test)]
mod tests {
    use super::Shard;

    /// The shards of any file count are contiguous, in order, and cover every file once.
    #[test]
    fn shards_partition_the_files_in_order() {
        for len in 0..40 {
            for count in 1..12 {
                let mut next = 0;
                for index in 1..=count {
                    let r = Shard { index, count }.range(len);
                    assert_eq!(r.start, next, "{index}/{count} of {len}");
                    assert!(r.len() <= len.div_ceil(count));
                    next = r.end;
                }
                assert_eq!(next, len);
            }
        }
        assert_eq!("3/8".parse::<Shard>(), Ok(Shard { index: 3, count: 8 }));
        for bad in ["0/8", "9/8", "8", "a/b", "1/0", ""] {
            assert!(bad.parse::<Shard>().is_err(), "{bad}");
        }
    }
}

/// `plan --region`: a box in the world frame, metres, `[min, max]` corners.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Region(pub [[f32; 3]; 2]);

/// Parses `xmin,ymin,zmin,xmax,ymax,zmax`: six finite numbers, each min at most its max.
pub fn parse_region(s: &str) -> Result<Region, String> {
    let v: Vec<f32> = s
        .split(',')
        .map(|x| x.trim().parse::<f32>())
        .collect::<Result<_, _>>()
        .map_err(|e| format!("not a number in '{s}': {e}"))?;
    match v[..] {
        [x0, y0, z0, x1, y1, z1]
            if v.iter().all(|x| x.is_finite()) && x0 <= x1 && y0 <= y1 && z0 <= z1 =>
        {
            Ok(Region([[x0, y0, z0], [x1, y1, z1]]))
        }
        _ => Err(format!(
            "'{s}': needs xmin,ymin,zmin,xmax,ymax,zmax (six finite numbers, min <= max)"
        )),
    }
}

#[cfg(test)]
mod region_tests {
    use super::*;

    #[test]
    fn regions_are_six_finite_numbers_with_min_at_most_max() {
        assert_eq!(
            parse_region("-0.1,-0.2,0,0.1,0.2,0.3"),
            Ok(Region([[-0.1, -0.2, 0.0], [0.1, 0.2, 0.3]]))
        );
        for bad in [
            "1,2,3",
            "0,0,0,1,1,NaN",
            "0,0,0,1,1,inf",
            "1,0,0,0,1,1",
            "a,b,c,d,e,f",
            "",
        ] {
            let e = parse_region(bad).expect_err(bad);
            assert!(e.contains(bad) || bad.is_empty(), "{e}");
        }
        // The flag takes negative corners.
        let cli = Cli::try_parse_from([
            "graspmatch",
            "plan",
            "--cloud",
            "c.pcd",
            "--region",
            "-1,-1,-1,1,1,1",
        ])
        .expect("parsed");
        let Command::Plan(p) = cli.command else {
            panic!("plan")
        };
        assert_eq!(p.region, Some(Region([[-1.0; 3], [1.0; 3]])));
    }
}
