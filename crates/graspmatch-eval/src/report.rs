//! Reports of an experiment: a JSON file with every figure and record, a Markdown summary,
//! and the paper's plots.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::experiments::Record;
use crate::metrics::{Scored, Summary, summarise};
use crate::plots::write_figure;

/// The paper's figures at threshold 0.9 on ideal grids: 4 % of bad grasps kept, 6 % of good
/// grasps discarded.
pub const PAPER_IDEAL_FP_AT_09: f64 = 0.04;
/// See [`PAPER_IDEAL_FP_AT_09`].
pub const PAPER_IDEAL_FN_AT_09: f64 = 0.06;

/// A named group of records and its summary.
#[derive(Debug, Clone, Serialize)]
pub struct Group {
    /// What the group is.
    pub name: String,
    /// Its figures.
    pub summary: Summary,
    /// Queries scored `no_match`.
    pub no_match: usize,
    /// Queries scored `all_unknown`.
    pub all_unknown: usize,
    /// Queries scored 0 by the collision veto (`collides`).
    pub collides: usize,
    /// The database-free baseline's figures on the same grasps.
    pub baseline: Summary,
    /// The hybrid score's (mean of matching and baseline) figures on the same grasps.
    pub hybrid: Summary,
    /// The errors at threshold 0.9 per quality-metric bin.
    pub by_energy: Vec<EnergyBin>,
    /// How often the nearest neighbour alone has the wrong label.
    pub nearest: NearestNeighbours,
}

/// The labels of the queries' nearest neighbours: the single nearest weighs most in the
/// score (weight 1), so a good grasp whose nearest neighbour is bad almost never reaches
/// 0.9. These shares bound how sharp the scores of a database can be.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct NearestNeighbours {
    /// Share of the matched good grasps whose nearest neighbour is bad.
    pub good_with_bad_nearest: Option<f64>,
    /// Of those, the share whose nearest neighbour is a grasp of another object.
    pub of_which_other_object: Option<f64>,
    /// Share of the matched bad grasps whose nearest neighbour is good.
    pub bad_with_good_nearest: Option<f64>,
}

/// The nearest-neighbour shares of `records` (those without a match are not counted).
pub fn nearest_neighbours(records: &[&Record]) -> NearestNeighbours {
    let share = |n: usize, of: usize| (of > 0).then(|| n as f64 / of as f64);
    let matched = |good: bool| {
        records
            .iter()
            .filter(move |r| r.good == good)
            .filter_map(|r| Some((r.nearest_good?, r.nearest_same_object?)))
    };
    let good = matched(true).count();
    let wrong: Vec<bool> = matched(true)
        .filter(|&(g, _)| !g)
        .map(|(_, same)| same)
        .collect();
    let bad = matched(false).count();
    let bad_wrong = matched(false).filter(|&(g, _)| g).count();
    NearestNeighbours {
        good_with_bad_nearest: share(wrong.len(), good),
        of_which_other_object: share(wrong.iter().filter(|&&same| !same).count(), wrong.len()),
        bad_with_good_nearest: share(bad_wrong, bad),
    }
}

/// The grasps of one quality-metric (energy) bin and how they fare at threshold 0.9: where
/// along the metric's range the false negatives and false positives are.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EnergyBin {
    /// The bin: `colliding`, or a half-open energy range such as `2–4`.
    pub energies: String,
    /// Grasps in the bin.
    pub grasps: usize,
    /// Good grasps in the bin (by the experiment's labels).
    pub good: usize,
    /// Share of the bin's good grasps scoring below 0.9 (discarded), if any are good.
    pub fn_at_0_9: Option<f64>,
    /// Share of the bin's bad grasps scoring 0.9 or more (kept), if any are bad.
    pub fp_at_0_9: Option<f64>,
}

/// Lower edges of the energy bins (each up to the next; the last open-ended).
const ENERGY_EDGES: [f32; 10] = [0.0, 2.0, 4.0, 6.0, 8.0, 10.0, 20.0, 40.0, 70.0, 100.0];

