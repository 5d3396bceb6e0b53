//! The settings a database records and the ones a caller asks for: matching parameters,
//! the calibration, and which score to report.

use graspmatch_core::{Calibration, Evaluation, Gripper, MatchConfig};
use graspmatch_db::Database;
use serde::{Deserialize, Serialize};

use crate::PipelineError;

/// Version of the settings a database records (`build.settings_version`): 2 since the
/// defaults became the new-object benchmark's best; databases without it recorded
/// `zhang2011` because it was the default then, not because it was asked for.
pub const SETTINGS_VERSION: u64 = 2;

/// The validated parameters of the preset `name`.
pub fn preset(name: &str) -> Result<MatchConfig, PipelineError> {
    match MatchConfig::preset(name) {
        Some(c) => Ok(c.validated()?),
        None => Err(PipelineError::Invalid(format!(
            "unknown preset '{name}' (known: {})",
            MatchConfig::preset_names().join(", ")
        ))),
    }
}

/// The matching parameters `db` records, when it records any that count: version 2 on,
/// or an older record that differs from the then-default `zhang2011`. A record that
/// cannot be read is an error naming the database.
pub fn recorded_config(db: &Database) -> Result<Option<MatchConfig>, PipelineError> {
    let build = &db.metadata().build;
    let Some(recorded) = build.get("matching") else {
        return Ok(None);
    };
    let config = serde_json::from_value::<MatchConfig>(recorded.clone())
        .map_err(|e| e.to_string())
        .and_then(|c| c.validated().map_err(|e| e.to_string()))
        .map_err(|e| {
            PipelineError::Invalid(format!(
                "{}: the matching parameters it records cannot be used ({e}); name a --preset",
                db.path().display()
            ))
        })?;
    let version = build
        .get("settings_version")
        .and_then(|v| v.as_u64())
        .unwrap_or(1);
    Ok(
        (version >= SETTINGS_VERSION || config != MatchConfig::zhang2011().validated()?)
            .then_some(config),
    )
}

/// The parameters to match `db` with: `explicit` when given (validated), else the ones it
/// records ([`recorded_config`]), else [`graspmatch_core::DEFAULT_PRESET`].
pub fn config_for_db(
    db: &Database,
    explicit: Option<MatchConfig>,
) -> Result<MatchConfig, PipelineError> {
    match explicit {
        Some(c) => Ok(c.validated()?),
        None => match recorded_config(db)? {
            Some(c) => Ok(c),
            None => preset(graspmatch_core::DEFAULT_PRESET),
        },
    }
}

/// The calibration `db` records (`db calibrate`), if any; one that cannot be read is an
/// error naming the database. One that reads features this version does not know (fitted
/// by a newer graspmatch) is passed over with a warning, so that the database is scored as
/// an uncalibrated one ([`score_for_db`] refuses `--score probability` on it, naming them).
pub fn calibration_for_db(db: &Database) -> Result<Option<Calibration>, PipelineError> {
    let Some(v) = db.metadata().build.get("calibration") else {
        return Ok(None);
    };
    let newer = unknown_features(v);
    if !newer.is_empty() {
        static WARNED: std::sync::Once = std::sync::Once::new();
        WARNED.call_once(|| {
            tracing::warn!(
                "{}: its calibration reads features this version does not know ({}); scoring \
                 it as an uncalibrated database (a newer graspmatch fitted it: upgrade, or \
                 recalibrate with `graspmatch db calibrate`)",
                db.path().display(),
                newer.join(", ")
            )
        });
        return Ok(None);
    }
    serde_json::from_value::<Calibration>(v.clone())
        .map_err(|e| e.to_string())
        .and_then(|c| c.validated().map_err(|e| e.to_string()))
        .map(Some)
        .map_err(|e| {
            PipelineError::Invalid(format!(
                "{}: the calibration it records cannot be used ({e})",
                db.path().display()
            ))
        })
}

/// The features `db`'s calibration reads (or its screen does) that this version does not
/// know: a newer graspmatch fitted it, and [`calibration_for_db`] passes it over.
pub fn newer_calibration_features(db: &Database) -> Vec<String> {
    db.metadata()
        .build
        .get("calibration")
        .map(unknown_features)
        .unwrap_or_default()
}

