//! The coarse index beside a database file (`<database>.idx`): the tree of
//! [`graspmatch_core::CoarseIndex`], stored so that a large database is not re-indexed
//! every time it is opened.
//!
//! Layout (little-endian): the magic `GMINDEX1` (8 bytes), the format version (u32, 1), the
//! leaf size it was built with (u32), the entry count (u64), the node count (u64), the CRC-32
//! of the database's coarsest grid level as it was indexed (u32), the CRC-32 of everything
//! after the header (u32); then the leaf order (a u32 entry per entry) and the nodes (four
//! u32 each: start, end, first child, second child; `u32::MAX` children for a leaf).
//!
//! Only the tree is stored. The node bounds and the copies of the grids are recomputed from
//! the database when the index is read ([`CoarseIndex::from_parts`], which also checks the
//! tree's every rule), so a damaged or stale index file can cost speed but never change a
//! result; a stale one (the database's coarsest level changed since) is refused.

use std::path::{Path, PathBuf};

use graspmatch_core::CoarseIndex;
use graspmatch_core::index::Node;

use crate::error::DbError;
use crate::reader::Database;

const MAGIC: &[u8; 8] = b"GMINDEX1";

/// Databases of at least this many entries get an index when they are written. Below it
/// the first pruning step's full count is cheap and the index does not pay: on 13,225
/// synthetic grids it counts 70 % of the entries and matches at 0.95x the speed without it,
/// on 14,525 real ones 90 % at 0.86x; at 100,000 synthetic grids it counts 29 % and matches
/// at 1.13x (`graspmatch bench match`, README).
pub const INDEX_MIN_ENTRIES: usize = 50_000;
const VERSION: u32 = 1;
const HEADER_LEN: usize = 40;

/// Where the index of the database at `db` lives: the same path with `.idx` appended.
pub fn index_path(db: &Path) -> PathBuf {
    let mut name = db.as_os_str().to_owned();
    name.push(".idx");
    PathBuf::from(name)
}

/// CRC-32 of the database's coarsest grid level: what an index file is checked against.
fn coarsest_crc(db: &Database) -> Result<u32, DbError> {
    let view = db.view()?;
    let level = view.spec().level_count() - 1;
    Ok(crc32fast::hash(bytemuck::cast_slice(
        view.level_words(level).words,
    )))
}

/// Builds the index of `db` and writes it beside the file (atomically: a reader sees the
/// old file or the new one). Returns the index file's path.
pub fn write_index(db: &Database) -> Result<(PathBuf, CoarseIndex), DbError> {
    let index = CoarseIndex::build(&db.view()?);
    let path = index_path(db.path());
    let mut payload: Vec<u8> = Vec::with_capacity(index.len() * 4 + index.nodes().len() * 16);
    for &e in index.order() {
        payload.extend_from_slice(&e.to_le_bytes());
    }
    for n in index.nodes() {
        for v in [n.start, n.end, n.left, n.right] {
            payload.extend_from_slice(&v.to_le_bytes());
        }
    }
    let mut bytes = Vec::with_capacity(HEADER_LEN + payload.len());
    bytes.extend_from_slice(MAGIC);
    bytes.extend_from_slice(&VERSION.to_le_bytes());
    bytes.extend_from_slice(&(graspmatch_core::index::LEAF as u32).to_le_bytes());
    bytes.extend_from_slice(&(index.len() as u64).to_le_bytes());
    bytes.extend_from_slice(&(index.nodes().len() as u64).to_le_bytes());
    bytes.extend_from_slice(&coarsest_crc(db)?.to_le_bytes());
    bytes.extend_from_slice(&crc32fast::hash(&payload).to_le_bytes());
    bytes.extend_from_slice(&payload);
    graspmatch_atomic::write(&path, &bytes).map_err(|source| DbError::Io {
        path: path.clone(),
        source,
    })?;
    Ok((path, index))
}

/// After a database of `entries` entries was written to `path`: writes its index when it
/// is large enough to profit ([`INDEX_MIN_ENTRIES`]), else removes an index left beside it
/// by an earlier file (it would be refused as stale anyway).
pub(crate) fn refresh(path: &Path, entries: usize) -> Result<(), DbError> {
    let idx = index_path(path);
    if entries >= INDEX_MIN_ENTRIES {
        write_index(&Database::open(path)?)?;
    } else if idx.exists() {
        std::fs::remove_file(&idx).map_err(|source| DbError::Io { path: idx, source })?;
    }
    Ok(())
}

/// Reads the index beside `db`: `Ok(None)` when there is none, an error naming the index
/// file when it is not a valid index of this database (damaged, of another or an older
/// version of the database, or of a newer format).
pub fn read_index(db: &Database) -> Result<Option<CoarseIndex>, DbError> {
    let path = index_path(db.path());
    let bytes = match std::fs::read(&path) {
        Ok(b) => b,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(source) => return Err(DbError::Io { path, source }),
    };
    let corrupt = |what: String| DbError::Corrupt {
        path: path.clone(),
        what,
    };
    if bytes.len() < HEADER_LEN || &bytes[..8] != MAGIC {
        return Err(corrupt(
            "not a graspmatch index (bad magic or too short)".into(),
        ));
    }
    let u32_at =
        |at: usize| u32::from_le_bytes([bytes[at], bytes[at + 1], bytes[at + 2], bytes[at + 3]]);
    let u64_at = |at: usize| u64::from(u32_at(at)) | (u64::from(u32_at(at + 4)) << 32);
    let version = u32_at(8);
    if version != VERSION {
        return Err(corrupt(format!(
            "index format version {version}; this graspmatch reads {VERSION} (rebuild it with `graspmatch db index`)"
        )));
    }
    let (entries, nodes) = (u64_at(16), u64_at(24));
    let want = (entries as u128) * 4 + (nodes as u128) * 16 + HEADER_LEN as u128;
    if bytes.len() as u128 != want {
        return Err(corrupt(format!(
            "{} bytes; {entries} entries and {nodes} nodes need {want}",
            bytes.len()
        )));
    }
    let payload = &bytes[HEADER_LEN..];
    if crc32fast::hash(payload) != u32_at(36) {
        return Err(corrupt("checksum mismatch".into()));
    }
    if entries != db.len() as u64 {
        return Err(corrupt(format!(
            "indexes {entries} entries, {} holds {} (rebuild it with `graspmatch db index`)",
            db.path().display(),
            db.len()
        )));
    }
    if coarsest_crc(db)? != u32_at(32) {
        return Err(corrupt(format!(
            "made from other grids than {} holds now (rebuild it with `graspmatch db index`)",
            db.path().display()
        )));
    }
    let words: Vec<u32> = payload
        .chunks_exact(4)
        .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect();
    let (order, rest) = words.split_at(entries as usize);
    let nodes: Vec<Node> = rest
        .chunks_exact(4)
        .map(|c| Node {
            start: c[0],
            end: c[1],
            left: c[2],
            right: c[3],
        })
        .collect();
    CoarseIndex::from_parts(&db.view()?, order.to_vec(), nodes)
        .map(Some)
        .map_err(|e| corrupt(e.to_string()))
}
