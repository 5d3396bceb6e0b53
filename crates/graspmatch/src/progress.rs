//! Progress bars on standard error (hidden when it is not a terminal).

use indicatif::{ProgressBar, ProgressStyle};

/// A bar of `len` steps labelled `what`.
pub fn bar(len: u64, what: &str) -> ProgressBar {
    let pb = ProgressBar::new(len);
    let style = ProgressStyle::with_template("{msg:>18} [{bar:40}] {pos}/{len} ({eta})")
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .progress_chars("=> ");
    pb.set_style(style);
    pb.set_message(what.to_string());
    pb
}

/// A build's progress as one bar per stage.
#[derive(Debug, Default)]
pub struct Bars {
    bar: std::sync::Mutex<Option<ProgressBar>>,
}

impl graspmatch_pipeline::Progress for Bars {
    fn begin(&self, stage: graspmatch_pipeline::Stage, total: u64) {
        if let Ok(mut b) = self.bar.lock() {
            *b = Some(bar(total, stage.name()));
        }
    }

    fn step(&self, _stage: graspmatch_pipeline::Stage, what: Option<&str>) {
        if let Ok(b) = self.bar.lock()
            && let Some(b) = b.as_ref()
        {
            b.inc(1);
            if let Some(w) = what {
                b.set_message(w.to_string());
            }
        }
    }

    fn note(&self, message: &str) {
        eprintln!("graspmatch {message}");
    }

    fn end(&self, _stage: graspmatch_pipeline::Stage) {
        if let Ok(mut b) = self.bar.lock()
            && let Some(b) = b.take()
        {
            b.finish_and_clear();
        }
    }
}
