//! The meshes a run takes: benchmark objects checked against a database's sources, and the
//! database's own meshes found among files.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use graspmatch_db::{Database, SourceMesh};
use graspmatch_geometry::Mesh;
use graspmatch_pipeline::build::{collect_meshes, mesh_digest};

use crate::experiments::ExperimentError;
use crate::generalisation::TestObject;

/// Which meshes a benchmark run takes: new to the database, or training objects it holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Held {
    /// Test objects: refused if the database was built from them.
    MustBeNew,
    /// Training objects: refused unless the database was built from them; their own
    /// grasps are left out of matching.
    MustBeHeld,
}

/// The meshes of `paths` (files, or folders of mesh files) as benchmark objects, scaled by
/// `scale` to metres: checked by digest against `db`'s sources (`held` says which way; no
/// check without a database), with their family (from the generated file name, else `ycb`)
/// and density (from the folder's `objects.json`, if any).
pub fn test_objects(
    db: Option<&Database>,
    paths: &[PathBuf],
    held: Held,
    scale: f32,
) -> Result<Vec<TestObject>, ExperimentError> {
    let sources: &[SourceMesh] = db.map_or(&[], |d| &d.metadata().sources);
    let db_path = db.map_or_else(String::new, |d| d.path().display().to_string());
    let mut objects = Vec::new();
    let mut manifests: HashMap<PathBuf, _> = HashMap::new();
    for f in collect_meshes(paths)? {
        let folder = f.parent().map(Path::to_path_buf).unwrap_or_default();
        if !manifests.contains_key(&folder) {
            let m = graspmatch_geometry::generate::read_manifest(&folder)?;
            manifests.insert(folder.clone(), m);
        }
        let bytes = std::fs::read(&f).map_err(ExperimentError::io(&f))?;
        let digest = mesh_digest(&bytes);
        let index = sources.iter().position(|s| s.digest == digest);
        match (held, index, db.is_some()) {
            (Held::MustBeNew, Some(_), _) => {
                return Err(ExperimentError::Other(format!(
                    "{}: the database {db_path} was built from this mesh: a test object must be new to it",
                    f.display(),
                )));
            }
            (Held::MustBeHeld, None, true) => {
                return Err(ExperimentError::Other(format!(
                    "{}: not a mesh the database {db_path} was built from (digest differs)",
                    f.display(),
                )));
            }
            _ => {}
        }
        let name = f
            .file_name()
            .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
        let family = graspmatch_geometry::generate::Family::from_file_name(&name)
            .map_or("ycb".to_string(), |fam| fam.name().to_string());
        let density_kg_m3 = manifests
            .get(&folder)
            .and_then(|m| m.get(&name))
            .map(|e| e.density_kg_m3);
        objects.push(TestObject {
            name,
            family,
            mesh: Mesh::load(&f, scale)?,
            held_out: index,
            density_kg_m3,
        });
    }
    Ok(objects)
}

/// The meshes of `db`'s sources found among `paths` by file name (checked by digest), in
/// the database's order, scaled by `scale`; `None` for a source no file is named after
/// (its grasps cannot be scanned).
pub fn meshes_for(
    db: &Database,
    paths: &[PathBuf],
    scale: f32,
) -> Result<Vec<Option<Mesh>>, ExperimentError> {
    let files = collect_meshes(paths)?;
    let mut out = Vec::new();
    for s in &db.metadata().sources {
        let Some(f) = files
            .iter()
            .find(|f| f.file_name().is_some_and(|n| n.to_string_lossy() == s.name))
        else {
            out.push(None);
            continue;
        };
        let bytes = std::fs::read(f).map_err(ExperimentError::io(f))?;
        if mesh_digest(&bytes) != s.digest {
            return Err(ExperimentError::Other(format!(
                "{}: not the file the database was built from (digest differs)",
                f.display()
            )));
        }
        out.push(Some(Mesh::load(f, scale)?));
    }
    Ok(out)
}
