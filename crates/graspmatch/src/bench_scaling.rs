//! `graspmatch bench scaling`: matching time and memory against database size, measured in
//! one run on one growing database of synthetic solid-shape grids.
//!
//! Every size is a prefix of the next, the queries are the same at every size, and each
//! figure is one run of each mode: pruned with the paper's settings and with the default
//! preset, each without and with the coarse index, and exhaustive with the paper's settings.

use std::time::Instant;

use anyhow::{Context, bail};
use graspmatch_core::synth::{database_pyramids, query_pyramids};
use graspmatch_core::{GridDatabase, Gripper, MatchConfig, MatchMode, Matcher, Status};
use serde::Serialize;

use crate::cli::BenchScalingArgs;
use crate::progress;

/// The figures at one database size.
#[derive(Debug, Serialize)]
struct Row {
    grids: usize,
    /// Seconds to make the synthetic grids up to this size (cumulative).
    generation_s: f64,
    bytes_per_entry: f64,
    database_bytes: f64,
    pruned_zhang2011_queries_per_s: f64,
    pruned_zhang2011_matched: f64,
    pruned_default_queries_per_s: f64,
    pruned_default_matched: f64,
    exhaustive_queries_per_s: f64,
    exhaustive_bytes_per_s: f64,
    /// Pruned with the coarse index (`graspmatch_core::CoarseIndex`; the same results).
    indexed_zhang2011_queries_per_s: f64,
    indexed_default_queries_per_s: f64,
    /// Share of the entries the indexed first pruning step counted (default preset).
    indexed_default_counted_share: f64,
    index_bytes: usize,
    index_build_s: f64,
}

/// The whole run.
#[derive(Debug, Serialize)]
struct Report {
    source: &'static str,
    default_preset: &'static str,
    threads: usize,
    queries: usize,
    exhaustive_queries: usize,
    index: &'static str,
    rows: Vec<Row>,
}

/// Queries per second of `mode` over `queries`, with the share matched.
fn rate(
    m: &Matcher<'_>,
    queries: &[graspmatch_core::Pyramid],
    mode: MatchMode,
) -> anyhow::Result<(f64, f64)> {
    let t = Instant::now();
    let e = m.evaluate_many(queries, mode)?;
    let qps = queries.len() as f64 / t.elapsed().as_secs_f64();
    let matched = e.iter().filter(|e| e.status == Status::Matched).count();
    Ok((qps, matched as f64 / queries.len().max(1) as f64))
}