/// The records split by energy: colliding first, then [`ENERGY_EDGES`]. A grasp of energy
/// exactly 10 is good by the metric and counts in `8–10`.
pub fn energy_bins(records: &[&Record]) -> Vec<EnergyBin> {
    let bin_of = |q: f32| -> usize {
        if q < 0.0 {
            return 0;
        }
        if q == 10.0 {
            return 5;
        }
        1 + ENERGY_EDGES.iter().rposition(|&e| q >= e).unwrap_or(0)
    };
    let mut names = vec!["colliding".to_string()];
    for (i, e) in ENERGY_EDGES.iter().enumerate() {
        names.push(match ENERGY_EDGES.get(i + 1) {
            Some(next) => format!("{e}–{next}"),
            None => format!("≥ {e}"),
        });
    }
    // (grasps, good, good below 0.9, bad at or above 0.9) per bin.
    let mut counts = vec![(0usize, 0usize, 0usize, 0usize); names.len()];
    for r in records {
        let c = &mut counts[bin_of(r.quality)];
        c.0 += 1;
        if r.good {
            c.1 += 1;
            c.2 += usize::from(r.score < 0.9);
        } else {
            c.3 += usize::from(r.score >= 0.9);
        }
    }
    names
        .into_iter()
        .zip(counts)
        .filter(|(_, c)| c.0 > 0)
        .map(|(energies, (n, good, missed, kept))| EnergyBin {
            energies,
            grasps: n,
            good,
            fn_at_0_9: (good > 0).then(|| missed as f64 / good as f64),
            fp_at_0_9: (n > good).then(|| kept as f64 / (n - good) as f64),
        })
        .collect()
}

/// A group of `records`.
pub fn group(name: &str, records: &[&Record]) -> Group {
    let scored: Vec<Scored> = records.iter().map(|r| r.scored()).collect();
    let base: Vec<Scored> = records.iter().map(|r| r.baseline_scored()).collect();
    let hybrid: Vec<Scored> = records.iter().map(|r| r.hybrid_scored()).collect();
    Group {
        name: name.into(),
        summary: summarise(&scored),
        baseline: summarise(&base),
        hybrid: summarise(&hybrid),
        by_energy: energy_bins(records),
        nearest: nearest_neighbours(records),
        no_match: records
            .iter()
            .filter(|r| r.status == graspmatch_core::Status::NoMatch)
            .count(),
        all_unknown: records
            .iter()
            .filter(|r| r.status == graspmatch_core::Status::AllUnknown)
            .count(),
        collides: records
            .iter()
            .filter(|r| r.status == graspmatch_core::Status::Collides)
            .count(),
    }
}

/// The report of one experiment.
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    /// The experiment's name, e.g. `ideal, leave-one-grasp-out`.
    pub experiment: String,
    /// Where its plots are (`.png` and `.svg`).
    pub plot: PathBuf,
    /// Figures per group.
    pub groups: Vec<Group>,
    /// Every scored grasp.
    pub records: Vec<Record>,
}

/// Summarises `records` into groups (all; and, when `split_seen`, closing region seen and
/// not), draws the plot of the whole set to `dir/stem.{png,svg}`, and returns the report.
pub fn make_report(
    dir: &Path,
    stem: &str,
    experiment: &str,
    records: Vec<Record>,
    split_seen: bool,
) -> Result<Report, crate::plots::PlotError> {
    let all: Vec<&Record> = records.iter().collect();
    let mut groups = vec![group("all", &all)];
    if split_seen {
        let seen: Vec<&Record> = records.iter().filter(|r| r.closing_seen).collect();
        let hidden: Vec<&Record> = records.iter().filter(|r| !r.closing_seen).collect();
        groups.push(group("closing region seen", &seen));
        groups.push(group("closing region occluded", &hidden));
    }
    let plot = dir.join(stem);
    let scored: Vec<Scored> = records.iter().map(Record::scored).collect();
    let auc = groups[0]
        .summary
        .roc_auc
        .map_or("n/a".into(), |a| format!("{a:.3}"));
    write_figure(
        &plot,
        &format!("{experiment}: {} grasps, ROC AUC {auc}", records.len()),
        &scored,
    )?;
    Ok(Report {
        experiment: experiment.into(),
        plot,
        groups,
        records,
    })
}

fn pct(x: f64) -> String {
    format!("{:.1} %", 100.0 * x)
}

fn opt(x: Option<f64>) -> String {
    x.map_or("n/a".into(), |v| format!("{v:.3}"))
}

