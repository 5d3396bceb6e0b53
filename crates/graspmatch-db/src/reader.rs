//! Opening a database file: read into memory (or memory-mapped when large), every rule of
//! the format checked before any byte is trusted.

use std::io::Read;
use std::path::{Path, PathBuf};

use graspmatch_core::{DatabaseView, Encoding};
use memmap2::Mmap;

use crate::error::DbError;
use crate::format::{
    ALIGN, ENTRY_RECORD_LEN, FORMAT_VERSION, HEADER_LEN, Header, MAGIC, MAX_SECTIONS,
    SECTION_RECORD_LEN, Section, header_crc, kind,
};
use crate::meta::{DbMetadata, EntryMeta};

/// Files up to this size are read into memory when opened (a private copy that no other
/// program can change or cut short); larger ones are memory-mapped ([`Storage::Auto`]).
pub const READ_LIMIT_BYTES: u64 = 4 << 30;

/// How [`Database::open_with`] holds the file's bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Storage {
    /// Read files up to [`READ_LIMIT_BYTES`], map larger ones.
    #[default]
    Auto,
    /// Read the whole file into memory: the open database is a snapshot that no change to
    /// the file can affect.
    Read,
    /// Memory-map the file: no copy and pages shared with other processes, but a file
    /// truncated under the process makes its next read of a lost page a SIGBUS (the CLI
    /// turns that into an error line; see `docs/database-format.md`).
    Map,
}

/// The bytes of an open file.
#[derive(Debug)]
enum Bytes {
    /// Read into `u64` words (so the grid levels' `u64` views are aligned); the file's
    /// length in bytes.
    Owned(Vec<u64>, usize),
    Mapped(Mmap),
}

impl Bytes {
    fn as_slice(&self) -> &[u8] {
        match self {
            Bytes::Owned(words, len) => &bytemuck::cast_slice(words)[..*len],
            Bytes::Mapped(map) => map,
        }
    }
}

/// An open, checked database file.
#[derive(Debug)]
pub struct Database {
    path: PathBuf,
    map: Bytes,
    meta: DbMetadata,
    labels: Section,
    entries: Section,
    physics: Option<Section>,
    levels: Vec<Section>,
    encoding: Encoding,
    version: u32,
    derived_metric: std::sync::OnceLock<Vec<f32>>,
    /// The coarse index read from beside the file (`crate::index`), if there is a valid one.
    index: Option<graspmatch_core::CoarseIndex>,
    /// Why the index file beside it was not used, if there is one that is not valid.
    index_problem: Option<String>,
}

/// Which of a database's label sets to match with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LabelSet {
    /// The labels the database was built to match with (its first label section).
    Stored,
    /// The quality metric's verdict: 1 for energy in [0, 10], else 0 (derived from each
    /// entry's quality when the stored labels are physics ones).
    Metric,
    /// The share of physics trials that held (needs a database built with physics labels).
    Physics,
}

impl Database {
    /// Opens and checks `path` ([`Storage::Auto`]): every rule of `docs/database-format.md`
    /// that costs at most one pass over the file (magic, version, checksums, section bounds,
    /// alignment and overlap, sizes against the metadata, the metadata's values, every
    /// label and entry record, every grid's bit invariants). A foreign, newer, truncated or
    /// corrupted file is refused with an error naming it.
    pub fn open(path: &Path) -> Result<Self, DbError> {
        Self::open_with(path, Storage::Auto)
    }

    /// [`Database::open`] holding the bytes as `storage` says.
    pub fn open_with(path: &Path, storage: Storage) -> Result<Self, DbError> {
        let p = path.to_path_buf();
        let io = |source| DbError::Io {
            path: p.clone(),
            source,
        };
        let mut file = std::fs::File::open(path).map_err(io)?;
        let len = file.metadata().map_err(io)?.len();
        let map = match storage {
            Storage::Map => map_file(&file).map_err(io)?,
            Storage::Auto if len > READ_LIMIT_BYTES => map_file(&file).map_err(io)?,
            Storage::Auto | Storage::Read => read_file(&mut file, len).map_err(io)?,
        };
        let mut db = Self::check(p, map)?;
        // The index only saves work, so a bad one is set aside with its reason, not fatal.
        match crate::index::read_index(&db) {
            Ok(index) => db.index = index,
            Err(e) => db.index_problem = Some(e.to_string()),
        }
        Ok(db)
    }

    /// The coarse index read from beside the file (`graspmatch db index` writes it), which
    /// every view of this database hands to its matchers.
    pub fn index(&self) -> Option<&graspmatch_core::CoarseIndex> {
        self.index.as_ref()
    }