/// The feature names of a recorded calibration (and of its screen) that this version does
/// not know.
fn unknown_features(v: &serde_json::Value) -> Vec<String> {
    let known = |name: &str| {
        graspmatch_core::Feature::ALL
            .iter()
            .any(|f| f.name() == name)
    };
    let mut out: Vec<String> = Vec::new();
    let mut at = Some(v);
    while let Some(record) = at {
        if let Some(features) = record.get("features").and_then(|f| f.as_array()) {
            for name in features.iter().filter_map(|f| f.as_str()) {
                if !known(name) && !out.iter().any(|o| o == name) {
                    out.push(name.to_string());
                }
            }
        }
        at = record.get("screen");
    }
    out
}

/// Which score a grasp is given.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ScoreKind {
    /// The graspable feature score.
    Matching,
    /// The mean of it and the database-free baseline's.
    Hybrid,
    /// The calibrated probability that the grasp holds (calibrated databases).
    Probability,
}

impl ScoreKind {
    /// The kind named `name` (`matching`, `hybrid`, `probability`).
    pub fn parse(name: &str) -> Result<Self, PipelineError> {
        match name {
            "matching" => Ok(Self::Matching),
            "hybrid" => Ok(Self::Hybrid),
            "probability" => Ok(Self::Probability),
            _ => Err(PipelineError::Invalid(format!(
                "unknown score '{name}' (known: matching, hybrid, probability)"
            ))),
        }
    }
}

/// The score to write or rank by: `asked` when given, else the calibrated probability when
/// `db` holds a calibration, else the one `db` records, else the hybrid (the best
/// uncalibrated score on the new-object benchmark). Asking for the probability of a
/// database without a calibration is an error.
pub fn score_for_db(asked: Option<ScoreKind>, db: &Database) -> Result<ScoreKind, PipelineError> {
    let calibrated = calibration_for_db(db)?.is_some();
    // A calibration comes after the build and supersedes the score the build chose (a
    // physics-labelled build records "matching", which a calibrated database used to keep).
    let score = asked.unwrap_or_else(|| {
        if calibrated {
            return ScoreKind::Probability;
        }
        match db.metadata().build.get("score").and_then(|v| v.as_str()) {
            Some("matching") => ScoreKind::Matching,
            _ => ScoreKind::Hybrid,
        }
    });
    if score == ScoreKind::Probability && !calibrated {
        let newer = newer_calibration_features(db);
        if !newer.is_empty() {
            return Err(PipelineError::Invalid(format!(
                "{}: --score probability: its calibration reads features this version does not know ({}); upgrade graspmatch or recalibrate it (graspmatch db calibrate)",
                db.path().display(),
                newer.join(", ")
            )));
        }
        return Err(PipelineError::Invalid(format!(
            "{}: --score probability needs a calibrated database (graspmatch db calibrate)",
            db.path().display()
        )));
    }
    Ok(score)
}

/// The score `plan` ranks its candidates by: `asked` when given, else the calibrated
/// probability when the database's calibration reads the scene around the grid (the
/// grasped object's lever, the closing axis's tilt), else the build's choice when it is the
/// matching score (a physics-labelled database), else as [`score_for_db`]. Why: on the
/// planning benchmark (65 new objects and 10 clutter scenes, `db default`'s database) a
/// calibration of the scores alone ranked worse than the matching score (the first grasp
/// held in 0.677 of single-object scenes against 0.723), one that reads the scene ranks
/// better (0.769 against 0.738 on the same database; clutter 0.900 against 1.000, one scene
/// of ten; docs/planning.md).
pub fn plan_score_for_db(
    asked: Option<ScoreKind>,
    db: &Database,
) -> Result<ScoreKind, PipelineError> {
    if asked.is_none()
        && db.metadata().build.get("score").and_then(|v| v.as_str()) == Some("matching")
        && !calibration_for_db(db)?.is_some_and(|c| c.needs_scene())
    {
        return Ok(ScoreKind::Matching);
    }
    score_for_db(asked, db)
}

