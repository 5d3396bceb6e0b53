//! Exact voxel traversal (Amanatides & Woo) of a segment through a grid: the reference
//! free-space carving that the fast extraction is tested against.

use glam::Vec3;

/// Calls `visit(i, j, k)` for every cell of an `n`³ grid of cells of size `cell` whose
/// lower corner is at `lo` that the segment from `a` to `b` passes through, in order.
/// Cells outside the grid are skipped; the segment is clipped to the grid first.
pub fn traverse(
    a: Vec3,
    b: Vec3,
    lo: Vec3,
    cell: f32,
    n: usize,
    mut visit: impl FnMut(usize, usize, usize),
) {
    let size = cell * n as f32;
    let d = b - a;
    // Clip to the grid box (slab method).
    let (mut t0, mut t1) = (0.0f32, 1.0f32);
    for ax in 0..3 {
        let (o, dd) = (a[ax] - lo[ax], d[ax]);
        if dd.abs() < 1e-12 {
            if o < 0.0 || o > size {
                return;
            }
        } else {
            let (mut ta, mut tb) = (-o / dd, (size - o) / dd);
            if ta > tb {
                std::mem::swap(&mut ta, &mut tb);
            }
            t0 = t0.max(ta);
            t1 = t1.min(tb);
            if t0 > t1 {
                return;
            }
        }
    }
    let start = a + d * t0 - lo;
    let mut idx = [0i64; 3];
    let mut step = [0i64; 3];
    let mut t_max = [f32::INFINITY; 3];
    let mut t_delta = [f32::INFINITY; 3];
    for ax in 0..3 {
        idx[ax] = ((start[ax] / cell).floor() as i64).clamp(0, n as i64 - 1);
        if d[ax] > 0.0 {
            step[ax] = 1;
            t_max[ax] = t0 + (((idx[ax] + 1) as f32 * cell) - start[ax]) / d[ax];
            t_delta[ax] = cell / d[ax];
        } else if d[ax] < 0.0 {
            step[ax] = -1;
            t_max[ax] = t0 + ((idx[ax] as f32 * cell) - start[ax]) / d[ax];
            t_delta[ax] = -cell / d[ax];
        }
    }
    let mut guard = 0;
    loop {
        visit(idx[0] as usize, idx[1] as usize, idx[2] as usize);
        // The axis whose next boundary comes first.
        let ax = if t_max[0] < t_max[1] {
            if t_max[0] < t_max[2] { 0 } else { 2 }
        } else if t_max[1] < t_max[2] {
            1
        } else {
            2
        };
        if t_max[ax] > t1 {
            break;
        }
        idx[ax] += step[ax];
        if idx[ax] < 0 || idx[ax] >= n as i64 {
            break;
        }
        t_max[ax] += t_delta[ax];
        guard += 1;
        if guard > 3 * n + 3 {
            break;
        }
    }
}
