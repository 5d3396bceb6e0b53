//! `graspmatch-ros2`: the grasp node (see the crate documentation and docs/ros2.md).
//!
//! ```text
//! graspmatch-ros2 [--ros-args] [--params-file FILE] [-p name:=value]... [--log-level LEVEL]
//! graspmatch-ros2 bench [--db FILE] [--db-grids N] [--candidates N] [--json]
//! ```

use std::fmt;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use graspmatch_ros2::node::GraspNode;
use graspmatch_ros2::params::NodeParams;
use tracing::{Event, Level, Subscriber};
use tracing_subscriber::fmt::format::Writer;
use tracing_subscriber::fmt::{FmtContext, FormatEvent, FormatFields};
use tracing_subscriber::registry::LookupSpan;

/// ROS's console format: `[INFO] [seconds.nanos] [node]: message`.
struct RosFormat {
    node: String,
}

impl<S, N> FormatEvent<S, N> for RosFormat
where
    S: Subscriber + for<'a> LookupSpan<'a>,
    N: for<'a> FormatFields<'a> + 'static,
{
    fn format_event(
        &self,
        ctx: &FmtContext<'_, S, N>,
        mut w: Writer<'_>,
        event: &Event<'_>,
    ) -> fmt::Result {
        let level = match *event.metadata().level() {
            Level::ERROR => "ERROR",
            Level::WARN => "WARN",
            Level::INFO => "INFO",
            _ => "DEBUG",
        };
        let now = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .unwrap_or_default();
        write!(
            w,
            "[{level}] [{}.{:09}] [{}]: ",
            now.as_secs(),
            now.subsec_nanos(),
            self.node
        )?;
        ctx.field_format().format_fields(w.by_ref(), event)?;
        writeln!(w)
    }
}

fn init_logging(level: &str, node: &str) {
    let level = match level {
        "debug" => "debug",
        "warn" => "warn",
        "error" | "fatal" => "error",
        _ => "info",
    };
    // Our crates at the level asked for; the DDS stack's chatter only when it is an error.
    let filter =
        tracing_subscriber::EnvFilter::try_from_env("GRASPMATCH_LOG").unwrap_or_else(|_| {
            tracing_subscriber::EnvFilter::new(format!(
                "error,rustdds=off,graspmatch_ros2={level},graspmatch_pipeline={level},graspmatch_plan={level}"
            ))
        });
    let _ = tracing_subscriber::fmt()
        .with_writer(std::io::stderr)
        .with_ansi(false)
        .with_env_filter(filter)
        .event_format(RosFormat {
            node: node.to_string(),
        })
        .try_init();
}

fn bench(args: &[String]) -> Result<(), String> {
    let (mut db, mut grids, mut candidates, mut json) = (None, 13_225usize, 500usize, false);
    let mut it = args.iter();
    while let Some(a) = it.next() {
        let mut value = |what: &str| {
            it.next()
                .cloned()
                .ok_or_else(|| format!("bench {what} needs a value"))
        };
        match a.as_str() {
            "--db" => db = Some(std::path::PathBuf::from(value("--db")?)),
            "--db-grids" => {
                grids = value("--db-grids")?
                    .parse()
                    .map_err(|e| format!("--db-grids: {e}"))?
            }
            "--candidates" => {
                candidates = value("--candidates")?
                    .parse()
                    .map_err(|e| format!("--candidates: {e}"))?
            }
            "--json" => json = true,
            other => return Err(format!("bench: unexpected argument '{other}'")),
        }
    }
    let f = graspmatch_ros2::bench::run(db, grids, candidates).map_err(|e| e.to_string())?;
    if json {
        println!("{}", serde_json::to_string(&f).map_err(|e| e.to_string())?);
    } else {
        println!(
            "bench ros2 (640x480 PointCloud2, {} points, {} bytes; {} grids, {} candidates): \
             message handling {:.1} ms (CDR {:.1} + view {:.1}); then as `plan`: prepare {:.0} ms + plan {:.0} ms; {} grasps",
            f.points,
            f.message_bytes,
            f.db_grids,
            candidates,
            f.ms_message,
            f.ms_deserialise,
            f.ms_view,
            f.ms_prepare,
            f.ms_plan,
            f.grasps
        );
    }
    Ok(())
}

fn main() -> ExitCode {
    graspmatch_db::exit_on_sigbus(
        b"graspmatch-ros2: error: a memory-mapped database file was truncated or rewritten in place by another program while in use; stopped\n",
    );
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.first().map(String::as_str) == Some("bench") {
        init_logging("warn", "graspmatch-ros2 bench");
        return match bench(&args[1..]) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("graspmatch-ros2: error: {e}");
                ExitCode::from(2)
            }
        };
    }
    let (params, level) = match NodeParams::from_args(&args) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("graspmatch-ros2: error: {e}");
            return ExitCode::from(2);
        }
    };
    init_logging(&level, &params.fully_qualified());
    let stop = Arc::new(AtomicBool::new(false));
    let s = stop.clone();
    if let Err(e) = ctrlc::set_handler(move || s.store(true, Ordering::SeqCst)) {
        tracing::warn!("no Ctrl-C handler: {e}");
    }
    let node = match GraspNode::new(params) {
        Ok(n) => n,
        Err(e) => {
            tracing::error!("{e}");
            return ExitCode::from(2);
        }
    };
    match graspmatch_ros2::dds::run(node, &stop) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            tracing::error!("{e}");
            ExitCode::from(1)
        }
    }
}
