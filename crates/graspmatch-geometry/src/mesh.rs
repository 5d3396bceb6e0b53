//! Triangle meshes: loading (STL, OBJ, PLY), checks, mass properties, surface sampling.

use std::path::Path;

use glam::Vec3;
use parry3d::shape::TriMesh;
use rand::{Rng, RngExt};

use crate::error::GeometryError;

/// Largest vertex or triangle count accepted (a sanity bound against garbage files).
pub const MAX_ELEMENTS: usize = 20_000_000;

/// A triangle mesh in metres, triangles wound counter-clockwise seen from outside.
#[derive(Debug, Clone, PartialEq)]
pub struct Mesh {
    /// Vertex positions, metres.
    pub vertices: Vec<Vec3>,
    /// Vertex indices of each triangle.
    pub triangles: Vec<[u32; 3]>,
}

/// Mass properties of a closed mesh of uniform density.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MassProperties {
    /// Enclosed volume, cubic metres (positive for outward-facing triangles).
    pub volume_m3: f32,
    /// Centre of mass, metres.
    pub centre_of_mass: Vec3,
}

impl Mesh {
    /// A mesh from vertices and triangles, checked: at least one triangle, finite
    /// coordinates, indices in range. Degenerate (zero-area) triangles are dropped.
    pub fn new(vertices: Vec<Vec3>, triangles: Vec<[u32; 3]>) -> Result<Self, GeometryError> {
        if vertices.len() > MAX_ELEMENTS || triangles.len() > MAX_ELEMENTS {
            return Err(GeometryError::InvalidMesh(
                "more than 20 million vertices or triangles".into(),
            ));
        }
        if let Some(v) = vertices.iter().find(|v| !v.is_finite()) {
            return Err(GeometryError::InvalidMesh(format!("non-finite vertex {v}")));
        }
        let n = vertices.len() as u32;
        if let Some(t) = triangles.iter().find(|t| t.iter().any(|&i| i >= n)) {
            return Err(GeometryError::InvalidMesh(format!(
                "triangle {t:?} refers to a vertex past the {n} given"
            )));
        }
        let triangles: Vec<[u32; 3]> = triangles
            .into_iter()
            .filter(|t| {
                let [a, b, c] = t.map(|i| vertices[i as usize]);
                (b - a).cross(c - a).length_squared() > 0.0
            })
            .collect();
        if triangles.is_empty() {
            return Err(GeometryError::InvalidMesh(
                "no triangle with a non-zero area".into(),
            ));
        }
        Ok(Self {
            vertices,
            triangles,
        })
    }

