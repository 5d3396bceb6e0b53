//! Merging databases built in pieces.

use std::path::Path;

use graspmatch_core::GridDatabase;

use crate::error::DbError;
use crate::meta::{DbMetadata, EntryMeta};
use crate::reader::Database;
use crate::writer::write_with_physics;

/// Writes to `out` the concatenation of `inputs`, in order. They must share the grid spec,
/// the gripper and the label kind (physics labels are carried when every input has them); source meshes listed by several inputs with the same
/// digest are listed once, and entries point at the merged list.
pub fn merge(inputs: &[Database], out: &Path) -> Result<(), DbError> {
    let Some(first) = inputs.first() else {
        return Err(DbError::Corrupt {
            path: out.to_path_buf(),
            what: "nothing to merge".into(),
        });
    };
    let base = first.metadata();
    let mut meta = DbMetadata {
        sources: Vec::new(),
        build: serde_json::Value::Array(Vec::new()),
        ..base.clone()
    };
    let mut grids = GridDatabase::new(base.spec.clone());
    let mut entries: Vec<EntryMeta> = Vec::new();
    let mut physics: Vec<f32> = Vec::new();
    let with_physics = first.has_physics();
    for db in inputs {
        let m = db.metadata();
        let incompatible = |what: &str| DbError::Corrupt {
            path: db.path().to_path_buf(),
            what: format!(
                "cannot merge with {}: different {what}",
                first.path().display()
            ),
        };
        if m.spec != base.spec {
            return Err(incompatible("grid spec"));
        }
        if m.gripper != base.gripper {
            return Err(incompatible("gripper"));
        }
        if m.label_kind != base.label_kind || db.has_physics() != with_physics {
            return Err(incompatible("label kind"));
        }
        if let Some(p) = db.physics_labels()? {
            physics.extend_from_slice(p);
        }
        let remap: Vec<u32> = m
            .sources
            .iter()
            .map(|s| match meta.sources.iter().position(|t| t == s) {
                Some(i) => i as u32,
                None => {
                    meta.sources.push(s.clone());
                    (meta.sources.len() - 1) as u32
                }
            })
            .collect();
        if let serde_json::Value::Array(a) = &mut meta.build {
            a.push(m.build.clone());
        }
        let view = db.view()?;
        for e in 0..db.len() {
            let pyramid = view.pyramid(e).map_err(|source| DbError::Core {
                path: db.path().to_path_buf(),
                source,
            })?;
            grids
                .push(&pyramid, view.label(e))
                .map_err(|source| DbError::Core {
                    path: db.path().to_path_buf(),
                    source,
                })?;
            let mut rec = db.entry(e).unwrap_or_default();
            rec.object = remap
                .get(rec.object as usize)
                .copied()
                .unwrap_or(rec.object);
            entries.push(rec);
        }
    }
    write_with_physics(
        out,
        &grids,
        &entries,
        &meta,
        with_physics.then_some(&physics[..]),
    )
}

/// Writes a copy of `db` to `out` whose build record is `build` (every grid, entry and
/// physics label unchanged): how a calibration fitted after the build is stored in it.
pub fn copy_with_build(db: &Database, build: serde_json::Value, out: &Path) -> Result<(), DbError> {
    let meta = DbMetadata {
        build,
        ..db.metadata().clone()
    };
    let core = |source| DbError::Core {
        path: db.path().to_path_buf(),
        source,
    };
    let mut grids = GridDatabase::new(meta.spec.clone());
    let view = db.view()?;
    let mut entries = Vec::with_capacity(db.len());
    for e in 0..db.len() {
        grids
            .push(&view.pyramid(e).map_err(core)?, view.label(e))
            .map_err(core)?;
        entries.push(db.entry(e).unwrap_or_default());
    }
    let physics = db.physics_labels()?;
    write_with_physics(out, &grids, &entries, &meta, physics)
}
