//! `graspmatch`: the command-line front end. Thin by design: arguments are parsed into a
//! validated configuration and handed to the libraries; every error is printed once, on one
//! line, and the process exits with status 2 (3 when `plan` found no grasp).

mod bench;
mod bench_physics;
mod bench_scaling;
mod build_db;
mod cli;
mod db_cmd;
mod evaluate;
mod experiment;
mod grasps_io;
mod grid_cmd;
mod gripper_arg;
mod objects_cmd;
mod params;
mod physics_labels;
mod plan_cmd;
mod progress;
mod render_cmd;
mod scan_cmd;
mod sensor_args;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    // A closed standard output (`graspmatch ... | head`) ends the process quietly with
    // status 141, as other Unix tools do, instead of a failed print: Rust starts with
    // SIGPIPE ignored.
    #[cfg(unix)]
    // SAFETY: restoring the default disposition of SIGPIPE before any thread starts; no
    // handler is installed, so nothing can run in signal context.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    // A memory-mapped database (over 4 GiB) truncated by another program under this
    // process: one error line and exit 2, not death by the signal.
    graspmatch_db::exit_on_sigbus(
        b"graspmatch: error: a memory-mapped database file was truncated or rewritten in place by another program while in use; stopped\n",
    );
    // A panic is a bug; still say it on one line.
    std::panic::set_hook(Box::new(|info| {
        let msg = info.to_string().replace('\n', " ");
        eprintln!("graspmatch: internal error (please report): {msg}");
    }));
    let cli = match cli::Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) if !e.use_stderr() => {
            // --help and --version: print as clap does, exit 0.
            let _ = e.print();
            return ExitCode::SUCCESS;
        }
        Err(e) => {
            let text = e.render().to_string();
            let first = text
                .lines()
                .next()
                .unwrap_or("bad usage")
                .trim_start_matches("error: ");
            eprintln!("graspmatch: error: {first} (see graspmatch --help)");
            return ExitCode::from(2);
        }
    };
    init_logging(cli.verbose);
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("graspmatch: error: {}", one_line(&err));
            // Stopped by Ctrl-C (nothing written): the shell's status for SIGINT.
            if build_db::was_interrupted() {
                ExitCode::from(130)
            // "Nothing to grasp here" is an answer, not bad input.
            } else if err.downcast_ref::<plan_cmd::NoGrasp>().is_some() {
                ExitCode::from(3)
            } else {
                ExitCode::from(2)
            }
        }
    }
}

/// The error chain on one line, each cause once (library errors often already include
/// their source's text).
fn one_line(err: &anyhow::Error) -> String {
    let mut line = String::new();
    for cause in err.chain() {
        let text = cause.to_string().replace('\n', " ");
        if line.contains(&text) {
            continue;
        }
        if !line.is_empty() {
            line.push_str(": ");
        }
        line.push_str(&text);
    }
    line
}

fn init_logging(verbose: u8) {
    use tracing_subscriber::EnvFilter;
    let default = match verbose {
        0 => "warn",
        1 => "info",
        _ => "debug",
    };
    let filter =
        EnvFilter::try_from_env("GRASPMATCH_LOG").unwrap_or_else(|_| EnvFilter::new(default));
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_target(false)
        .try_init();
}

fn run(cli: cli::Cli) -> anyhow::Result<()> {
    match cli.command {
        cli::Command::Bench(cli::BenchCommand::Match(args)) => bench::run(args),
        cli::Command::Params(args) => params::print(args),
        cli::Command::BuildDb(args) => build_db::run(args),
        cli::Command::Db(cmd) => db_cmd::run(cmd),
        cli::Command::Objects(cli::ObjectsCommand::Generate(args)) => objects_cmd::generate(args),
        cli::Command::Render(args) => render_cmd::run(args),
        cli::Command::Experiment(cmd) => experiment::run(cmd),
        cli::Command::Demo(args) => experiment::demo(args),
        cli::Command::Evaluate(args) => evaluate::run(args),
        cli::Command::Grid(args) => grid_cmd::run(args),
        cli::Command::Plan(args) => plan_cmd::run(args),
        cli::Command::Scan(args) => scan_cmd::run(args),
        cli::Command::Bench(cli::BenchCommand::Extract(args)) => bench::run_extract(args),
        cli::Command::Bench(cli::BenchCommand::Plan(args)) => bench::run_plan(args),
        cli::Command::Bench(cli::BenchCommand::Physics(args)) => bench_physics::run(args),
        cli::Command::Bench(cli::BenchCommand::Scaling(args)) => bench_scaling::run(args),
    }
}
