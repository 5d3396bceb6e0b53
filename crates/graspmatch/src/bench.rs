//! `graspmatch bench match`: matching speed on a synthetic database of the paper's size.
//!
//! Every figure comes from one run on this machine: the fast pruned matcher on one thread
//! and on all, the exhaustive scan, the plain reference matcher (for the speed-up) and a
//! streaming read of a large buffer (the machine's memory read bandwidth, for comparison
//! with the exhaustive scan rate; both the best of three passes, so that a pause of the
//! machine in one pass weighs on neither).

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
    /// The exhaustive scan one query a pass (each query streams the whole database, as
    /// `evaluate` of a single grasp does), bytes compared per second.
    exhaustive_single_pass_bytes_per_s: f64,
    /// The same against the memory read bandwidth.
    exhaustive_single_pass_vs_memory: f64,
    /// Queries that share a pass over the database in `evaluate_many`.
    exhaustive_group: usize,
    bytes_per_entry: f64,
    matched_fraction: f64,
    mean_neighbours: f64,
    index: IndexFigures,
}

/// The coarse index's figures in `bench match --json` (`graspmatch_core::CoarseIndex`).
#[derive(Debug, Serialize)]
struct IndexFigures {
    /// Pruned matching with the index, all threads.
    queries_per_s: f64,
    /// The same on one thread.
    single_thread_queries_per_s: f64,
    /// `queries_per_s` over the unindexed figure of the same run.
    speedup_vs_scan: f64,
    /// Every query's evaluation equal to the unindexed one's (checked; the index is exact).
    same_results: bool,
    /// Share of the exhaustive scan's nearest neighbours that indexed matching finds, over
    /// the exhaustive queries (the pruned matcher's own recall: the index changes none).
    recall_vs_exhaustive: f64,
    /// Share of the database's entries the first pruning step counted, on average (1 for
    /// the scan without the index).
    counted_share: f64,
    /// Bytes the index holds in memory.
    index_bytes: usize,
    /// The same per database entry.
    index_bytes_per_entry: f64,
    /// Time to build it, ms.
    build_ms: f64,
}

fn pool(threads: usize) -> anyhow::Result<rayon::ThreadPool> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .context("cannot start worker threads")
}

/// Where the benchmark's database lives.
enum Holder {
    Synthetic(Advised),
    File(Box<graspmatch_db::Database>),
}

/// A database built in memory, its grids copied into memory advised for huge pages as the
/// database reader holds a file it reads (`graspmatch_db::memory`): the benchmark then
/// measures matching as `evaluate` and `plan` do it on a database file.
struct Advised {
    spec: graspmatch_core::GridSpec,
    encoding: graspmatch_core::Encoding,
    levels: Vec<Vec<u64>>,
    labels: Vec<f32>,
}

impl Advised {
    fn new(db: GridDatabase) -> anyhow::Result<Self> {
        let levels = (0..db.spec().level_count())
            .map(|l| {
                graspmatch_db::memory::copy_words(db.level_words(l))
                    .context("not enough memory for the synthetic database")
            })
            .collect::<anyhow::Result<_>>()?;
        Ok(Self {
            spec: db.spec().clone(),
            encoding: db.encoding(),
            levels,
            labels: db.labels().to_vec(),
        })
    }

