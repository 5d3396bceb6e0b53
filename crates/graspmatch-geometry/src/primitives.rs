//! Closed meshes of simple solids, outward-wound, for tests, demos and synthetic objects.

use std::path::Path;

use glam::Vec3;

use crate::error::GeometryError;
use crate::mesh::Mesh;

impl Mesh {
    /// A box of half extents `half` centred on the origin (12 triangles).
    pub fn cuboid(half: Vec3) -> Mesh {
        let v: Vec<Vec3> = (0..8)
            .map(|i| {
                Vec3::new(
                    if i & 1 == 0 { -half.x } else { half.x },
                    if i & 2 == 0 { -half.y } else { half.y },
                    if i & 4 == 0 { -half.z } else { half.z },
                )
            })
            .collect();
        let quads = [
            [0, 2, 3, 1], // -z
            [4, 5, 7, 6], // +z
            [0, 1, 5, 4], // -y
            [2, 6, 7, 3], // +y
            [0, 4, 6, 2], // -x
            [1, 3, 7, 5], // +x
        ];
        let mut t = Vec::new();
        for q in quads {
            t.push([q[0], q[1], q[2]]);
            t.push([q[0], q[2], q[3]]);
        }
        Mesh {
            vertices: v,
            triangles: t,
        }
    }

    /// A cylinder of `radius` and `height` along `z`, centred on the origin, with
    /// `segments` sides.
    pub fn cylinder(radius: f32, height: f32, segments: usize) -> Mesh {
        let s = segments.max(3);
        let h = 0.5 * height;
        let mut v = vec![Vec3::new(0.0, 0.0, -h), Vec3::new(0.0, 0.0, h)];
        for i in 0..s {
            let a = std::f32::consts::TAU * i as f32 / s as f32;
            let (x, y) = (radius * a.cos(), radius * a.sin());
            v.push(Vec3::new(x, y, -h));
            v.push(Vec3::new(x, y, h));
        }
        let mut t = Vec::new();
        for i in 0..s {
            let (b0, t0) = (2 + 2 * i as u32, 3 + 2 * i as u32);
            let j = (i + 1) % s;
            let (b1, t1) = (2 + 2 * j as u32, 3 + 2 * j as u32);
            t.push([0, b1, b0]);
            t.push([1, t0, t1]);
            t.push([b0, b1, t1]);
            t.push([b0, t1, t0]);
        }
        Mesh {
            vertices: v,
            triangles: t,
        }
    }

    /// A sphere of `radius` centred on the origin (a subdivided icosahedron, `levels`
    /// subdivisions).
    pub fn sphere(radius: f32, levels: usize) -> Mesh {
        let p = (1.0 + 5.0f32.sqrt()) / 2.0;
        let mut v: Vec<Vec3> = [
            [-1.0, p, 0.0],
            [1.0, p, 0.0],
            [-1.0, -p, 0.0],
            [1.0, -p, 0.0],
            [0.0, -1.0, p],
            [0.0, 1.0, p],
            [0.0, -1.0, -p],
            [0.0, 1.0, -p],
            [p, 0.0, -1.0],
            [p, 0.0, 1.0],
            [-p, 0.0, -1.0],
            [-p, 0.0, 1.0],
        ]
        .iter()
        .map(|a| Vec3::from(*a).normalize())
        .collect();
        let mut t: Vec<[u32; 3]> = vec![
            [0, 11, 5],
            [0, 5, 1],
            [0, 1, 7],
            [0, 7, 10],
            [0, 10, 11],
            [1, 5, 9],
            [5, 11, 4],
            [11, 10, 2],
            [10, 7, 6],
            [7, 1, 8],
            [3, 9, 4],
            [3, 4, 2],
            [3, 2, 6],
            [3, 6, 8],
            [3, 8, 9],
            [4, 9, 5],
            [2, 4, 11],
            [6, 2, 10],
            [8, 6, 7],
            [9, 8, 1],
        ];
        for _ in 0..levels {
            let mut cache = std::collections::HashMap::new();
            let mut mid = |a: u32, b: u32, v: &mut Vec<Vec3>| -> u32 {
                *cache.entry((a.min(b), a.max(b))).or_insert_with(|| {
                    v.push(((v[a as usize] + v[b as usize]) * 0.5).normalize());
                    (v.len() - 1) as u32
                })
            };
            let mut next = Vec::with_capacity(t.len() * 4);
            for [a, b, c] in t {
                let ab = mid(a, b, &mut v);
                let bc = mid(b, c, &mut v);
                let ca = mid(c, a, &mut v);
                next.extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
            }
            t = next;
        }
        Mesh {
            vertices: v.into_iter().map(|x| x * radius).collect(),
            triangles: t,
        }
    }

    /// The mesh with every vertex moved by `offset`.
    pub fn translated(&self, offset: Vec3) -> Mesh {
        self.transformed(|v| v + offset)
    }

    /// Writes the mesh as binary STL, whole or not at all (a temporary file and a rename).
    pub fn write_stl(&self, path: &Path) -> Result<(), GeometryError> {
        let tris: Vec<stl_io::Triangle> = (0..self.triangles.len())
            .map(|t| {
                let [a, b, c] = self.corners(t);
                let n = (b - a).cross(c - a).normalize_or_zero();
                stl_io::Triangle {
                    normal: stl_io::Normal::new(n.to_array()),
                    vertices: [a, b, c].map(|p| stl_io::Vertex::new(p.to_array())),
                }
            })
            .collect();
        let io = |source| GeometryError::Io {
            path: path.to_path_buf(),
            source,
        };
        let mut bytes = Vec::with_capacity(84 + 50 * tris.len());
        stl_io::write_stl(&mut bytes, tris.iter()).map_err(io)?;
        crate::atomic::write_atomic(path, &bytes).map_err(io)
    }
}
