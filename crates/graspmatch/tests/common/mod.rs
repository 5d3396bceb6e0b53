//! Scratch folders for the end-to-end tests: removed when the test is done with them, so
//! that runs do not pile up in the system's temporary folder (they did: about 80 MB a run).

use std::path::Path;

/// A folder of its own under the system's temporary folder, removed (with everything in it)
/// when dropped. It stands in for a `Path` wherever one is expected. Set
/// `GRASPMATCH_KEEP_TEST_DIRS=1` to keep every one (and see their paths) for debugging.
pub struct Scratch(tempfile::TempDir);

impl Scratch {
    /// A new empty folder whose name starts with `prefix`.
    pub fn new(prefix: &str) -> Self {
        let dir = tempfile::Builder::new()
            .prefix(&format!("{prefix}-"))
            .tempdir()
            .expect("a scratch folder in the temporary folder");
        Scratch(dir)
    }
}

impl std::ops::Deref for Scratch {
    type Target = Path;
    fn deref(&self) -> &Path {
        self.0.path()
    }
}

impl AsRef<Path> for Scratch {
    fn as_ref(&self) -> &Path {
        self.0.path()
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        if std::env::var_os("GRASPMATCH_KEEP_TEST_DIRS").is_some() {
            self.0.disable_cleanup(true);
            eprintln!("kept {}", self.0.path().display());
        }
    }
}
