//! The paper's experiments and its open questions on a database: leave-one-out on ideal
//! grids, single-view scans, database size and pruning.

use std::path::PathBuf;
use std::time::Instant;

use graspmatch_core::MatchMode;
use graspmatch_db::Database;
use graspmatch_geometry::Mesh;
use graspmatch_sensor::simulate::NoiseModel;

use super::{MatchSetting, out_dir, suffixed, write_json, write_text};
use crate::experiments::{
    self, ExperimentError, Protocol, PruningRow, SingleViewParams, SizePoint,
};
use crate::plots::write_lines;
use crate::report::{Report, make_report, write_reports};

/// What `experiment ideal` runs.
#[derive(Debug, Clone)]
pub struct IdealRequest {
    /// The database.
    pub db: PathBuf,
    /// A second database whose grids are the queries (same grid and gripper), if any.
    pub queries: Option<PathBuf>,
    /// The protocols, in order.
    pub protocols: Vec<Protocol>,
    /// Pruned or exhaustive matching.
    pub mode: MatchMode,
    /// Every `stride`-th grasp is a query.
    pub stride: usize,
    /// The matching.
    pub setting: MatchSetting,
    /// Where the reports and plots go (`ideal.md`, `ideal-*.{png,svg}`).
    pub out_dir: PathBuf,
}

/// `experiment ideal`: leave-one-out on the database's perfect-information grids, one
/// report a protocol; writes `ideal.{md,json}` and each report's plots.
pub fn ideal(req: &IdealRequest) -> Result<Vec<Report>, ExperimentError> {
    out_dir(&req.out_dir)?;
    let db = Database::open(&req.db)?;
    let matcher = req.setting.matcher(&db)?;
    let queries = req.queries.as_deref().map(Database::open).transpose()?;
    let label = req.setting.run_label();
    let label = match &queries {
        Some(_) if label.is_empty() => "cross".to_string(),
        Some(_) => format!("{label}-cross"),
        None => label,
    };
    let mut reports = Vec::new();
    for &p in &req.protocols {
        let (stem, name) = match p {
            Protocol::LeaveOneGraspOut => ("ideal-grasp-out", "ideal grids, leave one grasp out"),
            Protocol::LeaveOneObjectOut => {
                ("ideal-object-out", "ideal grids, leave one object out")
            }
        };
        let (stem, name) = suffixed(stem, name, &label);
        let t = Instant::now();
        let records = match &queries {
            None => experiments::ideal(&db, &matcher, p, req.mode, req.stride)?,
            Some(q) => experiments::ideal_cross(
                &db,
                &matcher,
                q,
                req.setting.labels,
                p,
                req.mode,
                req.stride,
            )?,
        };
        tracing::info!(
            experiment = name,
            grasps = records.len(),
            seconds = t.elapsed().as_secs_f64(),
            "scored"
        );
        reports.push(make_report(&req.out_dir, &stem, &name, records, false)?);
    }
    write_reports(&req.out_dir, "ideal", &reports, "")
        .map_err(ExperimentError::io(&req.out_dir))?;
    Ok(reports)
}

/// What `experiment single-view` runs.
#[derive(Debug, Clone)]
pub struct SingleViewRequest {
    /// Scans of each object.
    pub views: usize,
    /// Good and bad grasps scored per scan, each.
    pub per_class: usize,
    /// The simulated camera's noise.
    pub noise: NoiseModel,
    /// Seed of the views and the grasps.
    pub seed: u64,
    /// Which grasps are left out of the database when one is scored.
    pub protocol: Protocol,
    /// The matching.
    pub setting: MatchSetting,
    /// Where the report's plots go.
    pub out_dir: PathBuf,
}

/// `experiment single-view`: the database's grasps scored from simulated single scans of
/// `meshes` (the database's sources, [`super::objects::meshes_for`]); writes the report's
/// plots and returns it (the caller writes the summary with
/// [`crate::report::write_reports`]).
pub fn single_view(
    db: &Database,
    meshes: &[Option<Mesh>],
    req: &SingleViewRequest,
) -> Result<Report, ExperimentError> {
    out_dir(&req.out_dir)?;
    let matcher = req.setting.matcher(db)?;
    let params = SingleViewParams {
        views: req.views,
        per_class: req.per_class,
        noise: req.noise,
        seed: req.seed,
        protocol: req.protocol,
        ..SingleViewParams::default()
    };
    let records = experiments::single_view(db, &matcher, meshes, &params)?;
    if records.is_empty() {
        return Err(ExperimentError::Other(
            "no grasp was scanned: are the meshes those of the database?".into(),
        ));
    }
    let (stem, name) = suffixed(
        "single-view",
        "single-view scans, leave one object out",
        &req.setting.run_label(),
    );
    Ok(make_report(&req.out_dir, &stem, &name, records, true)?)
}

/// What `experiment db-size` runs.
#[derive(Debug, Clone)]
pub struct DbSizeRequest {
    /// The database.
    pub db: PathBuf,
    /// Sub-database sizes in grids (the whole database is always measured too).
    pub sizes: Vec<usize>,
    /// Queries at each size.
    pub queries: usize,
    /// Seed of the subsets and the queries.
    pub seed: u64,
    /// The protocols (at least one).
    pub protocols: Vec<Protocol>,
    /// The matching.
    pub setting: MatchSetting,
    /// Where `db-size.{md,json}` and the plots go.
    pub out_dir: PathBuf,
}

