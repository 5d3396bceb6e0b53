//! Closed triangle meshes of implicit surfaces by marching tetrahedra.
//!
//! Marching cubes has ambiguous faces that can leave holes or non-manifold edges;
//! splitting every cube into the six tetrahedra of its Kuhn triangulation (all sharing the
//! cube's main diagonal, so neighbouring cubes agree on every shared face) makes the
//! surface inside each tetrahedron face a unique segment. Every mesh edge then lies on
//! exactly two triangles: the result is watertight and 2-manifold by construction, as
//! long as the field is positive on the grid's boundary.

use std::collections::HashMap;

use glam::{UVec3, Vec3};

use crate::mesh::Mesh;

/// A regular grid of samples of a field: negative inside the solid, positive outside.
#[derive(Debug, Clone)]
pub struct FieldGrid {
    /// Position of sample `(0, 0, 0)`, metres.
    pub origin: Vec3,
    /// Spacing between samples, metres.
    pub cell_m: f32,
    /// Samples along each axis (at least 2 each).
    pub dims: UVec3,
    /// Field values, `x` fastest, then `y`, then `z`.
    pub values: Vec<f32>,
}

impl FieldGrid {
    /// Samples `field` on `dims` points from `origin` at `cell_m` spacing, in parallel over
    /// `z` slices.
    pub fn sample(
        origin: Vec3,
        cell_m: f32,
        dims: UVec3,
        field: &(impl Fn(Vec3) -> f32 + Sync),
    ) -> Self {
        use rayon::prelude::*;
        let (nx, ny) = (dims.x as usize, dims.y as usize);
        let values = (0..dims.z as usize)
            .into_par_iter()
            .flat_map_iter(|k| {
                (0..ny).flat_map(move |j| {
                    (0..nx).map(move |i| {
                        field(origin + cell_m * Vec3::new(i as f32, j as f32, k as f32))
                    })
                })
            })
            .collect();
        Self {
            origin,
            cell_m,
            dims,
            values,
        }
    }

    /// Whether any sample on the grid's outer faces is inside the solid (the surface would
    /// be cut open there).
    pub fn boundary_inside(&self) -> bool {
        let d = self.dims;
        (0..d.z).any(|k| {
            (0..d.y).any(|j| {
                (0..d.x).any(|i| {
                    let edge =
                        i == 0 || j == 0 || k == 0 || i + 1 == d.x || j + 1 == d.y || k + 1 == d.z;
                    edge && self.values[self.index(i, j, k) as usize] < 0.0
                })
            })
        })
    }

    fn index(&self, i: u32, j: u32, k: u32) -> u32 {
        i + self.dims.x * (j + self.dims.y * k)
    }

    fn position(&self, index: u32) -> Vec3 {
        let i = index % self.dims.x;
        let j = (index / self.dims.x) % self.dims.y;
        let k = index / (self.dims.x * self.dims.y);
        self.origin + self.cell_m * Vec3::new(i as f32, j as f32, k as f32)
    }
}

/// Cube corner `c` (bit 0: +x, bit 1: +y, bit 2: +z) of the cube at the origin.
const fn corner(c: u32) -> UVec3 {
    UVec3::new(c & 1, (c >> 1) & 1, (c >> 2) & 1)
}

/// The six tetrahedra of the Kuhn triangulation: each walks from corner 0 to corner 7 one
/// axis at a time, in one of the six axis orders.
const TETRAHEDRA: [[u32; 4]; 6] = [
    [0, 1, 3, 7],
    [0, 1, 5, 7],
    [0, 2, 3, 7],
    [0, 2, 6, 7],
    [0, 4, 5, 7],
    [0, 4, 6, 7],
];

