//! `experiment labels`: the quality metric's verdict against the physics trials, on a
//! database built with both.

use std::path::Path;

use graspmatch_db::Database;

use super::{out_dir, write_json, write_text};
use crate::experiments::ExperimentError;
use crate::labels::{Agreement, LabelPair, agreement, markdown};

/// What `experiment labels` found.
#[derive(Debug, Clone)]
pub struct LabelReport {
    /// Over all the database's grasps.
    pub all: Agreement,
    /// The report written to `labels.md`.
    pub markdown: String,
}

/// `experiment labels` on the database `db_path`: writes `labels.{md,json,png,svg}` into
/// `dir`.
pub fn labels(db_path: &Path, dir: &Path) -> Result<LabelReport, ExperimentError> {
    out_dir(dir)?;
    let db = Database::open(db_path)?;
    let Some(physics) = db.physics_labels()? else {
        return Err(ExperimentError::Database(format!(
            "{}: no physics labels (label kind {:?}); build it with `build-db --labels both`",
            db_path.display(),
            db.metadata().label_kind
        )));
    };
    let pairs: Vec<LabelPair> = (0..db.len())
        .map(|i| {
            let e = db.entry(i).unwrap_or_default();
            LabelPair {
                object: e.object,
                quality: e.quality,
                success: physics.get(i).copied().unwrap_or(0.0),
            }
        })
        .collect();
    let all = agreement(&pairs);
    let mut md = String::from("# The quality metric against physics trials\n\n");
    md.push_str(&markdown(
        &format!(
            "All objects ({})",
            db_path.file_name().map_or_else(
                || db_path.display().to_string(),
                |n| n.to_string_lossy().into_owned()
            )
        ),
        &all,
    ));
    md.push_str(
        "\n| object | grasps | metric good | held | agreement |\n|---|---:|---:|---:|---:|\n",
    );
    let mut per_object = Vec::new();
    for (o, src) in db.metadata().sources.iter().enumerate() {
        let mine: Vec<LabelPair> = pairs
            .iter()
            .copied()
            .filter(|p| p.object == o as u32)
            .collect();
        let a = agreement(&mine);
        let free = mine.iter().filter(|p| p.quality >= 0.0);
        let good = free.clone().filter(|p| p.metric_good()).count();
        let held = free.filter(|p| p.held()).count();
        md.push_str(&format!(
            "| {} | {} | {} | {} | {:.1}% |\n",
            src.name,
            mine.len(),
            good,
            held,
            100.0 * a.confusion.agreement()
        ));
        per_object.push(serde_json::json!({"object": src.name, "agreement": a}));
    }
    md.push_str("\n![labels](labels.png)\n");
    crate::plots::write_label_figure(
        &dir.join("labels"),
        "Quality metric against physics trials",
        &pairs,
        &all,
    )?;
    let json = serde_json::json!({
        "database": db_path.display().to_string(),
        "physics": db.metadata().build.get("physics"),
        "all": all,
        "per_object": per_object,
    });
    write_json(&dir.join("labels.json"), &json)?;
    write_text(&dir.join("labels.md"), &md)?;
    Ok(LabelReport { all, markdown: md })
}