/// What `experiment db-size` measured.
#[derive(Debug, Clone)]
pub struct DbSizeReport {
    /// One point a size, protocol and mode.
    pub points: Vec<SizePoint>,
    /// The table written to `db-size.md`.
    pub markdown: String,
}

fn short(p: Protocol) -> &'static str {
    match p {
        Protocol::LeaveOneGraspOut => "grasp out",
        Protocol::LeaveOneObjectOut => "object out",
    }
}

/// `experiment db-size`: accuracy and speed against database size.
pub fn db_size(req: &DbSizeRequest) -> Result<DbSizeReport, ExperimentError> {
    let Some(&first) = req.protocols.first() else {
        return Err(ExperimentError::Other("db-size needs a protocol".into()));
    };
    out_dir(&req.out_dir)?;
    let db = Database::open(&req.db)?;
    let config = req.setting.config_for(&db)?;
    let mut sizes = req.sizes.clone();
    if !sizes.contains(&db.len()) {
        sizes.push(db.len());
    }
    sizes.sort_unstable();
    let points = experiments::db_size(&db, &config, &sizes, req.queries, req.seed, &req.protocols)?;
    let series = |m: MatchMode, pr: Protocol, f: &dyn Fn(&SizePoint) -> Option<f64>| {
        points
            .iter()
            .filter(|p| p.mode == m && p.protocol == pr)
            .filter_map(|p| f(p).map(|y| (p.db_grids as f64, y)))
            .collect::<Vec<(f64, f64)>>()
    };
    let modes = [
        (MatchMode::Pruned, "pruned"),
        (MatchMode::Exhaustive, "exhaustive"),
    ];
    let mut accuracy = Vec::new();
    for &pr in &req.protocols {
        for (m, name) in modes {
            accuracy.push((
                format!("{name}, {}", short(pr)),
                series(m, pr, &|p| p.roc_auc),
            ));
        }
    }
    // Speed does not depend on the protocol: the first one's.
    let speed: Vec<(String, Vec<(f64, f64)>)> = modes
        .iter()
        .map(|&(m, name)| {
            (
                name.to_string(),
                series(m, first, &|p| Some(p.queries_per_s)),
            )
        })
        .collect();
    write_lines(
        &req.out_dir.join("db-size-accuracy"),
        "accuracy against database size (ideal grids)",
        "database grids",
        "ROC AUC",
        true,
        &accuracy,
    )?;
    write_lines(
        &req.out_dir.join("db-size-speed"),
        "query speed against database size (2 threads)",
        "database grids",
        "queries per second",
        true,
        &speed,
    )?;
    let mut md = String::from(
        "| database grids | protocol | mode | ROC AUC | FP@0.9 | FN@0.9 | no match | queries/s |\n|---|---|---|---|---|---|---|---|\n",
    );
    for p in &points {
        md.push_str(&format!(
            "| {} | {} | {:?} | {} | {:.1} % | {:.1} % | {:.1} % | {:.0} |\n",
            p.db_grids,
            short(p.protocol),
            p.mode,
            p.roc_auc.map_or("n/a".into(), |x| format!("{x:.3}")),
            100.0 * p.fp_at_0_9,
            100.0 * p.fn_at_0_9,
            100.0 * p.no_match_fraction,
            p.queries_per_s
        ));
    }
    write_json(&req.out_dir.join("db-size.json"), &points)?;
    write_text(&req.out_dir.join("db-size.md"), &md)?;
    Ok(DbSizeReport {
        points,
        markdown: md,
    })
}

/// What `experiment pruning` runs.
#[derive(Debug, Clone)]
pub struct PruningRequest {
    /// The database.
    pub db: PathBuf,
    /// Every `stride`-th grasp is a query.
    pub stride: usize,
    /// The matching (the base setting the pruning variants depart from).
    pub setting: MatchSetting,
    /// Where `pruning.{md,json}` go.
    pub out_dir: PathBuf,
}

/// What `experiment pruning` measured.
#[derive(Debug, Clone)]
pub struct PruningReport {
    /// One row a pruning setting.
    pub rows: Vec<PruningRow>,
    /// The table written to `pruning.md`.
    pub markdown: String,
}

/// `experiment pruning`: what each pruning setting costs in accuracy and buys in speed.
pub fn pruning(req: &PruningRequest) -> Result<PruningReport, ExperimentError> {
    out_dir(&req.out_dir)?;
    let db = Database::open(&req.db)?;
    let config = req.setting.config_for(&db)?;
    let rows = experiments::pruning(&db, &config, req.stride)?;
    let mut md = String::from(
        "| setting | ROC AUC pruned | ROC AUC exhaustive | mean abs. score difference | no match | queries/s |\n|---|---|---|---|---|---|\n",
    );
    for r in &rows {
        md.push_str(&format!(
            "| {} | {} | {} | {:.3} | {:.1} % | {:.0} |\n",
            r.setting,
            r.roc_auc_pruned.map_or("n/a".into(), |x| format!("{x:.3}")),
            r.roc_auc_exhaustive
                .map_or("n/a".into(), |x| format!("{x:.3}")),
            r.mean_abs_score_difference,
            100.0 * r.no_match_fraction,
            r.queries_per_s
        ));
    }
    write_json(&req.out_dir.join("pruning.json"), &rows)?;
    write_text(&req.out_dir.join("pruning.md"), &md)?;
    Ok(PruningReport { rows, markdown: md })
}