    fn view(&self) -> anyhow::Result<graspmatch_core::DatabaseView<'_>> {
        let levels = self.levels.iter().map(|l| l.as_slice()).collect();
        Ok(graspmatch_core::DatabaseView::with_encoding(
            self.spec.clone(),
            self.encoding,
            levels,
            &self.labels,
        )?)
    }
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
    // The benchmark's figures are the paper's schedule unless a preset is named.
    let config = crate::params::load_or(&args.source, "zhang2011")?;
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
        None => Holder::Synthetic(Advised::new(synthetic_db(
            &spec,
            args.db_grids,
            args.seed,
        )?)?),
    };
    let (view, gripper, queries) = match &holder {
        Holder::Synthetic(db) => (
            db.view()?,
            Gripper::pr2(),
            query_pyramids(&spec, &Gripper::pr2(), max_q, args.seed ^ 0xA5A5_5A5A),
        ),
        Holder::File(db) => {
            // Without the file's index: the indexed figures come from one built below.
            let view = db.view()?.without_index();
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

    // The same queries through the coarse index too (the same evaluations, less reading):
    // the two alternate, twice, and each keeps its best run, so that a slow spell of this
    // shared machine does not decide the ratio.
    let t = Instant::now();
    let index = graspmatch_core::CoarseIndex::build(&view);
    let build_ms = t.elapsed().as_secs_f64() * 1e3;
    let indexed = Matcher::new(view.clone().with_index(&index)?, config.clone(), &gripper)?;
    let timed = |pool: &rayon::ThreadPool, m: &Matcher| -> anyhow::Result<(Vec<_>, f64)> {
        let t = Instant::now();
        let r = pool.install(|| m.evaluate_many(qs, MatchMode::Pruned))?;
        Ok((r, qs.len() as f64 / t.elapsed().as_secs_f64()))
    };
    let (single, mut single_qps) = timed(&one, &matcher)?;
    let (indexed_single, mut indexed_single_qps) = timed(&one, &indexed)?;
    let (parallel, mut qps) = timed(&all, &matcher)?;
    let (indexed_parallel, mut indexed_qps) = timed(&all, &indexed)?;
    for (pool, m, best, want) in [
        (&one, &matcher, &mut single_qps, &single),
        (&one, &indexed, &mut indexed_single_qps, &single),
        (&all, &matcher, &mut qps, &single),
        (&all, &indexed, &mut indexed_qps, &single),
    ] {
        let (r, q) = timed(pool, m)?;
        if &r != want {
            bail!("internal error: a second run gave other results");
        }
        *best = best.max(q);
    }
    if single != parallel {
        bail!("internal error: results differ between 1 and {threads} threads");
    }
    let counted_share = index.take_counted_share().unwrap_or(0.0);
    if indexed_single != single || indexed_parallel != single {
        bail!("internal error: matching with the index gave other results");
    }

    // Only queries that are scanned: an all-unknown query, or one the collision veto stops,
    // returns before reading the database and would inflate the bandwidth figure.
    let mut eq: Vec<Pyramid> = queries
        .iter()
        .filter(|q| matcher.unmatched_status(q).is_none())
        .take(args.exhaustive_queries.max(1))
        .cloned()
        .collect();
    if eq.is_empty() {
        eq = queries[..1].to_vec();
    }
    // Best of three, as the read bandwidth it is compared with is.
    let mut ex_s = f64::INFINITY;
    let mut exhaustive = Vec::new();
    for _ in 0..3 {
        let t = Instant::now();
        let run = all.install(|| matcher.evaluate_many(&eq, MatchMode::Exhaustive))?;
        ex_s = ex_s.min(t.elapsed().as_secs_f64());
        if !exhaustive.is_empty() && run != exhaustive {
            bail!("internal error: a second exhaustive scan gave other results");
        }
        exhaustive = run;
    }
    let found = all.install(|| indexed.evaluate_many(&eq, MatchMode::Pruned))?;
    let (mut hit, mut want) = (0usize, 0usize);
    for (x, p) in exhaustive.iter().zip(&found) {
        want += x.neighbours.len();
        hit += x
            .neighbours
            .iter()
            .filter(|n| p.neighbours.iter().any(|m| m.entry == n.entry))
            .count();
    }
    // One query a pass, for comparison: each streams the whole database.
    let mut single_s = f64::INFINITY;
    for _ in 0..3 {
        let t = Instant::now();
        let run = all.install(|| {
            eq.par_iter()
                .map(|q| matcher.evaluate_with(q, MatchMode::Exhaustive))
                .collect::<Result<Vec<_>, _>>()
        })?;
        single_s = single_s.min(t.elapsed().as_secs_f64());
        if run != exhaustive {
            bail!("internal error: the grouped exhaustive scan differs from one query a pass");
        }
    }
    let grid_bytes = view.grid_bytes_per_entry() as f64;
    let single_bps = eq.len() as f64 / single_s * grid_bytes * db_len as f64;
    let exhaustive_qps = eq.len() as f64 / ex_s;
    let exhaustive_bps = exhaustive_qps * grid_bytes * db_len as f64;

    // The plain reference matcher, on one thread, checked against the fast one.
    let rq = &queries[..args.reference_queries.max(1)];
    let t = Instant::now();
    let mut ref_pools = Vec::new();
    for q in rq {
        // With the query's symmetric copies when the preset matches them.
        ref_pools.push(reference::pruned_symmetric(
            &config,
            matcher.mask(),
            &view,
            q,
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
        exhaustive_single_pass_bytes_per_s: single_bps,
        exhaustive_single_pass_vs_memory: single_bps / mem_bps,
        exhaustive_group: all.install(|| matcher.exhaustive_group(eq.len())),
        bytes_per_entry: grid_bytes + 4.0,
        matched_fraction: matched as f64 / qs.len() as f64,
        mean_neighbours: neighbours as f64 / qs.len() as f64,
        index: IndexFigures {
            queries_per_s: indexed_qps,
            single_thread_queries_per_s: indexed_single_qps,
            speedup_vs_scan: indexed_qps / qps,
            same_results: true,
            recall_vs_exhaustive: if want == 0 {
                1.0
            } else {
                hit as f64 / want as f64
            },
            counted_share,
            index_bytes: index.bytes(),
            index_bytes_per_entry: index.bytes() as f64 / db_len.max(1) as f64,
            build_ms,
        },
    };
    if args.json {
        println!("{}", serde_json::to_string(&figures)?);
    } else {
        let setting = match (&args.source.params, &args.source.preset) {
            (Some(p), _) => p.display().to_string(),
            (None, Some(p)) => format!("preset {}", p.name()),
            (None, None) => "the paper's schedule".into(),
        };
        print_table(&figures, good, &setting);
    }
    Ok(())
}

fn print_table(f: &MatchFigures, good: usize, setting: &str) {
    let gb = |x: f64| x / 1e9;
    println!("graspmatch bench match — {}, {setting}", f.source);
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
    let ix = &f.index;
    println!(
        "  indexed, 1 thread    {:>10.1} queries/s",
        ix.single_thread_queries_per_s
    );
    println!(
        "  indexed, {} threads   {:>10.1} queries/s  ({:.2}x the scan; same results; recall vs exhaustive {:.3})",
        f.threads, ix.queries_per_s, ix.speedup_vs_scan, ix.recall_vs_exhaustive
    );
    println!(
        "  index                {:.1} MB = {:.0} bytes/entry, built in {:.0} ms; the first pruning step counts {:.1}% of the entries",
        ix.index_bytes as f64 / 1e6,
        ix.index_bytes_per_entry,
        ix.build_ms,
        100.0 * ix.counted_share
    );
    println!(
        "  reference, 1 thread  {:>10.2} queries/s  (fast path {:.0}x faster)",
        f.reference_queries_per_s, f.speedup_vs_reference
    );
    println!(
        "  exhaustive, {} thr.   {:>10.1} queries/s = {:.2} GB/s compared ({} queries share each pass over the database)",
        f.threads,
        f.exhaustive_queries_per_s,
        gb(f.exhaustive_bytes_per_s),
        f.exhaustive_group
    );
    println!(
        "  one query a pass     {:>10.2} GB/s compared",
        gb(f.exhaustive_single_pass_bytes_per_s)
    );
    println!(
        "  memory read          {:>10.2} GB/s ({} threads); exhaustive scan at {:.0}% of it ({:.0}% one query a pass)",
        gb(f.memory_read_bytes_per_s),
        f.threads,
        100.0 * f.exhaustive_vs_memory,
        100.0 * f.exhaustive_single_pass_vs_memory
    );
    println!(
        "  matched              {:.1}% of queries, {:.1} neighbours on average",
        100.0 * f.matched_fraction,
        f.mean_neighbours
    );
}

/// The figures `bench extract --json` prints.
#[derive(Debug, Serialize)]
struct ExtractFigures {
    grids: usize,
    threads: usize,
    returns: usize,
    ms_prepare: f64,
    ms_total: f64,
    ms_reference: f64,
    speedup_vs_reference: f64,
    agreement_with_reference: f64,
    db_grids: usize,
    ms_evaluate: f64,
    /// The same with `--score hybrid`, when the database's default score is a calibration
    /// that reads the score at nearby poses (eight more matches a grasp).
    ms_evaluate_hybrid: Option<f64>,
}

/// The benchmark scene ([`graspmatch_eval::scenes::tabletop`]) with `count` grasps named
/// `g0`, `g1`, ...
pub fn bench_scene(
    count: usize,
) -> anyhow::Result<(
    graspmatch_sensor::View,
    graspmatch_geometry::Pose,
    Vec<crate::grasps_io::Grasp>,
)> {
    let s = graspmatch_eval::scenes::tabletop(count)?;
    let grasps = s
        .grasps
        .into_iter()
        .enumerate()
        .map(|(i, pose)| crate::grasps_io::Grasp {
            id: format!("g{i}"),
            pose,
        })
        .collect();
    Ok((s.view, s.world_from_camera, grasps))
}

/// Runs `bench extract`.
pub fn run_extract(args: crate::cli::BenchExtractArgs) -> anyhow::Result<()> {
    use graspmatch_sensor::{Observations, PoseJson, View};
    let spec = graspmatch_core::GridSpec::zhang2011();
    let (view, camera, grasps) = bench_scene(args.grasps.max(1))?;
    let View::Depth { image, .. } = &view else {
        bail!("internal error: the bench scene is a depth view")
    };
    let returns = image.depth_m.iter().filter(|&&d| d > 0.0).count();

    let t = Instant::now();
    let obs = Observations::new(vec![view.clone()])?;
    let ms_prepare = t.elapsed().as_secs_f64() * 1e3;
    let fast: Vec<Pyramid> = grasps
        .par_iter()
        .map(|g| Pyramid::from_finest(&spec, obs.extract(&g.pose, &spec)))
        .collect::<Result<_, _>>()?;
    let ms_total = t.elapsed().as_secs_f64() * 1e3;

    let t = Instant::now();
    let reference: Vec<Pyramid> = grasps
        .par_iter()
        .map(|g| Pyramid::from_finest(&spec, obs.extract_reference(&g.pose, &spec)))
        .collect::<Result<_, _>>()?;
    let ms_reference = t.elapsed().as_secs_f64() * 1e3 + ms_prepare;
    let (mut same, mut known) = (0usize, 0usize);
    for (a, b) in fast.iter().zip(&reference) {
        for i in 0..a.finest().cell_count() {
            let (x, y) = (a.finest().get_linear(i), b.finest().get_linear(i));
            if x != graspmatch_core::Cell::Unknown || y != graspmatch_core::Cell::Unknown {
                known += 1;
                same += (x == y) as usize;
            }
        }
    }

    // `evaluate` end to end, as a separate process reading files.
    let dir = std::env::temp_dir().join(format!("graspmatch-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let result = (|| -> anyhow::Result<(usize, f64, Option<f64>)> {
        graspmatch_sensor::io::write_depth_png(&dir.join("depth.png"), image)?;
        graspmatch_sensor::io::write_json(&dir.join("intrinsics.json"), &image.intrinsics)?;
        graspmatch_sensor::io::write_json(&dir.join("camera.json"), &PoseJson::from_pose(&camera))?;
        let file = crate::grasps_io::GraspsFile {
            frame: "world".into(),
            grasps: grasps
                .iter()
                .map(|g| {
                    let p = PoseJson::from_pose(&g.pose);
                    crate::grasps_io::GraspRecord {
                        id: g.id.clone(),
                        position: p.position,
                        orientation: p.orientation,
                        score: None,
                    }
                })
                .collect(),
        };
        graspmatch_sensor::io::write_json(&dir.join("grasps.json"), &file)?;
        let db_path = match &args.db {
            Some(p) => p.clone(),
            None => {
                let db = synthetic_db(&spec, args.db_grids.max(1), 1)?;
                let entries = vec![graspmatch_db::EntryMeta::default(); db.len()];
                let mut meta = graspmatch_db::DbMetadata::new(spec.clone(), Gripper::pr2());
                meta.sources
                    .push(graspmatch_db::SourceMesh::synthetic("synthetic"));
                let p = dir.join("synthetic.gmdb");
                graspmatch_db::write(&p, &db, &entries, &meta)?;
                p
            }
        };
        let db = graspmatch_db::Database::open(&db_path)?;
        let db_grids = db.len();
        let nearby = crate::params::calibration_for_db(&db)?.is_some_and(|c| c.needs_nearby());
        drop(db);
        let exe = std::env::current_exe()?;
        let s = |p: &std::path::Path| p.display().to_string();
        let evaluate = |extra: &[&str]| -> anyhow::Result<f64> {
            let t = Instant::now();
            let out = std::process::Command::new(&exe)
                .args([
                    "evaluate",
                    "--db",
                    &s(&db_path),
                    "--grasps",
                    &s(&dir.join("grasps.json")),
                ])
                .args([
                    "--depth",
                    &s(&dir.join("depth.png")),
                    "--intrinsics",
                    &s(&dir.join("intrinsics.json")),
                ])
                .args([
                    "--camera-pose",
                    &s(&dir.join("camera.json")),
                    "--out",
                    &s(&dir.join("scores.json")),
                ])
                .args(extra)
                .output()?;
            let ms = t.elapsed().as_secs_f64() * 1e3;
            if !out.status.success() {
                bail!(
                    "evaluate failed: {}",
                    String::from_utf8_lossy(&out.stderr).trim()
                );
            }
            Ok(ms)
        };
        let ms = evaluate(&[])?;
        let hybrid = if nearby {
            Some(evaluate(&["--score", "hybrid"])?)
        } else {
            None
        };
        Ok((db_grids, ms, hybrid))
    })();
    let _ = std::fs::remove_dir_all(&dir);
    let (db_grids, ms_evaluate, ms_evaluate_hybrid) = result?;

    let f = ExtractFigures {
        grids: grasps.len(),
        threads: rayon::current_num_threads(),
        returns,
        ms_prepare,
        ms_total,
        ms_reference,
        speedup_vs_reference: ms_reference / ms_total,
        agreement_with_reference: same as f64 / known.max(1) as f64,
        db_grids,
        ms_evaluate,
        ms_evaluate_hybrid,
    };
    if args.json {
        println!("{}", serde_json::to_string(&f)?);
    } else {
        println!(
            "graspmatch bench extract — one simulated 640x480 view ({} returns), {} grasps",
            f.returns, f.grids
        );
        println!("  prepare the view           {:>9.1} ms", f.ms_prepare);
        println!(
            "  {} pyramids, fast path     {:>9.1} ms (incl. preparing), {} threads",
            f.grids, f.ms_total, f.threads
        );
        println!(
            "  {} pyramids, ray traversal {:>9.1} ms  (fast path {:.0}x faster, {:.2}% of known cells agree)",
            f.grids,
            f.ms_reference,
            f.speedup_vs_reference,
            100.0 * f.agreement_with_reference
        );
        println!(
            "  evaluate end to end        {:>9.1} ms  (read files, extract, match against {} grids, write scores)",
            f.ms_evaluate, f.db_grids
        );
        if let Some(h) = f.ms_evaluate_hybrid {
            println!(
                "  evaluate, --score hybrid   {h:>9.1} ms  (the calibration's score at nearby poses costs {:.1}x)",
                f.ms_evaluate / h
            );
        }
    }
    Ok(())
}

/// Runs `bench plan`: the bench scene, planned with the paper's parameters and with the
/// relaxed preset.
pub fn run_plan(args: crate::cli::BenchPlanArgs) -> anyhow::Result<()> {
    use graspmatch_core::MatchConfig;
    use graspmatch_plan::{PlanParams, plan};
    let spec = graspmatch_core::GridSpec::zhang2011();
    let (view, _, _) = bench_scene(1)?;
    let obs = graspmatch_sensor::Observations::new(vec![view])?;
    let holder = match &args.db {
        Some(p) => Holder::File(Box::new(graspmatch_db::Database::open(p)?)),
        None => Holder::Synthetic(Advised::new(synthetic_db(&spec, args.db_grids.max(1), 1)?)?),
    };
    let (db_view, gripper) = match &holder {
        Holder::Synthetic(db) => (db.view()?, Gripper::pr2()),
        Holder::File(db) => (db.view()?, db.metadata().gripper.clone()),
    };
    for (name, config) in [
        ("zhang2011", MatchConfig::zhang2011()),
        ("relaxed", MatchConfig::relaxed()),
        ("relaxed-symmetric", MatchConfig::relaxed_symmetric()),
    ] {
        let matcher = Matcher::new(db_view.clone(), config, &gripper)?;
        // A file is planned on as `plan` would (its score, calibration and least score);
        // the synthetic database has no calibration and ranks by the hybrid.
        let params = match &holder {
            Holder::File(db) => {
                let score = graspmatch_pipeline::settings::plan_score_for_db(None, db)?;
                graspmatch_pipeline::plan::plan_params(db, score, args.candidates, 10)?
            }
            Holder::Synthetic(_) => PlanParams {
                candidates: args.candidates,
                ..PlanParams::default()
            },
        };
        let t = Instant::now();
        let r = plan(&obs, &matcher, &gripper, &params)?;
        let total = t.elapsed().as_secs_f64() * 1e3;
        let ms = |d: std::time::Duration| d.as_secs_f64() * 1e3;
        // The reference: the same candidates, every one matched (what `plan` did before it
        // bounded the ranking); its first grasps are checked to be the same.
        let c = graspmatch_plan::candidates(&obs, db_view.spec(), &gripper, &params)?;
        let baseline = graspmatch_core::Baseline::new(db_view.spec(), &gripper);
        let base: Vec<f64> = c
            .pyramids
            .iter()
            .map(|p| baseline.score(p.finest()))
            .collect();
        let tr = Instant::now();
        let all = graspmatch_plan::ranking::match_all(
            &matcher,
            &c.pyramids,
            &base,
            &c.holdings,
            &params,
        )?;
        let ms_all = tr.elapsed().as_secs_f64() * 1e3;
        let poses: Vec<graspmatch_geometry::Pose> = c.grasps.iter().map(|g| g.1).collect();
        let same = graspmatch_plan::ranking::select(&all, &poses, &params)
            .iter()
            .map(|&at| poses[all[at].index])
            .eq(r.grasps.iter().map(|g| g.pose));
        anyhow::ensure!(
            same,
            "bench plan: matching every candidate returned other grasps"
        );
        let fig = serde_json::json!({
            "parameters": name,
            "db_grids": db_view.len(),
            "threads": rayon::current_num_threads(),
            "candidates_asked": args.candidates,
            "candidates_scored": r.scored,
            "candidates_matched": r.matched,
            "score": format!("{:?}", params.score).to_lowercase(),
            "returned": r.grasps.len(),
            "ms_segmentation": ms(r.timings.segmentation),
            "ms_sampling": ms(r.timings.sampling),
            "ms_extraction": ms(r.timings.extraction),
            "ms_matching": ms(r.timings.matching),
            "ms_matching_every_candidate": ms_all,
            "ms_total": total,
        });
        if args.json {
            println!("{fig}");
        } else {
            println!(
                "bench plan ({name}, {} grids, {} threads): {} candidates ranked by {:?} ({} matched), top {} in {total:.0} ms = segmentation {:.0} + sampling {:.0} + extraction {:.0} + matching {:.0} ms (matching every candidate: {ms_all:.0} ms, {:.1}x)",
                db_view.len(),
                rayon::current_num_threads(),
                r.scored,
                params.score,
                r.matched,
                r.grasps.len(),
                ms(r.timings.segmentation),
                ms(r.timings.sampling),
                ms(r.timings.extraction),
                ms(r.timings.matching),
                ms_all / ms(r.timings.matching).max(1e-9)
            );
        }
    }
    Ok(())
}