    /// Why an index file beside the database was set aside (damaged, stale, of a newer
    /// format), if one was: the database is then matched without it, with the same results.
    pub fn index_problem(&self) -> Option<&str> {
        self.index_problem.as_deref()
    }

    fn check(p: PathBuf, map: Bytes) -> Result<Self, DbError> {
        let truncated = |what: &str| DbError::Truncated {
            path: p.clone(),
            what: what.into(),
        };
        let corrupt = |what: String| DbError::Corrupt {
            path: p.clone(),
            what,
        };
        let bytes: &[u8] = map.as_slice();
        let n = bytes.len().min(MAGIC.len());
        if bytes[..n] != MAGIC[..n] {
            return Err(DbError::Foreign { path: p });
        }
        if bytes.len() < HEADER_LEN {
            return Err(truncated("the header is incomplete"));
        }
        let header = Header::decode(bytes);
        if header.version > FORMAT_VERSION {
            return Err(DbError::NewerVersion {
                path: p,
                found: header.version,
                supported: FORMAT_VERSION,
            });
        }
        if header.version == 0 {
            return Err(corrupt("format version 0".into()));
        }
        if header.sections > MAX_SECTIONS {
            return Err(corrupt(format!("{} sections listed", header.sections)));
        }
        let table_end = HEADER_LEN + header.sections as usize * SECTION_RECORD_LEN;
        if bytes.len() < table_end {
            return Err(truncated("the section table is incomplete"));
        }
        let table = &bytes[HEADER_LEN..table_end];
        if header_crc(bytes, table) != header.crc {
            return Err(corrupt("header checksum mismatch".into()));
        }
        if (bytes.len() as u64) < header.file_len {
            return Err(truncated(&format!(
                "{} of {} bytes present",
                bytes.len(),
                header.file_len
            )));
        }
        if bytes.len() as u64 != header.file_len {
            return Err(corrupt(format!(
                "{} bytes, the header says {}",
                bytes.len(),
                header.file_len
            )));
        }
        if bytes[28..HEADER_LEN].iter().any(|&b| b != 0) {
            return Err(corrupt("reserved header bytes 28-63 are not zero".into()));
        }
        if let Some(i) = table
            .chunks_exact(SECTION_RECORD_LEN)
            .position(|r| r[24..].iter().any(|&b| b != 0))
        {
            return Err(corrupt(format!(
                "reserved bytes of section record {i} are not zero"
            )));
        }
        let sections: Vec<Section> = table
            .chunks_exact(SECTION_RECORD_LEN)
            .map(Section::decode)
            .collect();
        check_layout(&sections).map_err(corrupt)?;
        for s in &sections {
            let end = s
                .offset
                .checked_add(s.len)
                .ok_or_else(|| corrupt(format!("section {} overflows", s.kind)))?;
            if end > header.file_len || s.offset < table_end as u64 || s.offset % ALIGN as u64 != 0
            {
                return Err(corrupt(format!(
                    "section {} lies outside the file or is misaligned",
                    s.kind
                )));
            }
            let data = &bytes[s.offset as usize..end as usize];
            if crc32fast::hash(data) != s.crc {
                return Err(corrupt(format!(
                    "checksum mismatch in section {}",
                    section_name(s.kind)
                )));
            }
        }
        let find = |k: u32| {
            sections
                .iter()
                .find(|s| s.kind == k)
                .copied()
                .ok_or_else(|| corrupt(format!("no {} section", section_name(k))))
        };
        let meta_s = find(kind::META)?;
        let meta: DbMetadata = serde_json::from_slice(
            &bytes[meta_s.offset as usize..(meta_s.offset + meta_s.len) as usize],
        )
        .map_err(|e| corrupt(format!("metadata: {e}")))?;
        let count = meta.entries;
        let labels = find(kind::LABELS)?;
        let entries = find(kind::ENTRIES)?;
        let want = |s: &Section, per: u64| {
            if Some(s.len) == count.checked_mul(per) {
                Ok(())
            } else {
                Err(corrupt(format!(
                    "{} section has {} bytes, {count} entries need {per} each",
                    section_name(s.kind),
                    s.len
                )))
            }
        };
        want(&labels, 4)?;
        want(&entries, ENTRY_RECORD_LEN as u64)?;
        let physics = sections.iter().find(|s| s.kind == kind::PHYSICS).copied();
        if let Some(s) = &physics {
            want(s, 4)?;
        }
        meta.check(physics.is_some()).map_err(corrupt)?;
        // Grids are stored `[occupied | empty]` (kind LEVEL0 + j) or, from version 2, as
        // occupied bits of perfect-information grids (PERFECT0 + j); never both.
        let has = |k: u32| sections.iter().any(|s| s.kind == k);
        let encoding = if has(kind::PERFECT0) && header.version >= 2 {
            if has(kind::LEVEL0) {
                return Err(corrupt("grids are stored in both encodings".into()));
            }
            Encoding::Perfect
        } else {
            Encoding::Tri
        };
        let level0 = match encoding {
            Encoding::Tri => kind::LEVEL0,
            Encoding::Perfect => kind::PERFECT0,
        };
        let mut levels = Vec::new();
        for (j, &cells) in meta.spec.levels().iter().enumerate() {
            let s = find(level0 + j as u32)?;
            want(&s, 8 * encoding.words_per_grid(cells) as u64)?;
            levels.push(s);
        }
        let db = Self {
            path: p,
            map,
            meta,
            labels,
            entries,
            physics,
            levels,
            encoding,
            version: header.version,
            derived_metric: std::sync::OnceLock::new(),
            index: None,
            index_problem: None,
        };
        db.view()?
            .check_grids()
            .map_err(|e| db.corrupt(e.to_string()))?;
        if let Some(bad) = db
            .physics_labels()?
            .and_then(|p| p.iter().find(|v| !(0.0..=1.0).contains(*v)))
        {
            return Err(db.corrupt(format!("physics label {bad} is not a share in [0, 1]")));
        }
        let objects = db.meta.sources.len();
        for (i, rec) in db
            .section(&db.entries)
            .chunks_exact(ENTRY_RECORD_LEN)
            .enumerate()
        {
            EntryMeta::decode(rec)
                .check(objects)
                .map_err(|what| db.corrupt(format!("entry {i}: {what}")))?;
        }
        Ok(db)
    }

