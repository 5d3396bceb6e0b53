//! The byte layout (see `docs/database-format.md`). All integers little-endian.

/// The first 8 bytes of every database file.
pub const MAGIC: [u8; 8] = *b"GMATCHDB";
/// The newest format version this build reads, and the one it writes for databases of
/// perfect-information grids (occupied bits only, [`kind::PERFECT0`]); a database with
/// unknown cells is still written as version [`TRI_FORMAT_VERSION`], byte for byte as before.
pub const FORMAT_VERSION: u32 = 2;
/// The version of files whose grids are `[occupied | empty]` ([`kind::LEVEL0`]).
pub const TRI_FORMAT_VERSION: u32 = 1;
/// Size of the fixed header, bytes.
pub const HEADER_LEN: usize = 64;
/// Size of one section-table record, bytes.
pub const SECTION_RECORD_LEN: usize = 32;
/// Alignment of every section's start, bytes (a cache line; also keeps `u64` views aligned).
pub const ALIGN: usize = 64;
/// Size of one entry-metadata record, bytes.
pub const ENTRY_RECORD_LEN: usize = 40;
/// Most sections a file may list (a sanity bound against garbage headers).
pub const MAX_SECTIONS: u32 = 1024;

/// Section kinds.
pub mod kind {
    /// JSON metadata.
    pub const META: u32 = 1;
    /// One `f32` label per entry.
    pub const LABELS: u32 = 2;
    /// One entry-metadata record per entry.
    pub const ENTRIES: u32 = 3;
    /// Optional: one `f32` physics success share per entry (readers that predate it skip it).
    pub const PHYSICS: u32 = 4;
    /// Grid level `j` (0 = finest) is kind `LEVEL0 + j`: `[occupied | empty]` words.
    pub const LEVEL0: u32 = 16;
    /// Grid level `j` of perfect-information grids (format version 2) is kind
    /// `PERFECT0 + j`: occupied words only, every other cell empty. Far above `LEVEL0 + j`
    /// for any level count a grid spec allows.
    pub const PERFECT0: u32 = 1 << 16;
}

/// One record of the section table.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Section {
    /// What the section holds ([`kind`]).
    pub kind: u32,
    /// CRC-32 (IEEE) of the section's bytes.
    pub crc: u32,
    /// Offset from the start of the file, bytes (a multiple of [`ALIGN`]).
    pub offset: u64,
    /// Length, bytes.
    pub len: u64,
}

impl Section {
    /// The record's bytes.
    pub fn encode(&self) -> [u8; SECTION_RECORD_LEN] {
        let mut b = [0u8; SECTION_RECORD_LEN];
        b[0..4].copy_from_slice(&self.kind.to_le_bytes());
        b[4..8].copy_from_slice(&self.crc.to_le_bytes());
        b[8..16].copy_from_slice(&self.offset.to_le_bytes());
        b[16..24].copy_from_slice(&self.len.to_le_bytes());
        b
    }

    /// A record from its bytes (`b` is exactly [`SECTION_RECORD_LEN`] long).
    pub fn decode(b: &[u8]) -> Self {
        Self {
            kind: u32_at(b, 0),
            crc: u32_at(b, 4),
            offset: u64_at(b, 8),
            len: u64_at(b, 16),
        }
    }
}

/// The fixed header.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Header {
    /// Format version.
    pub version: u32,
    /// Number of section records that follow the header.
    pub sections: u32,
    /// Total file length, bytes.
    pub file_len: u64,
    /// CRC-32 of the header (with this field zero) and the section table.
    pub crc: u32,
}

impl Header {
    /// The header's bytes.
    pub fn encode(&self) -> [u8; HEADER_LEN] {
        let mut b = [0u8; HEADER_LEN];
        b[0..8].copy_from_slice(&MAGIC);
        b[8..12].copy_from_slice(&self.version.to_le_bytes());
        b[12..16].copy_from_slice(&self.sections.to_le_bytes());
        b[16..24].copy_from_slice(&self.file_len.to_le_bytes());
        b[24..28].copy_from_slice(&self.crc.to_le_bytes());
        b
    }

    /// The header from its bytes (`b` is at least [`HEADER_LEN`] long; the magic is
    /// checked by the caller).
    pub fn decode(b: &[u8]) -> Self {
        Self {
            version: u32_at(b, 8),
            sections: u32_at(b, 12),
            file_len: u64_at(b, 16),
            crc: u32_at(b, 24),
        }
    }
}

/// CRC-32 of the header bytes (with the CRC field zeroed) followed by the section table.
pub fn header_crc(header: &[u8], table: &[u8]) -> u32 {
    let mut h = crc32fast::Hasher::new();
    let mut head = [0u8; HEADER_LEN];
    head.copy_from_slice(&header[..HEADER_LEN]);
    head[24..28].fill(0);
    h.update(&head);
    h.update(table);
    h.finalize()
}

/// Rounds `n` up to a multiple of [`ALIGN`].
pub fn align_up(n: usize) -> usize {
    n.div_ceil(ALIGN) * ALIGN
}

pub(crate) fn u32_at(b: &[u8], at: usize) -> u32 {
    let mut x = [0u8; 4];
    x.copy_from_slice(&b[at..at + 4]);
    u32::from_le_bytes(x)
}

pub(crate) fn u64_at(b: &[u8], at: usize) -> u64 {
    let mut x = [0u8; 8];
    x.copy_from_slice(&b[at..at + 8]);
    u64::from_le_bytes(x)
}

pub(crate) fn f32_at(b: &[u8], at: usize) -> f32 {
    f32::from_bits(u32_at(b, at))
}
