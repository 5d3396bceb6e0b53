//! Perfect-information grids: a mesh's inside and surface occupied, everything else empty,
//! in a grasp's gripper frame.
//!
//! Inside/outside is decided per grid column, not per cell: every triangle is rasterised
//! into the columns of the grid along one axis, each crossing adding +1 (entering: the
//! outward normal faces against the column direction) or −1 (leaving); a cell is inside
//! where the winding number at its centre is positive. Crossings outside the cube still
//! count, so objects that extend past the grid are filled correctly.
//!
//! Scanned meshes are not always watertight (some YCB files have non-manifold edges, and a
//! hole would flip a whole column). The column test is therefore run along all three grid
//! axes and a cell is occupied when at least two of the three agree: a defect corrupts the
//! columns through it along one axis, not the other two. Column centres are offset by a
//! tiny fixed amount so that a column never passes exactly through a shared edge or vertex
//! (which would count one crossing twice or not at all).

use glam::Vec3;
use graspmatch_core::{Cell, GridSpec, TriGrid};
use parry3d::math::Pose;

use crate::mesh::Mesh;

/// Offset of column centres, as a fraction of a cell (irrational-looking so that it does
/// not line up with anything a mesh or a test builds).
const COLUMN_JITTER: f32 = 1.234_567e-4;

/// What occupies space besides the object: an optional support plane `z <= plane_z` of the
/// frame the mesh and the grasp are expressed in.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Surroundings {
    /// Height of the support plane (the table top) in the mesh's frame, metres; `None` for
    /// a free-floating object.
    pub plane_z: Option<f32>,
}

/// The perfect-information grid of `mesh` at the finest level of `spec`, for the gripper
/// at `world_from_gripper` (both in the mesh's frame).
pub fn perfect_grid(
    mesh: &Mesh,
    world_from_gripper: &Pose,
    spec: &GridSpec,
    around: Surroundings,
) -> TriGrid {
    let n = spec.finest();
    let inside = inside_votes(mesh, world_from_gripper, spec);
    let mut grid = TriGrid::unknown(n);
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                let idx = i + n * (j + n * k);
                let mut occ = inside[idx] >= 2;
                if !occ && let Some(z) = around.plane_z {
                    let c = spec.cell_centre(0, [i, j, k]);
                    occ = world_from_gripper.transform_point(Vec3::from(c)).z <= z;
                }
                grid.set_linear(idx, if occ { Cell::Occupied } else { Cell::Empty });
            }
        }
    }
    grid
}

/// For every finest cell, on how many of the three axes its column test says "inside".
pub fn inside_votes(mesh: &Mesh, world_from_gripper: &Pose, spec: &GridSpec) -> Vec<u8> {
    let n = spec.finest();
    let side = spec.side_m();
    let cell = side / n as f32;
    let half = 0.5 * side;
    let local: Vec<Vec3> = mesh
        .vertices
        .iter()
        .map(|&v| world_from_gripper.inverse_transform_point(v))
        .collect();
    let mut votes = vec![0u8; n * n * n];
    let mut crossings: Vec<Vec<(f32, i8)>> = vec![Vec::new(); n * n];
    for axis in 0..3 {
        let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
        crossings.iter_mut().for_each(Vec::clear);
        for t in &mesh.triangles {
            let p = t.map(|i| local[i as usize]);
            let (umin, umax) = min_max([p[0][u], p[1][u], p[2][u]]);
            let (vmin, vmax) = min_max([p[0][v], p[1][v], p[2][v]]);
            if umax < -half || umin > half || vmax < -half || vmin > half {
                continue;
            }
            let normal = (p[1] - p[0]).cross(p[2] - p[0]);
            if normal[axis] == 0.0 {
                continue; // parallel to the columns: crossed by none
            }
            let sign: i8 = if normal[axis] < 0.0 { 1 } else { -1 };
            let range = |lo: f32, hi: f32| {
                let a = ((lo + half) / cell - 0.5 - COLUMN_JITTER).ceil().max(0.0) as usize;
                let b = ((hi + half) / cell - 0.5 - COLUMN_JITTER).floor();
                (
                    a,
                    if b < 0.0 {
                        None
                    } else {
                        Some((b as usize).min(n - 1))
                    },
                )
            };
            let (iu0, Some(iu1)) = range(umin, umax) else {
                continue;
            };
            let (iv0, Some(iv1)) = range(vmin, vmax) else {
                continue;
            };
            for iv in iv0..=iv1 {
                let cv = -half + (iv as f32 + 0.5 + COLUMN_JITTER) * cell;
                for iu in iu0..=iu1 {
                    let cu = -half + (iu as f32 + 0.5 + COLUMN_JITTER) * cell;
                    if let Some(a) = crossing(&p, u, v, axis, cu, cv) {
                        crossings[iu + n * iv].push((a, sign));
                    }
                }
            }
        }
        for iv in 0..n {
            for iu in 0..n {
                let col = &mut crossings[iu + n * iv];
                if col.is_empty() {
                    continue;
                }
                col.sort_by(|x, y| x.0.total_cmp(&y.0));
                let mut winding = 0i32;
                let mut next = 0;
                for ia in 0..n {
                    let centre = -half + (ia as f32 + 0.5) * cell;
                    while next < col.len() && col[next].0 < centre {
                        winding += col[next].1 as i32;
                        next += 1;
                    }
                    if winding > 0 {
                        let mut ijk = [0usize; 3];
                        ijk[axis] = ia;
                        ijk[u] = iu;
                        ijk[v] = iv;
                        votes[ijk[0] + n * (ijk[1] + n * ijk[2])] += 1;
                    }
                }
            }
        }
    }
    votes
}

fn min_max(x: [f32; 3]) -> (f32, f32) {
    (x[0].min(x[1]).min(x[2]), x[0].max(x[1]).max(x[2]))
}

/// Where the column through `(cu, cv)` along `axis` crosses triangle `p`, if it does.
fn crossing(p: &[Vec3; 3], u: usize, v: usize, axis: usize, cu: f32, cv: f32) -> Option<f32> {
    let e = |a: Vec3, b: Vec3| (b[u] - a[u]) * (cv - a[v]) - (b[v] - a[v]) * (cu - a[u]);
    let w0 = e(p[1], p[2]);
    let w1 = e(p[2], p[0]);
    let w2 = e(p[0], p[1]);
    let inside = (w0 >= 0.0 && w1 >= 0.0 && w2 >= 0.0) || (w0 <= 0.0 && w1 <= 0.0 && w2 <= 0.0);
    let sum = w0 + w1 + w2;
    if !inside || sum == 0.0 {
        return None;
    }
    Some((w0 * p[0][axis] + w1 * p[1][axis] + w2 * p[2][axis]) / sum)
}