/// The surface `field = 0` of `grid` as a closed mesh, triangles wound counter-clockwise
/// seen from outside (where the field is positive). Samples equal to 0 count as outside.
/// Vertices sit on grid edges at the linear-interpolation crossing, kept a hair away from
/// the samples so that no triangle is degenerate.
pub fn march(grid: &FieldGrid) -> Mesh {
    let mut vertices: Vec<Vec3> = Vec::new();
    let mut on_edge: HashMap<(u32, u32), u32> = HashMap::new();
    let mut triangles: Vec<[u32; 3]> = Vec::new();
    let d = grid.dims;
    let inside = |v: u32| grid.values[v as usize] < 0.0;
    let mut vertex = |a: u32, b: u32, vertices: &mut Vec<Vec3>| -> u32 {
        let key = (a.min(b), a.max(b));
        *on_edge.entry(key).or_insert_with(|| {
            let (fa, fb) = (grid.values[key.0 as usize], grid.values[key.1 as usize]);
            let t = (fa / (fa - fb)).clamp(0.01, 0.99);
            let p = grid.position(key.0).lerp(grid.position(key.1), t);
            vertices.push(p);
            (vertices.len() - 1) as u32
        })
    };
    for k in 0..d.z.saturating_sub(1) {
        for j in 0..d.y.saturating_sub(1) {
            for i in 0..d.x.saturating_sub(1) {
                let base = UVec3::new(i, j, k);
                let ids: [u32; 8] = std::array::from_fn(|c| {
                    let p = base + corner(c as u32);
                    grid.index(p.x, p.y, p.z)
                });
                let mask = ids.iter().fold(0u8, |m, &v| (m << 1) | inside(v) as u8);
                if mask == 0 || mask == 0xff {
                    continue;
                }
                for tet in TETRAHEDRA {
                    let v = tet.map(|c| ids[c as usize]);
                    let (ins, outs): (Vec<u32>, Vec<u32>) = v.iter().partition(|&&x| inside(x));
                    let poly: Vec<u32> = match ins.len() {
                        1 => outs
                            .iter()
                            .map(|&o| vertex(ins[0], o, &mut vertices))
                            .collect(),
                        3 => ins
                            .iter()
                            .map(|&n| vertex(n, outs[0], &mut vertices))
                            .collect(),
                        // A quadrilateral: consecutive corners share an inside or an outside end.
                        2 => vec![
                            vertex(ins[0], outs[0], &mut vertices),
                            vertex(ins[0], outs[1], &mut vertices),
                            vertex(ins[1], outs[1], &mut vertices),
                            vertex(ins[1], outs[0], &mut vertices),
                        ],
                        _ => continue,
                    };
                    // Outward: from the inside corners' centre towards the outside ones'.
                    let centre = |s: &[u32]| {
                        s.iter().map(|&x| grid.position(x)).sum::<Vec3>() / s.len() as f32
                    };
                    let outward = centre(&outs) - centre(&ins);
                    let mut push = |a: u32, b: u32, c: u32| {
                        let [pa, pb, pc] = [a, b, c].map(|x| vertices[x as usize]);
                        if (pb - pa).cross(pc - pa).dot(outward) >= 0.0 {
                            triangles.push([a, b, c]);
                        } else {
                            triangles.push([a, c, b]);
                        }
                    };
                    push(poly[0], poly[1], poly[2]);
                    if poly.len() == 4 {
                        push(poly[0], poly[2], poly[3]);
                    }
                }
            }
        }
    }
    Mesh {
        vertices,
        triangles,
    }
}

/// Moves each vertex of `mesh` onto `field = 0` by a few Newton steps along the field's
/// gradient (central differences of `eps_m`), each step at most `max_step_m` long so that
/// no vertex leaves its neighbourhood. The topology is unchanged: the mesh stays closed.
pub fn project(
    mesh: &mut Mesh,
    field: &(impl Fn(Vec3) -> f32 + Sync),
    eps_m: f32,
    max_step_m: f32,
) {
    use rayon::prelude::*;
    mesh.vertices.par_iter_mut().for_each(|p| {
        let start = *p;
        for _ in 0..3 {
            let f = field(*p);
            let g = Vec3::new(
                field(*p + Vec3::X * eps_m) - field(*p - Vec3::X * eps_m),
                field(*p + Vec3::Y * eps_m) - field(*p - Vec3::Y * eps_m),
                field(*p + Vec3::Z * eps_m) - field(*p - Vec3::Z * eps_m),
            ) / (2.0 * eps_m);
            let g2 = g.length_squared();
            if !g2.is_finite() || g2 <= 1e-12 || !f.is_finite() {
                break;
            }
            let step = (g * (f / g2)).clamp_length_max(max_step_m);
            *p -= step;
        }
        // Never further than one step from the marched position.
        *p = start + (*p - start).clamp_length_max(max_step_m);
    });
}

