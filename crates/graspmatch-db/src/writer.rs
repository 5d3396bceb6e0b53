//! Writing a database file atomically: to a temporary file beside the target, then rename.

use std::io::Write;
use std::path::Path;

use graspmatch_core::{Encoding, GridDatabase};

#[cfg(target_endian = "big")]
compile_error!(
    "graspmatch-db stores little-endian words and maps them directly; big-endian hosts are not supported"
);

use crate::error::DbError;
use crate::format::{
    ALIGN, FORMAT_VERSION, HEADER_LEN, Header, SECTION_RECORD_LEN, Section, TRI_FORMAT_VERSION,
    align_up, header_crc, kind,
};
use crate::meta::{DbMetadata, EntryMeta};

/// Writes `grids` with per-entry `entries` and `meta` to `path`.
///
/// The file appears complete or not at all: it is written to a temporary file in the same
/// folder, flushed to disk, then renamed over `path`. `meta.entries` is set from `grids`.
pub fn write(
    path: &Path,
    grids: &GridDatabase,
    entries: &[EntryMeta],
    meta: &DbMetadata,
) -> Result<(), DbError> {
    write_with_physics(path, grids, entries, meta, None)
}

/// As [`write()`], with an optional physics section: each entry's share of physics trials
/// that held, in `[0, 1]` (see `graspmatch-physics`).
pub fn write_with_physics(
    path: &Path,
    grids: &GridDatabase,
    entries: &[EntryMeta],
    meta: &DbMetadata,
    physics: Option<&[f32]>,
) -> Result<(), DbError> {
    let core = |source| DbError::Core {
        path: path.to_path_buf(),
        source,
    };
    if entries.len() != grids.len() {
        return Err(core(graspmatch_core::CoreError::ShapeMismatch(format!(
            "{} grids but {} entry records",
            grids.len(),
            entries.len()
        ))));
    }
    meta.check(physics.is_some())
        .map_err(|what| DbError::Corrupt {
            path: path.to_path_buf(),
            what: format!("would break the format: {what}"),
        })?;
    if let Some((i, what)) = entries
        .iter()
        .enumerate()
        .find_map(|(i, e)| e.check(meta.sources.len()).err().map(|w| (i, w)))
    {
        return Err(DbError::Corrupt {
            path: path.to_path_buf(),
            what: format!("entry {i} would break the format: {what}"),
        });
    }
    if &meta.spec != grids.spec() {
        return Err(core(graspmatch_core::CoreError::ShapeMismatch(
            "the metadata's grid spec is not the grids'".into(),
        )));
    }
    if let Some(p) = physics {
        if p.len() != grids.len() {
            return Err(core(graspmatch_core::CoreError::ShapeMismatch(format!(
                "{} grids but {} physics labels",
                grids.len(),
                p.len()
            ))));
        }
        if let Some(bad) = p.iter().find(|v| !(0.0..=1.0).contains(*v)) {
            return Err(core(graspmatch_core::CoreError::ShapeMismatch(format!(
                "physics label {bad} is not a share in [0, 1]"
            ))));
        }
    }
    let mut meta = meta.clone();
    meta.entries = grids.len() as u64;
    let meta_json = serde_json::to_vec_pretty(&meta).map_err(|e| DbError::Corrupt {
        path: path.to_path_buf(),
        what: format!("metadata cannot be encoded: {e}"),
    })?;
    let labels: Vec<u8> = grids
        .labels()
        .iter()
        .flat_map(|l| l.to_le_bytes())
        .collect();
    let records: Vec<u8> = entries.iter().flat_map(|e| e.encode()).collect();
    let physics: Option<Vec<u8>> =
        physics.map(|p| p.iter().flat_map(|l| l.to_le_bytes()).collect());

    let mut payloads: Vec<(u32, &[u8])> = vec![
        (kind::META, &meta_json),
        (kind::LABELS, &labels),
        (kind::ENTRIES, &records),
    ];
    if let Some(p) = &physics {
        payloads.push((kind::PHYSICS, p));
    }
    let (version, level0) = match grids.encoding() {
        Encoding::Tri => (TRI_FORMAT_VERSION, kind::LEVEL0),
        Encoding::Perfect => (FORMAT_VERSION, kind::PERFECT0),
    };
    for level in 0..grids.spec().level_count() {
        payloads.push((
            level0 + level as u32,
            bytemuck::cast_slice(grids.level_words(level)),
        ));
    }

    let table_len = payloads.len() * SECTION_RECORD_LEN;
    let mut offset = align_up(HEADER_LEN + table_len);
    let mut sections = Vec::with_capacity(payloads.len());
    for (k, bytes) in &payloads {
        sections.push(Section {
            kind: *k,
            crc: crc32fast::hash(bytes),
            offset: offset as u64,
            len: bytes.len() as u64,
        });
        offset = align_up(offset + bytes.len());
    }
    let file_len = sections
        .last()
        .map_or(offset, |s| (s.offset + s.len) as usize);
    let table: Vec<u8> = sections.iter().flat_map(|s| s.encode()).collect();
    let mut header = Header {
        version,
        sections: sections.len() as u32,
        file_len: file_len as u64,
        crc: 0,
    };
    header.crc = header_crc(&header.encode(), &table);

    let result = graspmatch_atomic::write_with(path, |tmp| {
        let file = std::fs::File::create(tmp)?;
        let mut out = std::io::BufWriter::with_capacity(1 << 20, file);
        out.write_all(&header.encode())?;
        out.write_all(&table)?;
        let mut at = HEADER_LEN + table_len;
        for (s, (_, bytes)) in sections.iter().zip(&payloads) {
            let pad = s.offset as usize - at;
            out.write_all(&[0u8; ALIGN][..pad])?;
            out.write_all(bytes)?;
            at = s.offset as usize + bytes.len();
        }
        let file = out.into_inner().map_err(|e| e.into_error())?;
        file.sync_all()
    });
    result.map_err(|source| DbError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    // An index beside the file described the grids it replaced.
    crate::index::refresh(path, grids.len())
}
