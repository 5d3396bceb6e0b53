//! # graspmatch-atomic
//!
//! Writing files whole or not at all, for every output graspmatch writes (databases,
//! scores, reports, plots, images): the bytes go to a temporary file `.NAME.tmp-PID` in the
//! target's folder, are synced, and the file is renamed over the target, whose folder is
//! then synced. A reader sees the old file or the new one, never half of one; a process
//! killed at any moment leaves the old file (and at worst the temporary one); any error
//! removes the temporary file. When the path is a symlink, its target is what is replaced:
//! the link stays a link.
//!
//! ```no_run
//! graspmatch_atomic::write(std::path::Path::new("scores.json"), b"{}")?;
//! # Ok::<(), std::io::Error>(())
//! ```

use std::io::Write;
use std::path::{Path, PathBuf};

/// Symlinks followed at most (a longer chain is taken as a loop).
const MAX_LINKS: usize = 40;

/// The file a write to `path` replaces: `path` itself, or, when it is a symlink, the file
/// the chain of links ends at (relative links resolved against their folder). A dangling
/// link's target is created.
pub fn target(path: &Path) -> std::io::Result<PathBuf> {
    let mut p = path.to_path_buf();
    for _ in 0..MAX_LINKS {
        match std::fs::symlink_metadata(&p) {
            Ok(m) if m.file_type().is_symlink() => {
                let link = std::fs::read_link(&p)?;
                p = match p.parent() {
                    Some(dir) if link.is_relative() => dir.join(link),
                    _ => link,
                };
            }
            _ => return Ok(p),
        }
    }
    Err(std::io::Error::other(format!(
        "{}: more than {MAX_LINKS} symlinks (a loop?)",
        path.display()
    )))
}

/// The temporary file a write to `target` goes through: `.NAME.tmp-PID` beside it.
pub fn temp_path(target: &Path) -> PathBuf {
    let name = target
        .file_name()
        .map_or_else(|| "out".into(), |n| n.to_string_lossy().into_owned());
    target.with_file_name(format!(".{name}.tmp-{}", std::process::id()))
}

/// Removes the temporary files of earlier writes to `target` whose process is gone (killed
/// with SIGKILL or by a power cut, it could not remove its own): `.NAME.tmp-PID` beside it,
/// for a PID with no `/proc/PID`. Elsewhere than Linux, nothing is removed. Best effort:
/// a file that cannot be listed or removed is left.
pub fn remove_stale(target: &Path) {
    if !Path::new("/proc/self").exists() {
        return;
    }
    let (Some(dir), Some(name)) = (target.parent(), target.file_name()) else {
        return;
    };
    let dir = if dir.as_os_str().is_empty() {
        Path::new(".")
    } else {
        dir
    };
    let prefix = format!(".{}.tmp-", name.to_string_lossy());
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let file = e.file_name().to_string_lossy().into_owned();
        let Some(pid) = file
            .strip_prefix(&prefix)
            .and_then(|p| p.parse::<u32>().ok())
        else {
            continue;
        };
        if pid != std::process::id() && !Path::new(&format!("/proc/{pid}")).exists() {
            let _ = std::fs::remove_file(e.path());
        }
    }
}

/// Replaces `path` (see [`target`]) by the file `fill` writes at the temporary path it is
/// given (and syncs, if it wants the data on disk before the rename; [`write`] does).
/// Nothing is left behind on an error.
pub fn write_with(
    path: &Path,
    fill: impl FnOnce(&Path) -> std::io::Result<()>,
) -> std::io::Result<()> {
    let target = target(path)?;
    if std::fs::metadata(&target).is_ok_and(|m| !m.is_file()) {
        return Err(std::io::Error::other(format!(
            "{}: not a regular file, not replaced",
            path.display()
        )));
    }
    remove_stale(&target);
    let tmp = temp_path(&target);
    let r = fill(&tmp).and_then(|()| std::fs::rename(&tmp, &target));
    if r.is_err() {
        let _ = std::fs::remove_file(&tmp);
        return r;
    }
    // The rename on disk too (best effort: not every file system syncs a folder).
    if let Some(dir) = target.parent().filter(|d| !d.as_os_str().is_empty())
        && let Ok(d) = std::fs::File::open(dir)
    {
        let _ = d.sync_all();
    }
    Ok(())
}