/// How an evaluation and its baseline score become the reported score.
#[derive(Debug, Clone, PartialEq)]
pub enum ScoreRule {
    /// The graspable feature score.
    Matching,
    /// The mean of it and the baseline's.
    Hybrid,
    /// The calibrated probability of holding.
    Probability(Calibration),
}

impl ScoreRule {
    /// The rule for `kind` on `db` (its calibration read when asked for).
    pub fn for_db(kind: ScoreKind, db: &Database) -> Result<Self, PipelineError> {
        Ok(match kind {
            ScoreKind::Matching => ScoreRule::Matching,
            ScoreKind::Hybrid => ScoreRule::Hybrid,
            ScoreKind::Probability => match calibration_for_db(db)? {
                Some(c) => ScoreRule::Probability(c),
                None => {
                    return Err(PipelineError::Invalid(format!(
                        "{}: not calibrated",
                        db.path().display()
                    )));
                }
            },
        })
    }

    /// Which score this is.
    pub fn kind(&self) -> ScoreKind {
        match self {
            ScoreRule::Matching => ScoreKind::Matching,
            ScoreRule::Hybrid => ScoreKind::Hybrid,
            ScoreRule::Probability(_) => ScoreKind::Probability,
        }
    }

    /// Whether the score reads the scene around the grid ([`graspmatch_plan::Holding`]):
    /// the view must then be segmented.
    pub fn needs_scene(&self) -> bool {
        matches!(self, ScoreRule::Probability(c) if c.needs_scene())
    }

    /// Whether the score reads the points under the pads
    /// ([`graspmatch_core::Calibration::needs_pads`]).
    pub fn needs_pads(&self) -> bool {
        matches!(self, ScoreRule::Probability(c) if c.needs_pads())
    }

    /// Whether the score reads the matching score at the grasp's nearby poses
    /// ([`graspmatch_plan::nearby`]): each grasp is then matched that many more times.
    pub fn needs_nearby(&self) -> bool {
        matches!(self, ScoreRule::Probability(c) if c.needs_nearby())
    }

    /// The score of evaluation `e` whose baseline score is `baseline`, whose view says
    /// `holding` of it and whose mean score at its nearby poses is `nearby_matching` (read
    /// only where [`ScoreRule::needs_nearby`]), in [0, 1].
    pub fn of(
        &self,
        e: &Evaluation,
        baseline: f64,
        holding: &graspmatch_plan::Holding,
        nearby_matching: f64,
    ) -> f64 {
        match self {
            ScoreRule::Matching => e.score,
            ScoreRule::Hybrid => graspmatch_core::hybrid_score(e.score, baseline),
            ScoreRule::Probability(c) => c.probability(&graspmatch_core::Features {
                nearby_matching,
                ..holding.features(e.score, baseline, e.known_fraction)
            }),
        }
    }
}

/// The gripper `arg` names: a preset (`pr2`, `franka`, `robotiq-2f85`) or a `.toml` /
/// `.json` file with the fields of [`Gripper`], validated. Errors name the file.
pub fn load_gripper(arg: &str) -> Result<Gripper, PipelineError> {
    if let Some(g) = Gripper::preset(arg) {
        return Ok(g);
    }
    let path = std::path::Path::new(arg);
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase());
    let read = || {
        std::fs::read_to_string(path).map_err(|source| PipelineError::Io {
            path: path.to_path_buf(),
            source,
        })
    };
    let gripper: Gripper = match ext.as_deref() {
        Some("toml") => toml::from_str(&read()?).map_err(|e| {
            PipelineError::Invalid(format!("{arg}: not a gripper: {}", e.message()))
        })?,
        Some("json") => serde_json::from_str(&read()?)
            .map_err(|e| PipelineError::Invalid(format!("{arg}: not a gripper: {e}")))?,
        _ => {
            return Err(PipelineError::Invalid(format!(
                "unknown gripper '{arg}': a preset ({}) or a .toml/.json file",
                Gripper::preset_names().join(", ")
            )));
        }
    };
    gripper
        .validate()
        .map_err(|e| PipelineError::Invalid(format!("{arg}: {e}")))?;
    Ok(gripper)
}
