//! Writing files whole or not at all: [`graspmatch_atomic`], the one home of atomic writes.

use std::path::Path;

/// Replaces `path` (a symlink's target, not the link) by `bytes` through a synced temporary
/// file renamed over it ([`graspmatch_atomic::write`]).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    graspmatch_atomic::write(path, bytes)
}
