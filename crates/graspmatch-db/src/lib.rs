//! # graspmatch-db
//!
//! The feature-database file of graspmatch: the pyramids of labelled grasps that queries
//! are matched against, with everything needed to trust and interpret them.
//!
//! The file is self-describing (magic, format version, a JSON metadata section with the
//! grid spec, gripper, parameters, source meshes and counts), every section carries a CRC-32,
//! and the grid levels are stored level-major, 64-byte aligned, so that an opened file is
//! memory-mapped and handed to the matcher as `&[u64]` slices without copying. The layout is
//! specified in `docs/database-format.md`.
//!
//! ## Example
//!
//! ```
//! use graspmatch_core::{GridDatabase, GridSpec, Gripper, Pyramid, TriGrid};
//! use graspmatch_db::{Database, DbMetadata, EntryMeta, SourceMesh};
//!
//! let spec = GridSpec::zhang2011();
//! let mut grids = GridDatabase::new(spec.clone());
//! grids.push(&Pyramid::from_finest(&spec, TriGrid::empty(40))?, 0.0)?;
//! let mut meta = DbMetadata::new(spec, Gripper::pr2());
//! meta.sources.push(SourceMesh::synthetic("empty grid"));
//! let path = std::env::temp_dir().join(format!("doc-{}.gmdb", std::process::id()));
//! graspmatch_db::write(&path, &grids, &[EntryMeta::default()], &meta)?;
//! let db = Database::open(&path)?;
//! assert_eq!(db.len(), 1);
//! assert_eq!(db.view()?.label(0), 0.0);
//! # std::fs::remove_file(&path).ok();
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod error;
mod format;
pub mod index;
pub mod memory;
mod merge;
mod meta;
mod reader;
mod sigbus;
mod writer;

pub use error::DbError;
pub use format::{FORMAT_VERSION, MAGIC};
pub use merge::{copy_with_build, merge};
pub use meta::{DbMetadata, EntryMeta, SourceMesh};
pub use reader::{Database, LabelSet, READ_LIMIT_BYTES, Storage};
pub use sigbus::exit_on_sigbus;
pub use writer::{write, write_with_physics};
