//! `graspmatch bench match`: matching speed on a synthetic database of the paper's size.
//!
//! Every figure comes from one run on this machine: the fast pruned matcher on one thread
//! and on all, the exhaustive scan, the plain reference matcher (for the speed-up) and a
//! streaming read of a large buffer (the machine's memory read bandwidth, for comparison
//! with the exhaustive scan rate).

use std::time::Instant;

use anyhow::{Context, bail};
use graspmatch_core::synth::{database_pyramids, hide_interior, query_pyramids, single_view};
use graspmatch_core::{GridDatabase, Gripper, MatchMode, Matcher, Pyramid, Status, reference};
use rayon::prelude::*;
use serde::Serialize;

use crate::cli::BenchMatchArgs;
use crate::progress;

/// The figures `bench match --json` prints.
#[derive(Debug, Serialize)]
struct MatchFigures {
    source: String,
    db_grids: usize,
    threads: usize,
    kernel: &'static str,
    queries: usize,
    queries_per_s: f64,
    single_thread_queries_per_s: f64,
    reference_queries_per_s: f64,
    speedup_vs_reference: f64,
    exhaustive_queries_per_s: f64,
    exhaustive_bytes_per_s: f64,
    memory_read_bytes_per_s: f64,
    exhaustive_vs_memory: f64,
    bytes_per_entry: f64,
    matched_fraction: f64,
    mean_neighbours: f64,
}

fn pool(threads: usize) -> anyhow::Result<rayon::ThreadPool> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .context("cannot start worker threads")
}

/// Where the benchmark's database lives.
enum Holder {
    Synthetic(GridDatabase),
    File(Box<graspmatch_db::Database>),
}

/// `count` synthetic database grids (see `graspmatch_core::synth`), with a progress bar.
fn synthetic_db(
    spec: &graspmatch_core::GridSpec,
    count: usize,
    seed: u64,
) -> anyhow::Result<GridDatabase> {
    let pb = progress::bar(count as u64, "database grids");
    let mut db = GridDatabase::new(spec.clone());
    let chunk = 512;
    for start in (0..count).step_by(chunk) {
        let n = chunk.min(count - start);
        for (p, label) in
            database_pyramids(spec, &Gripper::pr2(), n, seed.wrapping_add(start as u64))
        {
            db.push(&p, label)?;
        }
        pb.inc(n as u64);
    }
    pb.finish_and_clear();
    Ok(db)
}

/// Queries made from a database's own entries, spread over it: a third as stored, a third
/// with hidden interiors, a third seen from one side.
fn queries_from_entries(
    view: &graspmatch_core::DatabaseView<'_>,
    count: usize,
) -> anyhow::Result<Vec<Pyramid>> {
    (0..count)
        .into_par_iter()
        .map(|i| {
            let p = view.pyramid((i * 7919) % view.len())?;
            let g = match i % 3 {
                0 => p.finest().clone(),
                1 => hide_interior(p.finest()),
                _ => single_view(p.finest(), (i / 3) % 3, i % 2 == 0),
            };
            Ok(Pyramid::from_finest(view.spec(), g)?)
        })
        .collect()
}

/// Reads 1 GiB of memory on `threads` threads; best of three, bytes per second.
fn memory_read_bandwidth(threads: &rayon::ThreadPool) -> f64 {
    let words = (1usize << 30) / 8;
    let buf: Vec<u64> = (0..words as u64).collect();
    let mut best = 0.0f64;
    for _ in 0..3 {
        let t = Instant::now();
        let sum: u64 = threads.install(|| {
            buf.par_chunks(1 << 16)
                .map(|c| c.iter().fold(0u64, |a, &b| a.wrapping_add(b)))
                .reduce(|| 0, u64::wrapping_add)
        });
        std::hint::black_box(sum);
        best = best.max((words * 8) as f64 / t.elapsed().as_secs_f64());
    }
    best
}