    fn corrupt(&self, what: String) -> DbError {
        DbError::Corrupt {
            path: self.path.clone(),
            what,
        }
    }

    fn section(&self, s: &Section) -> &[u8] {
        &self.map.as_slice()[s.offset as usize..(s.offset + s.len) as usize]
    }

    /// How the file stores its grids.
    pub fn encoding(&self) -> Encoding {
        self.encoding
    }

    /// The file's format version (1: grids as two bitsets; 2: perfect-information grids
    /// as one).
    pub fn format_version(&self) -> u32 {
        self.version
    }

    /// The file's path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The metadata.
    pub fn metadata(&self) -> &DbMetadata {
        &self.meta
    }

    /// Number of entries.
    pub fn len(&self) -> usize {
        self.meta.entries as usize
    }

    /// True when the database has no entry.
    pub fn is_empty(&self) -> bool {
        self.meta.entries == 0
    }

    /// Size of the file, bytes.
    pub fn file_len(&self) -> usize {
        self.map.as_slice().len()
    }

    /// True when the file is memory-mapped rather than read into memory.
    pub fn is_mapped(&self) -> bool {
        matches!(self.map, Bytes::Mapped(_))
    }

    /// Metadata of entry `i`, or `None` past the end.
    pub fn entry(&self, i: usize) -> Option<EntryMeta> {
        self.section(&self.entries)
            .chunks_exact(ENTRY_RECORD_LEN)
            .nth(i)
            .map(EntryMeta::decode)
    }

    /// True when the file holds physics labels.
    pub fn has_physics(&self) -> bool {
        self.physics.is_some()
    }

    /// The physics success share of every entry, when the file holds them.
    pub fn physics_labels(&self) -> Result<Option<&[f32]>, DbError> {
        self.physics
            .as_ref()
            .map(|s| {
                bytemuck::try_cast_slice(self.section(s)).map_err(|e| DbError::Corrupt {
                    path: self.path.clone(),
                    what: format!("physics labels: {e}"),
                })
            })
            .transpose()
    }

    /// The labels of `set`, one per entry: slices of the file, but for metric labels of a
    /// database that stores physics ones, derived once from the entries' quality.
    pub fn labels(&self, set: LabelSet) -> Result<&[f32], DbError> {
        let stored = || -> Result<&[f32], DbError> {
            bytemuck::try_cast_slice(self.section(&self.labels)).map_err(|e| DbError::Corrupt {
                path: self.path.clone(),
                what: format!("labels: {e}"),
            })
        };
        match set {
            LabelSet::Stored => stored(),
            LabelSet::Metric if self.meta.label_kind != "physics" => stored(),
            LabelSet::Metric => Ok(self.derived_metric.get_or_init(|| {
                self.section(&self.entries)
                    .chunks_exact(ENTRY_RECORD_LEN)
                    .map(|b| {
                        let q = EntryMeta::decode(b).quality;
                        if (0.0..=10.0).contains(&q) { 1.0 } else { 0.0 }
                    })
                    .collect()
            })),
            LabelSet::Physics => self.physics_labels()?.ok_or_else(|| DbError::Corrupt {
                path: self.path.clone(),
                what: format!(
                    "no physics labels (label kind {:?}): build it with --labels physics or both",
                    self.meta.label_kind
                ),
            }),
        }
    }