/// Replaces `path` (see [`target`]) by `bytes`, synced before the rename.
pub fn write(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    write_with(path, |tmp| {
        let mut f = std::fs::File::create(tmp)?;
        f.write_all(bytes)?;
        f.sync_all()
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A scratch folder, removed when the test drops it.
    fn dir(name: &str) -> tempfile::TempDir {
        tempfile::Builder::new()
            .prefix(&format!("gm-atomic-{name}-"))
            .tempdir()
            .expect("dir")
    }

    #[test]
    fn writes_replace_the_file_and_leave_nothing_else() {
        let scratch = dir("plain");
        let d = scratch.path();
        let f = d.join("a.json");
        write(&f, b"one").expect("write");
        write(&f, b"two").expect("again");
        assert_eq!(std::fs::read(&f).expect("read"), b"two");
        assert_eq!(std::fs::read_dir(d).expect("dir").count(), 1);
        // A failing fill leaves the old file and no temporary one.
        let e = write_with(&f, |tmp| {
            std::fs::write(tmp, b"half")?;
            Err(std::io::Error::other("stopped"))
        });
        assert!(e.is_err());
        assert_eq!(std::fs::read(&f).expect("read"), b"two");
        assert_eq!(std::fs::read_dir(d).expect("dir").count(), 1);
        // A folder where the file should be is not replaced.
        let sub = d.join("sub");
        std::fs::create_dir(&sub).expect("sub");
        assert!(write(&sub, b"x").is_err());
        assert!(sub.is_dir());
    }

    /// A temporary file of a process that is gone (kill -9) is removed by the next write;
    /// one of a live process is left to it.
    #[cfg(target_os = "linux")]
    #[test]
    fn the_next_write_removes_temporary_files_of_dead_processes() {
        let scratch = dir("stale");
        let d = scratch.path();
        let f = d.join("a.json");
        let dead = d.join(".a.json.tmp-4294967295");
        let live = d.join(".a.json.tmp-1");
        let other = d.join(".b.json.tmp-4294967295");
        for p in [&dead, &live, &other] {
            std::fs::write(p, b"half").expect("write");
        }
        write(&f, b"whole").expect("write");
        assert!(!dead.exists());
        assert!(live.exists(), "pid 1 is alive");
        assert!(other.exists(), "another file's");
        assert_eq!(std::fs::read(&f).expect("read"), b"whole");
    }

    #[cfg(unix)]
    #[test]
    fn a_symlink_stays_a_link_and_its_target_is_replaced() {
        let scratch = dir("link");
        let d = scratch.path();
        let real = d.join("real.json");
        std::fs::write(&real, b"old").expect("write");
        let link = d.join("link.json");
        std::os::unix::fs::symlink("real.json", &link).expect("symlink");
        write(&link, b"new").expect("through the link");
        assert!(
            std::fs::symlink_metadata(&link)
                .expect("meta")
                .file_type()
                .is_symlink()
        );
        assert_eq!(std::fs::read(&real).expect("read"), b"new");
        // A loop is an error, not a hang.
        let a = d.join("a");
        let b = d.join("b");
        std::os::unix::fs::symlink(&b, &a).expect("a");
        std::os::unix::fs::symlink(&a, &b).expect("b");
        assert!(write(&a, b"x").is_err());
        // A dangling link's target is created.
        let dangling = d.join("dangling");
        std::os::unix::fs::symlink("made.json", &dangling).expect("dangling");
        write(&dangling, b"made").expect("write");
        assert_eq!(std::fs::read(d.join("made.json")).expect("read"), b"made");
    }
}