/// Runs the benchmark and prints its figures.
pub fn run(args: BenchMatchArgs) -> anyhow::Result<()> {
    let config = crate::params::load(&args.source)?;
    if args.db_grids == 0 || args.queries == 0 {
        bail!("--db-grids and --queries must be at least 1");
    }
    let threads = args
        .threads
        .unwrap_or_else(rayon::current_num_threads)
        .max(1);
    let spec = config.spec()?;
    let max_q = args
        .queries
        .max(args.exhaustive_queries)
        .max(args.reference_queries);
    let holder = match &args.db {
        Some(path) => Holder::File(Box::new(graspmatch_db::Database::open(path)?)),
        None => Holder::Synthetic(synthetic_db(&spec, args.db_grids, args.seed)?),
    };
    let (view, gripper, queries) = match &holder {
        Holder::Synthetic(db) => (
            db.view(),
            Gripper::pr2(),
            query_pyramids(&spec, &Gripper::pr2(), max_q, args.seed ^ 0xA5A5_5A5A),
        ),
        Holder::File(db) => {
            let view = db.view()?;
            if view.spec() != &spec {
                bail!(
                    "{}: built for a {} m grid at {:?} cells; the matching parameters ask for {} m at {:?}",
                    db.path().display(),
                    view.spec().side_m(),
                    view.spec().levels(),
                    spec.side_m(),
                    spec.levels()
                );
            }
            let queries = queries_from_entries(&view, max_q)?;
            (view, db.metadata().gripper.clone(), queries)
        }
    };
    let good = view.labels().iter().filter(|&&q| q > 0.5).count();
    let matcher = Matcher::new(view.clone(), config.clone(), &gripper)?;
    let db_len = view.len();

    let one = pool(1)?;
    let all = pool(threads)?;
    let qs = &queries[..args.queries];

    let t = Instant::now();
    let single = one.install(|| matcher.evaluate_many(qs, MatchMode::Pruned))?;
    let single_qps = qs.len() as f64 / t.elapsed().as_secs_f64();

    let t = Instant::now();
    let parallel = all.install(|| matcher.evaluate_many(qs, MatchMode::Pruned))?;
    let qps = qs.len() as f64 / t.elapsed().as_secs_f64();
    if single != parallel {
        bail!("internal error: results differ between 1 and {threads} threads");
    }

    let eq = &queries[..args.exhaustive_queries.max(1)];
    let t = Instant::now();
    all.install(|| matcher.evaluate_many(eq, MatchMode::Exhaustive))?;
    let ex_s = t.elapsed().as_secs_f64();
    let grid_bytes = view.grid_bytes_per_entry() as f64;
    let exhaustive_qps = eq.len() as f64 / ex_s;
    let exhaustive_bps = exhaustive_qps * grid_bytes * db_len as f64;

    // The plain reference matcher, on one thread, checked against the fast one.
    let rq = &queries[..args.reference_queries.max(1)];
    let t = Instant::now();
    let mut ref_pools = Vec::new();
    for q in rq {
        ref_pools.push(reference::pruned(
            &config,
            matcher.mask(),
            &view,
            q.levels(),
        ));
    }
    let ref_qps = rq.len() as f64 / t.elapsed().as_secs_f64();
    for (q, want) in rq.iter().zip(&ref_pools) {
        if &matcher.pruned_pool(q) != want {
            bail!("internal error: the fast matcher disagrees with the reference");
        }
    }

    let mem_bps = memory_read_bandwidth(&all);
    let matched = single
        .iter()
        .filter(|e| e.status == Status::Matched)
        .count();
    let neighbours: usize = single.iter().map(|e| e.neighbours.len()).sum();
    let figures = MatchFigures {
        source: match &args.db {
            Some(p) => p.display().to_string(),
            None => "synthetic solid-shape grids".into(),
        },
        db_grids: db_len,
        threads,
        kernel: matcher.kernel().name(),
        queries: qs.len(),
        queries_per_s: qps,
        single_thread_queries_per_s: single_qps,
        reference_queries_per_s: ref_qps,
        speedup_vs_reference: single_qps / ref_qps,
        exhaustive_queries_per_s: exhaustive_qps,
        exhaustive_bytes_per_s: exhaustive_bps,
        memory_read_bytes_per_s: mem_bps,
        exhaustive_vs_memory: exhaustive_bps / mem_bps,
        bytes_per_entry: grid_bytes + 4.0,
        matched_fraction: matched as f64 / qs.len() as f64,
        mean_neighbours: neighbours as f64 / qs.len() as f64,
    };
    if args.json {
        println!("{}", serde_json::to_string(&figures)?);
    } else {
        print_table(&figures, good);
    }
    Ok(())
}

fn print_table(f: &MatchFigures, good: usize) {
    let gb = |x: f64| x / 1e9;
    println!("graspmatch bench match — {}, paper's schedule", f.source);
    println!(
        "  database             {} grids ({} good), {:.0} bytes/entry",
        f.db_grids, good, f.bytes_per_entry
    );
    println!("  kernel               {}", f.kernel);
    println!(
        "  pruned, 1 thread     {:>10.1} queries/s",
        f.single_thread_queries_per_s
    );
    println!(
        "  pruned, {} threads    {:>10.1} queries/s",
        f.threads, f.queries_per_s
    );
    println!(
        "  reference, 1 thread  {:>10.2} queries/s  (fast path {:.0}x faster)",
        f.reference_queries_per_s, f.speedup_vs_reference
    );
    println!(
        "  exhaustive, {} thr.   {:>10.1} queries/s = {:.2} GB/s scanned",
        f.threads,
        f.exhaustive_queries_per_s,
        gb(f.exhaustive_bytes_per_s)
    );
    println!(
        "  memory read          {:>10.2} GB/s ({} threads); exhaustive scan at {:.0}% of it",
        gb(f.memory_read_bytes_per_s),
        f.threads,
        100.0 * f.exhaustive_vs_memory
    );
    println!(
        "  matched              {:.1}% of queries, {:.1} neighbours on average",
        100.0 * f.matched_fraction,
        f.mean_neighbours
    );
}