/// The Markdown table of `reports`: per group, grasps, ROC AUC, AP, and FP / FN at 0.5, 0.7
/// and 0.9, with the paper's ideal-grid figures for comparison.
pub fn markdown(reports: &[Report]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "| experiment | group | grasps (good) | no match | ROC AUC | AP | FP@0.5 | FN@0.5 | FP@0.7 | FN@0.7 | FP@0.9 | FN@0.9 | baseline AUC | baseline AP | hybrid AUC |"
    );
    let _ = writeln!(
        s,
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    );
    for r in reports {
        for g in &r.groups {
            let t = &g.summary.thresholds;
            let _ = writeln!(
                s,
                "| {} | {} | {} ({}) | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
                r.experiment,
                g.name,
                g.summary.grasps,
                g.summary.good,
                g.no_match,
                opt(g.summary.roc_auc),
                opt(g.summary.average_precision),
                pct(t[0].false_positive_rate),
                pct(t[0].false_negative_rate),
                pct(t[1].false_positive_rate),
                pct(t[1].false_negative_rate),
                pct(t[2].false_positive_rate),
                pct(t[2].false_negative_rate),
                opt(g.baseline.roc_auc),
                opt(g.baseline.average_precision),
                opt(g.hybrid.roc_auc),
            );
        }
    }
    let _ = writeln!(
        s,
        "| paper, ideal grids (IV.A) | all | 13,225 (5,323) | few | – | – | – | – | – | – | ~{} | ~{} | – | – | – |",
        pct(PAPER_IDEAL_FP_AT_09),
        pct(PAPER_IDEAL_FN_AT_09)
    );
    s
}

/// Per experiment (all its grasps), the errors at 0.9 by energy bin: good grasps discarded
/// and bad grasps kept.
pub fn energy_markdown(reports: &[Report]) -> String {
    let mut s = String::from(
        "## Errors at 0.9 by quality\n\nFN: share of the bin's good grasps scoring below 0.9; FP: share of its bad grasps scoring 0.9 or more.\n\n",
    );
    for r in reports {
        let Some(g) = r.groups.first() else { continue };
        let _ = writeln!(s, "**{}**\n", r.experiment);
        let _ = writeln!(s, "| energy | grasps | good | FN@0.9 | FP@0.9 |");
        let _ = writeln!(s, "|---|---:|---:|---:|---:|");
        for b in &g.by_energy {
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {} |",
                b.energies,
                b.grasps,
                b.good,
                b.fn_at_0_9.map_or("–".into(), pct),
                b.fp_at_0_9.map_or("–".into(), pct),
            );
        }
        s.push('\n');
    }
    s
}

/// Per experiment and group, how often the nearest neighbour has the wrong label.
pub fn nearest_markdown(reports: &[Report]) -> String {
    let mut s = String::from(
        "## Nearest neighbours\n\nThe nearest neighbour weighs most in the score: a good grasp whose nearest neighbour is bad rarely reaches 0.9.\n\n| experiment | group | good grasps with a bad nearest | of which another object's | bad grasps with a good nearest |\n|---|---|---:|---:|---:|\n",
    );
    let p = |x: Option<f64>| x.map_or("–".into(), pct);
    for r in reports {
        for g in &r.groups {
            let n = &g.nearest;
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {} |",
                r.experiment,
                g.name,
                p(n.good_with_bad_nearest),
                p(n.of_which_other_object),
                p(n.bad_with_good_nearest),
            );
        }
    }
    s.push('\n');
    s
}

/// Writes `NAME.json` (every figure and record) and `NAME.md` (the summary) for `reports`
/// into `dir`, atomically.
pub fn write_reports(
    dir: &Path,
    name: &str,
    reports: &[Report],
    extra_markdown: &str,
) -> std::io::Result<()> {
    let json = serde_json::to_vec_pretty(reports).map_err(std::io::Error::other)?;
    write_atomic(&dir.join(format!("{name}.json")), &json)?;
    let mut md = String::from(
        "# graspmatch experiments\n\nFP@t: share of bad grasps scoring at least t (kept); FN@t: share of good grasps scoring below t (discarded).\n\n",
    );
    md.push_str(&markdown(reports));
    md.push('\n');
    for r in reports {
        let name = r
            .plot
            .file_name()
            .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
        let _ = writeln!(md, "![{}]({name}.png)\n", r.experiment);
    }
    md.push_str(&energy_markdown(reports));
    md.push_str(&nearest_markdown(reports));
    md.push_str(extra_markdown);
    write_atomic(&dir.join(format!("{name}.md")), md.as_bytes())
}

/// Writes `bytes` to `path` through a temporary file and a rename
/// ([`graspmatch_geometry::atomic::write_atomic`]).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    graspmatch_geometry::atomic::write_atomic(path, bytes)
}