/// Each undirected edge of `mesh` with the number of triangles using it in each direction:
/// a closed, consistently wound mesh has every edge used once each way.
pub fn edge_uses(mesh: &Mesh) -> HashMap<(u32, u32), (u32, u32)> {
    let mut uses: HashMap<(u32, u32), (u32, u32)> = HashMap::new();
    for t in &mesh.triangles {
        for e in 0..3 {
            let (a, b) = (t[e], t[(e + 1) % 3]);
            let entry = uses.entry((a.min(b), a.max(b))).or_default();
            if a < b {
                entry.0 += 1;
            } else {
                entry.1 += 1;
            }
        }
    }
    uses
}

/// Whether every edge of `mesh` is used exactly once in each direction (closed,
/// 2-manifold along edges, consistently wound).
pub fn is_watertight(mesh: &Mesh) -> bool {
    !mesh.triangles.is_empty() && edge_uses(mesh).values().all(|&u| u == (1, 1))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn mesh_of(field: &(impl Fn(Vec3) -> f32 + Sync), half: f32, cell: f32) -> Mesh {
        let n = (2.0 * half / cell).ceil() as u32 + 5;
        let origin = Vec3::splat(-half - 2.0 * cell);
        march(&FieldGrid::sample(origin, cell, UVec3::splat(n), field))
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(24))]
        /// A marched box or ball, anywhere against the grid, is closed, wound outwards
        /// and encloses its exact volume to within the cell's error.
        #[test]
        fn marched_solids_are_closed_and_hold_their_volume(
            r in 0.01f32..0.05,
            c in prop::array::uniform3(-0.005f32..0.005),
            ball in any::<bool>(),
        ) {
            let centre = Vec3::from(c);
            let cell = 0.002;
            let (mesh, exact) = if ball {
                let f = |p: Vec3| (p - centre).length() - r;
                (mesh_of(&f, r + 0.006, cell), 4.0 / 3.0 * std::f32::consts::PI * r.powi(3))
            } else {
                let f = |p: Vec3| ((p - centre).abs() - Vec3::splat(r)).max_element();
                (mesh_of(&f, r + 0.006, cell), (2.0 * r).powi(3))
            };
            prop_assert!(is_watertight(&mesh));
            let v = mesh.mass_properties().volume_m3;
            // Linear interpolation cuts corners by at most about a cell's share of the
            // surface: |error| < area × cell / 2.
            let area = if ball { 4.0 * std::f32::consts::PI * r * r } else { 24.0 * r * r };
            prop_assert!((v - exact).abs() < 0.5 * area * cell, "{v} vs {exact}");
        }
    }

    #[test]
    fn projection_brings_vertices_onto_the_surface() {
        let r = 0.03;
        let f = |p: Vec3| p.length() - r;
        let mut m = mesh_of(&f, r + 0.005, 0.004);
        let before = m.vertices.iter().map(|v| f(*v).abs()).fold(0.0, f32::max);
        project(&mut m, &f, 0.0004, 0.002);
        let after = m.vertices.iter().map(|v| f(*v).abs()).fold(0.0, f32::max);
        assert!(after < 1e-5 && after < before, "{before} -> {after}");
        assert!(is_watertight(&m));
    }

    #[test]
    fn an_open_sheet_is_not_watertight() {
        let m = Mesh {
            vertices: vec![Vec3::ZERO, Vec3::X, Vec3::Y],
            triangles: vec![[0, 1, 2]],
        };
        assert!(!is_watertight(&m));
    }
}