    /// Loads an STL (binary or ASCII), OBJ or PLY mesh, chosen by extension, multiplying
    /// coordinates by `scale` (1 for metres, 0.001 for millimetres).
    pub fn load(path: &Path, scale: f32) -> Result<Self, GeometryError> {
        let bad = |what: String| GeometryError::BadMesh {
            path: path.to_path_buf(),
            what,
        };
        if !(scale.is_finite() && scale > 0.0) {
            return Err(bad(format!("scale must be positive, got {scale}")));
        }
        let ext = path
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase())
            .unwrap_or_default();
        let (vertices, triangles) = match ext.as_str() {
            "stl" => load_stl(path)?,
            "obj" => load_obj(path)?,
            "ply" => load_ply(path)?,
            _ => return Err(bad("not a mesh file this reads (.stl, .obj, .ply)".into())),
        };
        let vertices = vertices.into_iter().map(|v| v * scale).collect();
        Mesh::new(vertices, triangles).map_err(|e| {
            bad(e
                .to_string()
                .trim_start_matches("invalid mesh: ")
                .to_string())
        })
    }

    /// The three corners of triangle `t`.
    #[inline]
    pub fn corners(&self, t: usize) -> [Vec3; 3] {
        self.triangles[t].map(|i| self.vertices[i as usize])
    }

    /// Volume and centre of mass (signed tetrahedra from the origin). For a mesh that is
    /// not closed this is an approximation; a non-positive volume falls back to the
    /// vertex centroid and the absolute value.
    pub fn mass_properties(&self) -> MassProperties {
        let (mut vol, mut c) = (0.0f64, glam::DVec3::ZERO);
        for t in 0..self.triangles.len() {
            let [a, b, cc] = self.corners(t).map(|v| v.as_dvec3());
            let v = a.dot(b.cross(cc)) / 6.0;
            vol += v;
            c += v * (a + b + cc) / 4.0;
        }
        if vol > 1e-12 {
            MassProperties {
                volume_m3: vol as f32,
                centre_of_mass: (c / vol).as_vec3(),
            }
        } else {
            let centroid =
                self.vertices.iter().copied().sum::<Vec3>() / self.vertices.len().max(1) as f32;
            MassProperties {
                volume_m3: vol.abs() as f32,
                centre_of_mass: centroid,
            }
        }
    }

    /// Axis-aligned bounds `(min, max)`, metres.
    pub fn bounds(&self) -> (Vec3, Vec3) {
        let mut lo = Vec3::splat(f32::INFINITY);
        let mut hi = Vec3::splat(f32::NEG_INFINITY);
        for &v in &self.vertices {
            lo = lo.min(v);
            hi = hi.max(v);
        }
        (lo, hi)
    }

    /// The mesh with every vertex transformed by `f`.
    pub fn transformed(&self, f: impl Fn(Vec3) -> Vec3) -> Self {
        Self {
            vertices: self.vertices.iter().map(|&v| f(v)).collect(),
            triangles: self.triangles.clone(),
        }
    }

    /// A parry triangle mesh with its BVH, for ray casts and collision tests.
    pub fn to_trimesh(&self) -> Result<TriMesh, GeometryError> {
        TriMesh::new(self.vertices.clone(), self.triangles.clone())
            .map_err(|e| GeometryError::InvalidMesh(format!("cannot index the mesh: {e:?}")))
    }

    /// Cumulative triangle areas, for area-weighted sampling.
    pub fn area_table(&self) -> Vec<f32> {
        let mut acc = 0.0f32;
        (0..self.triangles.len())
            .map(|t| {
                let [a, b, c] = self.corners(t);
                acc += 0.5 * (b - a).cross(c - a).length();
                acc
            })
            .collect()
    }

    /// A point drawn uniformly on the surface (`table` from [`area_table`](Self::area_table)),
    /// with its triangle's outward unit normal.
    pub fn sample_surface(&self, table: &[f32], rng: &mut impl Rng) -> (Vec3, Vec3) {
        let total = table.last().copied().unwrap_or(0.0);
        let u: f32 = rng.random_range(0.0..total.max(f32::MIN_POSITIVE));
        let t = table
            .partition_point(|&a| a < u)
            .min(self.triangles.len() - 1);
        let [a, b, c] = self.corners(t);
        let (mut r1, mut r2): (f32, f32) = (rng.random(), rng.random());
        if r1 + r2 > 1.0 {
            r1 = 1.0 - r1;
            r2 = 1.0 - r2;
        }
        let p = a + r1 * (b - a) + r2 * (c - a);
        let n = (b - a).cross(c - a).normalize_or_zero();
        (p, n)
    }
}

fn load_stl(path: &Path) -> Result<(Vec<Vec3>, Vec<[u32; 3]>), GeometryError> {
    let io = |source| GeometryError::Io {
        path: path.to_path_buf(),
        source,
    };
    let mut f = std::io::BufReader::new(std::fs::File::open(path).map_err(io)?);
    let m = stl_io::read_stl(&mut f).map_err(|e| GeometryError::BadMesh {
        path: path.to_path_buf(),
        what: format!("not a readable STL file: {e}"),
    })?;
    let vertices = m.vertices.iter().map(|v| Vec3::from(v.0)).collect();
    let triangles = m
        .faces
        .iter()
        .map(|f| f.vertices.map(|i| u32::try_from(i).unwrap_or(u32::MAX)))
        .collect();
    Ok((vertices, triangles))
}

