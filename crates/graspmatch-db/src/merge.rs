//! Merging databases built in pieces.

use std::path::Path;

use graspmatch_core::GridDatabase;

use crate::error::DbError;
use crate::meta::{DbMetadata, EntryMeta};
use crate::reader::Database;
use crate::writer::write_with_physics;

/// Writes to `out` the concatenation of `inputs`, in order. They must share the grid spec,
/// the gripper and the label kind (physics labels are carried when every input has them);
/// source meshes listed by several inputs with the same digest are listed once, and
/// entries point at the merged list; the build records are kept as a list.
///
/// When the inputs are the shards `1/N` to `N/N` of one build, in order (`build-db --shard`:
/// build records equal but for their `shard` field), the result is the file the whole
/// build writes, byte for byte: the build record without `shard`, every source kept.
pub fn merge(inputs: &[Database], out: &Path) -> Result<(), DbError> {
    let Some(first) = inputs.first() else {
        return Err(DbError::Corrupt {
            path: out.to_path_buf(),
            what: "nothing to merge".into(),
        });
    };
    let base = first.metadata();
    let whole_build = shards_of_one_build(inputs);
    let mut meta = DbMetadata {
        sources: Vec::new(),
        build: whole_build
            .clone()
            .unwrap_or(serde_json::Value::Array(Vec::new())),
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
                Some(i) if whole_build.is_none() => i as u32,
                _ => {
                    meta.sources.push(s.clone());
                    (meta.sources.len() - 1) as u32
                }
            })
            .collect();
        if let serde_json::Value::Array(a) = &mut meta.build
            && whole_build.is_none()
        {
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

/// The build record of the whole build when `inputs` are its shards 1 to N in order, each
/// record equal to the others once its `shard` field is removed.
fn shards_of_one_build(inputs: &[Database]) -> Option<serde_json::Value> {
    let mut whole = None;
    for (i, db) in inputs.iter().enumerate() {
        let build = &db.metadata().build;
        let shard = build.get("shard")?;
        let index = shard.get("index")?.as_u64()?;
        let count = shard.get("count")?.as_u64()?;
        if index != i as u64 + 1 || count != inputs.len() as u64 {
            return None;
        }
        let mut rest = build.clone();
        rest.as_object_mut()?.remove("shard");
        match &whole {
            None => whole = Some(rest),
            Some(w) if *w == rest => {}
            Some(_) => return None,
        }
    }
    whole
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