/// Runs the benchmark: a table on standard output, JSON, Markdown and a plot in `out_dir`.
pub fn run(args: BenchScalingArgs) -> anyhow::Result<()> {
    let mut sizes = args.sizes.clone();
    sizes.sort_unstable();
    sizes.dedup();
    if sizes.first().is_none_or(|&s| s == 0) || args.queries == 0 || args.exhaustive_queries == 0 {
        bail!("--sizes, --queries and --exhaustive-queries must be at least 1");
    }
    let max = sizes.last().copied().unwrap_or(0);
    let spec = graspmatch_core::GridSpec::zhang2011();
    let gripper = Gripper::pr2();
    // Refuse before generating what would not fit: a 10,108-byte entry (perfect grids).
    let need = max as f64 * 10_108.0;
    let total = total_memory_bytes().unwrap_or(f64::INFINITY);
    if need > 0.8 * total {
        bail!(
            "--sizes up to {max} grids need {:.1} GB, more than 80 % of this machine's {:.1} GB",
            need / 1e9,
            total / 1e9
        );
    }
    let queries = query_pyramids(&spec, &gripper, args.queries, args.seed ^ 0xA5A5_5A5A);
    let paper = MatchConfig::zhang2011();
    let default = MatchConfig::preset(graspmatch_core::DEFAULT_PRESET)
        .context("the default preset is missing")?;
    let mut db = GridDatabase::new(spec.clone());
    db.reserve(max);
    let pb = progress::bar(max as u64, "synthetic grids");
    let mut generation = 0.0;
    let mut rows = Vec::new();
    for &size in &sizes {
        let t = Instant::now();
        let chunk = 512;
        while db.len() < size {
            let start = db.len();
            let n = chunk.min(size - start);
            for (p, label) in
                database_pyramids(&spec, &gripper, n, args.seed.wrapping_add(start as u64))
            {
                db.push(&p, label)?;
            }
            pb.inc(n as u64);
        }
        generation += t.elapsed().as_secs_f64();
        let view = db.prefix_view(size);
        let m_paper = Matcher::new(view.clone(), paper.clone(), &gripper)?;
        let m_default = Matcher::new(view.clone(), default.clone(), &gripper)?;
        let (p_qps, p_matched) = rate(&m_paper, &queries, MatchMode::Pruned)?;
        let (d_qps, d_matched) = rate(&m_default, &queries, MatchMode::Pruned)?;
        let t = Instant::now();
        let index = graspmatch_core::CoarseIndex::build(&view);
        let index_build_s = t.elapsed().as_secs_f64();
        let indexed = view.clone().with_index(&index)?;
        let i_paper = Matcher::new(indexed.clone(), paper.clone(), &gripper)?;
        let i_default = Matcher::new(indexed, default.clone(), &gripper)?;
        let (ip_qps, ip_matched) = rate(&i_paper, &queries, MatchMode::Pruned)?;
        index.take_counted_share();
        let (id_qps, id_matched) = rate(&i_default, &queries, MatchMode::Pruned)?;
        let counted = index.take_counted_share().unwrap_or(1.0);
        if (ip_matched, id_matched) != (p_matched, d_matched) {
            bail!("internal error: matching with the index matched other queries");
        }
        let (e_qps, _) = rate(
            &m_paper,
            &queries[..args.exhaustive_queries.min(queries.len())],
            MatchMode::Exhaustive,
        )?;
        let bytes = view.grid_bytes_per_entry() as f64 + 4.0;
        rows.push(Row {
            grids: size,
            generation_s: generation,
            bytes_per_entry: bytes,
            database_bytes: bytes * size as f64,
            pruned_zhang2011_queries_per_s: p_qps,
            pruned_zhang2011_matched: p_matched,
            pruned_default_queries_per_s: d_qps,
            pruned_default_matched: d_matched,
            exhaustive_queries_per_s: e_qps,
            exhaustive_bytes_per_s: e_qps * view.grid_bytes_per_entry() as f64 * size as f64,
            indexed_zhang2011_queries_per_s: ip_qps,
            indexed_default_queries_per_s: id_qps,
            indexed_default_counted_share: counted,
            index_bytes: index.bytes(),
            index_build_s,
        });
    }
    pb.finish_and_clear();
    let report = Report {
        source: "synthetic solid-shape grids (graspmatch_core::synth)",
        default_preset: graspmatch_core::DEFAULT_PRESET,
        threads: rayon::current_num_threads(),
        queries: args.queries,
        exhaustive_queries: args.exhaustive_queries,
        index: "graspmatch_core::CoarseIndex over the coarsest level (exact: the same results as without it)",
        rows,
    };
    let md = markdown(&report);
    print!("{md}");
    std::fs::create_dir_all(&args.out_dir).with_context(|| args.out_dir.display().to_string())?;
    let json = serde_json::to_vec_pretty(&report)?;
    graspmatch_geometry::atomic::write_atomic(&args.out_dir.join("scaling.json"), &json)?;
    graspmatch_geometry::atomic::write_atomic(&args.out_dir.join("scaling.md"), md.as_bytes())?;
    let series = |name: &str, f: &dyn Fn(&Row) -> f64| {
        (
            name.to_string(),
            report
                .rows
                .iter()
                .map(|r| (r.grids as f64, (1e3 / f(r)).log10()))
                .collect::<Vec<_>>(),
        )
    };
    graspmatch_eval::plots::write_lines(
        &args.out_dir.join("scaling"),
        "Matching time against database size (2 threads)",
        "database grids",
        "log10 ms per query",
        true,
        &[
            series("pruned, zhang2011", &|r| r.pruned_zhang2011_queries_per_s),
            series(
                &format!("pruned, {}", graspmatch_core::DEFAULT_PRESET),
                &|r| r.pruned_default_queries_per_s,
            ),
            series("indexed, zhang2011", &|r| r.indexed_zhang2011_queries_per_s),
            series(
                &format!("indexed, {}", graspmatch_core::DEFAULT_PRESET),
                &|r| r.indexed_default_queries_per_s,
            ),
            series("exhaustive", &|r| r.exhaustive_queries_per_s),
        ],
    )?;
    Ok(())
}

/// The machine's memory, bytes (Linux: `/proc/meminfo`), `None` where it cannot be read.
fn total_memory_bytes() -> Option<f64> {
    let info = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = info.lines().find(|l| l.starts_with("MemTotal:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024.0)
}

fn markdown(r: &Report) -> String {
    let mut s = format!(
        "Matching against database size: {}, {} threads, {} queries pruned, {} exhaustive; \
         default preset {}.\n\n\
         | grids | memory | generation s | pruned zhang2011 q/s (matched) | indexed zhang2011 q/s | pruned {} q/s (matched) | indexed {} q/s (entries counted) | index MB (build s) | exhaustive q/s | exhaustive GB/s |\n\
         |---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n",
        r.source,
        r.threads,
        r.queries,
        r.exhaustive_queries,
        r.default_preset,
        r.default_preset,
        r.default_preset
    );
    for x in &r.rows {
        s += &format!(
            "| {} | {:.2} GB ({:.0} B/entry) | {:.0} | {:.0} ({:.0} %) | {:.0} | {:.0} ({:.0} %) | {:.0} ({:.0} %) | {:.1} ({:.2}) | {:.2} | {:.1} |\n",
            x.grids,
            x.database_bytes / 1e9,
            x.bytes_per_entry,
            x.generation_s,
            x.pruned_zhang2011_queries_per_s,
            100.0 * x.pruned_zhang2011_matched,
            x.indexed_zhang2011_queries_per_s,
            x.pruned_default_queries_per_s,
            100.0 * x.pruned_default_matched,
            x.indexed_default_queries_per_s,
            100.0 * x.indexed_default_counted_share,
            x.index_bytes as f64 / 1e6,
            x.index_build_s,
            x.exhaustive_queries_per_s,
            x.exhaustive_bytes_per_s / 1e9
        );
    }
    s
}