    /// The grids with the labels of `set`, viewed in place for the matcher.
    pub fn view_for(&self, set: LabelSet) -> Result<DatabaseView<'_>, DbError> {
        let labels = self.labels(set)?;
        let levels = self
            .levels
            .iter()
            .map(|s| {
                bytemuck::try_cast_slice::<u8, u64>(self.section(s)).map_err(|e| DbError::Corrupt {
                    path: self.path.clone(),
                    what: format!("grid level: {e}"),
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        let core = |source| DbError::Core {
            path: self.path.clone(),
            source,
        };
        let view =
            DatabaseView::with_encoding(self.meta.spec.clone(), self.encoding, levels, labels)
                .map_err(core)?;
        match &self.index {
            Some(index) => view.with_index(index).map_err(core),
            None => Ok(view),
        }
    }

    /// The grids and their stored labels, viewed in place for the matcher.
    pub fn view(&self) -> Result<DatabaseView<'_>, DbError> {
        self.view_for(LabelSet::Stored)
    }

    /// The rules that cost more than a pass over the file, on top of those `open` checked:
    /// every entry's coarser grid levels are the downsampling of its finest grid (the
    /// matcher's pruning is exact only then). Returns the number of entries checked.
    pub fn verify_grids(&self) -> Result<usize, DbError> {
        let view = self.view()?;
        view.check_levels()
            .map_err(|e| self.corrupt(e.to_string()))?;
        Ok(view.len())
    }
}

fn map_file(file: &std::fs::File) -> std::io::Result<Bytes> {
    // SAFETY: the map is read-only, and graspmatch never writes a database in place (it
    // writes a new file and renames it over the old one, whose inode stays intact), so the
    // bytes cannot change under us unless another program writes or truncates the file: a
    // truncation is a SIGBUS on the next read of a lost page, which the CLI reports as an
    // error line (see `Storage::Map`).
    Ok(Bytes::Mapped(unsafe { Mmap::map(file) }?))
}

/// Reads the whole file (of `len` bytes when opened) into `u64` words.
fn read_file(file: &mut std::fs::File, len: u64) -> std::io::Result<Bytes> {
    let len = usize::try_from(len).map_err(|_| std::io::Error::other("too large to read"))?;
    // Refused with an error, not an abort, when the memory is not there; in huge pages
    // where the kernel gives them, since matching reads entries at random.
    let mut words = crate::memory::zeroed_words(len.div_ceil(8)).ok_or_else(|| {
        std::io::Error::other(format!(
            "not enough memory to read its {len} bytes (open it memory-mapped: Storage::Map)"
        ))
    })?;
    let buf: &mut [u8] = &mut bytemuck::cast_slice_mut(&mut words)[..len];
    // A file that shrank since its length was read is short here (the header check reports
    // it truncated); one that grew is read up to the length it had.
    let mut got = 0;
    while got < len {
        match file.read(&mut buf[got..]) {
            Ok(0) => break,
            Ok(n) => got += n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(Bytes::Owned(words, got))
}

/// Sections never overlap and no kind is listed twice (a table pointing two sections at the
/// same bytes would let one checksum vouch for two meanings).
fn check_layout(sections: &[Section]) -> Result<(), String> {
    let mut by_offset: Vec<&Section> = sections.iter().collect();
    by_offset.sort_by_key(|s| (s.offset, s.len));
    for pair in by_offset.windows(2) {
        if pair[0].offset.saturating_add(pair[0].len) > pair[1].offset {
            return Err(format!(
                "sections {} and {} overlap",
                section_name(pair[0].kind),
                section_name(pair[1].kind)
            ));
        }
    }
    let mut kinds: Vec<u32> = sections.iter().map(|s| s.kind).collect();
    kinds.sort_unstable();
    if let Some(k) = kinds.windows(2).find(|w| w[0] == w[1]) {
        return Err(format!("section {} is listed twice", section_name(k[0])));
    }
    Ok(())
}

fn section_name(k: u32) -> String {
    match k {
        kind::META => "metadata".into(),
        kind::LABELS => "labels".into(),
        kind::ENTRIES => "entries".into(),
        kind::PHYSICS => "physics labels".into(),
        k if k >= kind::PERFECT0 => format!("grid level {} (occupied bits)", k - kind::PERFECT0),
        k if k >= kind::LEVEL0 => format!("grid level {}", k - kind::LEVEL0),
        k => format!("kind {k}"),
    }
}