fn load_obj(path: &Path) -> Result<(Vec<Vec3>, Vec<[u32; 3]>), GeometryError> {
    let opts = tobj::LoadOptions {
        triangulate: true,
        single_index: true,
        ..Default::default()
    };
    let (models, _) = tobj::load_obj(path, &opts).map_err(|e| match e {
        tobj::LoadError::OpenFileFailed => GeometryError::Io {
            path: path.to_path_buf(),
            source: std::io::Error::new(std::io::ErrorKind::NotFound, "cannot open the file"),
        },
        e => GeometryError::BadMesh {
            path: path.to_path_buf(),
            what: format!("not a readable OBJ file: {e}"),
        },
    })?;
    let mut vertices = Vec::new();
    let mut triangles = Vec::new();
    for m in models {
        let base = vertices.len() as u32;
        vertices.extend(
            m.mesh
                .positions
                .chunks_exact(3)
                .map(|p| Vec3::new(p[0], p[1], p[2])),
        );
        triangles.extend(
            m.mesh
                .indices
                .chunks_exact(3)
                .map(|t| [base + t[0], base + t[1], base + t[2]]),
        );
    }
    Ok((vertices, triangles))
}

fn load_ply(path: &Path) -> Result<(Vec<Vec3>, Vec<[u32; 3]>), GeometryError> {
    use ply_rs_bw::parser::Parser;
    use ply_rs_bw::ply::{DefaultElement, Property};
    let bad = |what: String| GeometryError::BadMesh {
        path: path.to_path_buf(),
        what,
    };
    let mut f =
        std::io::BufReader::new(
            std::fs::File::open(path).map_err(|source| GeometryError::Io {
                path: path.to_path_buf(),
                source,
            })?,
        );
    let ply = Parser::<DefaultElement>::new()
        .read_ply(&mut f)
        .map_err(|e| bad(format!("not a readable PLY file: {e}")))?;
    let scalar = |p: Option<&Property>| ply_number(p?).map(|x| x as f32);
    let verts = ply
        .payload
        .get("vertex")
        .ok_or_else(|| bad("no vertex element".into()))?;
    let mut vertices = Vec::with_capacity(verts.len());
    for (i, v) in verts.iter().enumerate() {
        match (scalar(v.get("x")), scalar(v.get("y")), scalar(v.get("z"))) {
            (Some(x), Some(y), Some(z)) => vertices.push(Vec3::new(x, y, z)),
            _ => return Err(bad(format!("vertex {i} has no numeric x, y, z"))),
        }
    }
    let faces = ply
        .payload
        .get("face")
        .ok_or_else(|| bad("no face element: a point cloud, not a mesh".into()))?;
    let mut triangles = Vec::with_capacity(faces.len());
    for (i, f) in faces.iter().enumerate() {
        let idx: Vec<i64> = match f.get("vertex_indices").or_else(|| f.get("vertex_index")) {
            Some(Property::ListInt(l)) => l.iter().map(|&x| x as i64).collect(),
            Some(Property::ListUInt(l)) => l.iter().map(|&x| x as i64).collect(),
            Some(Property::ListShort(l)) => l.iter().map(|&x| x as i64).collect(),
            Some(Property::ListUShort(l)) => l.iter().map(|&x| x as i64).collect(),
            Some(Property::ListUChar(l)) => l.iter().map(|&x| x as i64).collect(),
            Some(Property::ListChar(l)) => l.iter().map(|&x| x as i64).collect(),
            _ => return Err(bad(format!("face {i} has no integer vertex_indices list"))),
        };
        if idx.len() < 3 || idx.iter().any(|&x| x < 0 || x >= vertices.len() as i64) {
            return Err(bad(format!("face {i} has bad vertex indices")));
        }
        // Fan triangulation of polygons.
        for k in 1..idx.len() - 1 {
            triangles.push([idx[0] as u32, idx[k] as u32, idx[k + 1] as u32]);
        }
    }
    Ok((vertices, triangles))
}

/// The number a scalar PLY property holds, as `f64` (`None` for lists).
pub fn ply_number(p: &ply_rs_bw::ply::Property) -> Option<f64> {
    use ply_rs_bw::ply::Property;
    Some(match p {
        Property::Float(x) => *x as f64,
        Property::Double(x) => *x,
        Property::Int(x) => *x as f64,
        Property::UInt(x) => *x as f64,
        Property::Short(x) => *x as f64,
        Property::UShort(x) => *x as f64,
        Property::Char(x) => *x as f64,
        Property::UChar(x) => *x as f64,
        _ => return None,
    })
}
