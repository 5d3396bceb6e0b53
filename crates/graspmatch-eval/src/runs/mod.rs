//! Each experiment end to end, from files to the reports it writes: the functions behind
//! `graspmatch experiment ...`, `db calibrate` and `demo`, for the CLI and any program.
//!
//! A run takes a request (paths, typed parameters, the [`MatchSetting`] to match with),
//! reads what it needs, writes its report files atomically into the folder it is given and
//! returns what it measured; it prints nothing (long work reports through
//! [`graspmatch_pipeline::Progress`]).

pub mod benchmark;
pub mod calibrate;
pub mod demo;
pub mod label_report;
pub mod objects;
pub mod paper;

use std::path::Path;

use graspmatch_core::{MatchConfig, Matcher};
use graspmatch_db::{Database, LabelSet};

use crate::experiments::ExperimentError;

/// The matching a run uses: parameters, label set, and the tag that marks its files.
#[derive(Debug, Clone, PartialEq)]
pub struct MatchSetting {
    /// The parameters asked for; `None`: those the database records
    /// ([`graspmatch_pipeline::settings::config_for_db`]).
    pub config: Option<MatchConfig>,
    /// Which of the database's labels to match with.
    pub labels: LabelSet,
    /// A name for the parameters in file names and titles (a preset's name, a parameter
    /// file's stem); empty for the database's own or the paper's.
    pub tag: String,
}

impl Default for MatchSetting {
    fn default() -> Self {
        Self {
            config: None,
            labels: LabelSet::Stored,
            tag: String::new(),
        }
    }
}

impl MatchSetting {
    /// The validated parameters for matching against `db`, checked to fit its grid and
    /// gripper.
    pub fn config_for(&self, db: &Database) -> Result<MatchConfig, ExperimentError> {
        let config = graspmatch_pipeline::settings::config_for_db(db, self.config.clone())?;
        graspmatch_pipeline::evaluate::check_fits(db, &config, None)?;
        Ok(config)
    }

    /// A matcher on `db` with these parameters and labels.
    pub fn matcher<'a>(&self, db: &'a Database) -> Result<Matcher<'a>, ExperimentError> {
        let config = self.config_for(db)?;
        Ok(Matcher::new(
            db.view_for(self.labels)?,
            config,
            &db.metadata().gripper,
        )?)
    }

    /// The tag, with the label set when it is not the stored one (`relaxed-physics-labels`).
    pub fn run_label(&self) -> String {
        let l = match self.labels {
            LabelSet::Stored => return self.tag.clone(),
            LabelSet::Metric => "metric-labels",
            LabelSet::Physics => "physics-labels",
        };
        if self.tag.is_empty() {
            l.into()
        } else {
            format!("{}-{l}", self.tag)
        }
    }
}

/// `stem` and `name` marked with a run label, if any.
pub(crate) fn suffixed(stem: &str, name: &str, label: &str) -> (String, String) {
    if label.is_empty() {
        (stem.into(), name.into())
    } else {
        (format!("{stem}-{label}"), format!("{name} ({label})"))
    }
}

/// Creates the report folder `dir`.
pub(crate) fn out_dir(dir: &Path) -> Result<(), ExperimentError> {
    std::fs::create_dir_all(dir).map_err(ExperimentError::io(dir))
}

/// `value` as pretty JSON written atomically to `path`.
pub(crate) fn write_json<T: serde::Serialize + ?Sized>(
    path: &Path,
    value: &T,
) -> Result<(), ExperimentError> {
    let bytes = serde_json::to_vec_pretty(value)
        .map_err(|e| ExperimentError::Other(format!("{}: {e}", path.display())))?;
    crate::report::write_atomic(path, &bytes).map_err(ExperimentError::io(path))
}

/// `text` written atomically to `path`.
pub(crate) fn write_text(path: &Path, text: &str) -> Result<(), ExperimentError> {
    crate::report::write_atomic(path, text.as_bytes()).map_err(ExperimentError::io(path))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn run_labels_mark_the_setting_and_a_label_set_other_than_the_stored_one() {
        let mut s = MatchSetting::default();
        assert_eq!(s.run_label(), "");
        s.labels = LabelSet::Physics;
        assert_eq!(s.run_label(), "physics-labels");
        s.tag = "relaxed".into();
        assert_eq!(s.run_label(), "relaxed-physics-labels");
        s.labels = LabelSet::Stored;
        assert_eq!(s.run_label(), "relaxed");
        assert_eq!(
            suffixed("ideal", "ideal grids", "relaxed"),
            ("ideal-relaxed".into(), "ideal grids (relaxed)".into())
        );
        assert_eq!(
            suffixed("ideal", "ideal grids", ""),
            ("ideal".into(), "ideal grids".into())
        );
    }
}
