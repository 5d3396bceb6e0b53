//! Progress of long pipelines, reported to the caller (the CLI's bars, a Python callable).

/// One stage of a pipeline, for progress.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    /// Objects sampled, judged and voxelised.
    Objects,
    /// Physics trials.
    PhysicsTrials,
    /// Benchmark scenes simulated and tried.
    Scenes,
    /// Passes of matching over a benchmark's scenes (tuning).
    MatchingPasses,
}

impl Stage {
    /// Its name: `objects`, `physics trials`, `scenes`, `matching passes`.
    pub fn name(self) -> &'static str {
        match self {
            Stage::Objects => "objects",
            Stage::PhysicsTrials => "physics trials",
            Stage::Scenes => "scenes",
            Stage::MatchingPasses => "matching passes",
        }
    }
}

/// Where a pipeline reports its progress (called from worker threads).
pub trait Progress: Sync {
    /// `stage` starts with `total` steps.
    fn begin(&self, stage: Stage, total: u64) {
        let _ = (stage, total);
    }
    /// One step of `stage` is done (`what`: the object's name, when it is one).
    fn step(&self, stage: Stage, what: Option<&str>) {
        let _ = (stage, what);
    }
    /// `stage` is over.
    fn end(&self, stage: Stage) {
        let _ = stage;
    }
    /// A line on what a pipeline of several steps does next (the demo's steps).
    fn note(&self, message: &str) {
        let _ = message;
    }
}

/// No progress reported.
#[derive(Debug, Clone, Copy, Default)]
pub struct Silent;

impl Progress for Silent {}
