//! Synthetic grasp grids of solid shapes, for benchmarks and tests before (or without)
//! meshes: boxes, cylinders and spheres at random poses around the grasp centre, optionally
//! with a support plane, rasterised at the finest level.
//!
//! The grids are shaped like real ones (solid, contiguous, surfaces crossing the gripper),
//! so pruning behaves as it would on real data; uniform noise would not. A synthetic label
//! ([`SyntheticLabeler::label`]) makes the grids carry a learnable signal: a grasp is good when
//! the closing region holds a fair amount of material and the fingers and palm are clear.

use rand::{Rng, RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::cell::Cell;
use crate::grid::TriGrid;
use crate::gripper::Gripper;
use crate::pyramid::Pyramid;
use crate::spec::GridSpec;

/// The kind and size of a solid, metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SolidKind {
    /// A box of the given half extents.
    Box {
        /// Half extents along the solid's axes.
        half: [f32; 3],
    },
    /// A cylinder along the solid's `z` axis.
    Cylinder {
        /// Radius.
        radius: f32,
        /// Half length.
        half_length: f32,
    },
    /// A sphere.
    Sphere {
        /// Radius.
        radius: f32,
    },
}

/// A solid placed in the gripper frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Solid {
    /// Shape and size.
    pub kind: SolidKind,
    /// Centre, gripper frame, metres.
    pub centre: [f32; 3],
    /// Rows are the solid's axes expressed in the gripper frame (a rotation matrix).
    pub axes: [[f32; 3]; 3],
}

impl Solid {
    /// True when point `p` (gripper frame) is inside the solid.
    pub fn contains(&self, p: [f32; 3]) -> bool {
        let d = [
            p[0] - self.centre[0],
            p[1] - self.centre[1],
            p[2] - self.centre[2],
        ];
        let l = self.axes.map(|a| a[0] * d[0] + a[1] * d[1] + a[2] * d[2]);
        match self.kind {
            SolidKind::Box { half } => (0..3).all(|i| l[i].abs() <= half[i]),
            SolidKind::Cylinder {
                radius,
                half_length,
            } => l[2].abs() <= half_length && l[0] * l[0] + l[1] * l[1] <= radius * radius,
            SolidKind::Sphere { radius } => {
                l[0] * l[0] + l[1] * l[1] + l[2] * l[2] <= radius * radius
            }
        }
    }
}

/// A half-space `normal · p <= offset` (the table below an object), gripper frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HalfSpace {
    /// Outward unit normal (pointing away from the material).
    pub normal: [f32; 3],
    /// Offset, metres.
    pub offset: f32,
}

/// A few solids and maybe a plane around one grasp.
#[derive(Debug, Clone, PartialEq)]
pub struct SyntheticScene {
    /// The solids.
    pub solids: Vec<Solid>,
    /// The support plane, if any.
    pub plane: Option<HalfSpace>,
}

impl SyntheticScene {
    /// A random scene drawn from `rng`, shaped like a grasp: the part of an object that
    /// lies between the fingers (a slab, a cylinder or a ball, tilted a little, offset along
    /// the approach and closing axes), sometimes a table behind it and sometimes clutter.
    pub fn random(rng: &mut impl Rng) -> Self {
        let mut solids = vec![grasped_solid(rng)];
        if rng.random_bool(0.2) {
            solids.push(random_solid(rng));
        }
        let plane = rng.random_bool(0.4).then(|| {
            // A table beyond the object along the approach axis (the gripper comes from
            // above), tilted up to ~30 degrees.
            let t = random_unit(rng);
            let n = normalise([1.0, 0.5 * t[1], 0.5 * t[2]]);
            HalfSpace {
                normal: [-n[0], -n[1], -n[2]],
                offset: -rng.random_range(0.015..0.06),
            }
        });
        Self { solids, plane }
    }

    /// True when `p` is inside a solid or below the plane.
    pub fn contains(&self, p: [f32; 3]) -> bool {
        self.solids.iter().any(|s| s.contains(p))
            || self.plane.is_some_and(|h| {
                h.normal[0] * p[0] + h.normal[1] * p[1] + h.normal[2] * p[2] <= h.offset
            })
    }

    /// The perfect-information grid at the finest level of `spec`: inside occupied, the
    /// rest empty.
    pub fn perfect_grid(&self, spec: &GridSpec) -> TriGrid {
        TriGrid::from_fn(spec.finest(), |i, j, k| {
            if self.contains(spec.cell_centre(0, [i, j, k])) {
                Cell::Occupied
            } else {
                Cell::Empty
            }
        })
    }
}

/// The synthetic label rule, on a perfect grid's finest level: good (1) when no occupied
/// cell lies in the fingers or the palm (the open gripper is free) and 10 % to 90 % of the
/// closing region is occupied (there is something to hold, and air to close through).
#[derive(Debug, Clone)]
pub struct SyntheticLabeler {
    closing: Vec<u64>,
    body: Vec<u64>,
    closing_cells: u32,
}

impl SyntheticLabeler {
    /// The rule for `gripper` on the finest level of `spec`.
    pub fn new(spec: &GridSpec, gripper: &Gripper) -> Self {
        let boxes = gripper.boxes();
        let n = spec.finest();
        let mut closing = vec![0u64; crate::grid::words_for(n)];
        let mut body = closing.clone();
        for k in 0..n {
            for j in 0..n {
                for i in 0..n {
                    let p = spec.cell_centre(0, [i, j, k]);
                    let idx = i + n * (j + n * k);
                    if boxes.closing_region.contains(p) {
                        closing[idx / 64] |= 1 << (idx % 64);
                    } else if boxes.contains(p) {
                        body[idx / 64] |= 1 << (idx % 64);
                    }
                }
            }
        }
        let closing_cells = closing.iter().map(|w| w.count_ones()).sum();
        Self {
            closing,
            body,
            closing_cells,
        }
    }

    /// 1 for a good grasp, 0 for a bad one.
    pub fn label(&self, grid: &TriGrid) -> f32 {
        let occ = grid.occupied_words();
        let hit = |m: &[u64]| -> u32 { occ.iter().zip(m).map(|(a, b)| (a & b).count_ones()).sum() };
        let fill = hit(&self.closing) as f32 / self.closing_cells.max(1) as f32;
        if hit(&self.body) == 0 && (0.1..=0.9).contains(&fill) {
            1.0
        } else {
            0.0
        }
    }
}

/// Hides the inside of solids: occupied cells whose six neighbours are all occupied become
/// unknown (what scans from all around would see, the paper's "ideal" grids).
pub fn hide_interior(grid: &TriGrid) -> TriGrid {
    let n = grid.n();
    let occ = |i: isize, j: isize, k: isize| {
        let inside = |v: isize| v >= 0 && v < n as isize;
        // Outside the cube counts as occupied so that solids cut by the cube keep unknown
        // interiors where they leave it.
        !(inside(i) && inside(j) && inside(k))
            || grid.get(i as usize, j as usize, k as usize) == Cell::Occupied
    };
    TriGrid::from_fn(n, |i, j, k| {
        let c = grid.get(i, j, k);
        let (a, b, d) = (i as isize, j as isize, k as isize);
        if c == Cell::Occupied
            && occ(a - 1, b, d)
            && occ(a + 1, b, d)
            && occ(a, b - 1, d)
            && occ(a, b + 1, d)
            && occ(a, b, d - 1)
            && occ(a, b, d + 1)
        {
            Cell::Unknown
        } else {
            c
        }
    })
}

/// What a sensor looking along grid axis `axis` (0, 1, 2) in direction `sign` (+1 or -1)
/// would see: along each column, cells before the first occupied cell are empty, that cell
/// is occupied, everything behind it unknown.
pub fn single_view(grid: &TriGrid, axis: usize, positive: bool) -> TriGrid {
    let n = grid.n();
    let mut out = TriGrid::unknown(n);
    for u in 0..n {
        for v in 0..n {
            for t in 0..n {
                let s = if positive { t } else { n - 1 - t };
                let ijk = match axis {
                    0 => [s, u, v],
                    1 => [u, s, v],
                    _ => [u, v, s],
                };
                let c = grid.get(ijk[0], ijk[1], ijk[2]);
                if c == Cell::Occupied {
                    out.set(ijk[0], ijk[1], ijk[2], Cell::Occupied);
                    break;
                }
                out.set(ijk[0], ijk[1], ijk[2], c);
                if c == Cell::Unknown {
                    break;
                }
            }
        }
    }
    out
}

/// `count` random labelled perfect-information pyramids, reproducible from `seed`; grid
/// `i` is drawn from its own stream, so any prefix of a larger set is the same.
pub fn database_pyramids(
    spec: &GridSpec,
    gripper: &Gripper,
    count: usize,
    seed: u64,
) -> Vec<(Pyramid, f32)> {
    use rayon::prelude::*;
    let labeler = SyntheticLabeler::new(spec, gripper);
    (0..count)
        .into_par_iter()
        .map(|i| {
            let mut rng =
                ChaCha8Rng::seed_from_u64(seed ^ (i as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15));
            let grid = SyntheticScene::random(&mut rng).perfect_grid(spec);
            let label = labeler.label(&grid);
            let pyramid = Pyramid::from_finest(spec, grid)
                .unwrap_or_else(|_| unreachable!("the finest grid is built from the spec"));
            (pyramid, label)
        })
        .collect()
}

/// `count` query pyramids of new synthetic grids (drawn from `seed`): a third perfect, a
/// third with hidden interiors (the paper's "ideal" grids), a third single views along an
/// axis, as a sensor would give.
pub fn query_pyramids(spec: &GridSpec, gripper: &Gripper, count: usize, seed: u64) -> Vec<Pyramid> {
    use rayon::prelude::*;
    database_pyramids(spec, gripper, count, seed)
        .into_par_iter()
        .enumerate()
        .map(|(i, (p, _))| {
            let g = match i % 3 {
                0 => p.finest().clone(),
                1 => hide_interior(p.finest()),
                _ => single_view(p.finest(), (i / 3) % 3, i % 2 == 0),
            };
            Pyramid::from_finest(spec, g)
                .unwrap_or_else(|_| unreachable!("the finest grid is built from the spec"))
        })
        .collect()
}

fn normalise(v: [f32; 3]) -> [f32; 3] {
    let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt().max(1e-9);
    v.map(|x| x / n)
}

/// A rotation by up to `max_rad` about a random axis, as rows of a matrix.
fn small_rotation(rng: &mut impl Rng, max_rad: f32) -> [[f32; 3]; 3] {
    let a = random_unit(rng);
    let t = rng.random_range(-max_rad..max_rad);
    let (s, c) = t.sin_cos();
    let k = 1.0 - c;
    [
        [
            c + a[0] * a[0] * k,
            a[0] * a[1] * k - a[2] * s,
            a[0] * a[2] * k + a[1] * s,
        ],
        [
            a[1] * a[0] * k + a[2] * s,
            c + a[1] * a[1] * k,
            a[1] * a[2] * k - a[0] * s,
        ],
        [
            a[2] * a[0] * k - a[1] * s,
            a[2] * a[1] * k + a[0] * s,
            c + a[2] * a[2] * k,
        ],
    ]
}

/// The object part a grasp closes on.
fn grasped_solid(rng: &mut impl Rng) -> Solid {
    let tilt = small_rotation(rng, 0.45);
    // Where the object's palm-side surface sits along the approach axis.
    let front = rng.random_range(-0.035..0.03);
    let off_y = rng.random_range(-0.02..0.02);
    let off_z = rng.random_range(-0.02..0.02);
    match rng.random_range(0..3) {
        0 => {
            let width = rng.random_range(0.008..0.11);
            let half = [0.06, 0.5 * width, rng.random_range(0.005..0.08)];
            Solid {
                kind: SolidKind::Box { half },
                centre: [front + half[0], off_y, off_z],
                axes: tilt,
            }
        }
        1 => {
            let radius = rng.random_range(0.006..0.055);
            // Axis along z (a standing can seen from the side) or along x (from above).
            let axes = if rng.random_bool(0.6) {
                tilt
            } else {
                [tilt[2], tilt[1], tilt[0]]
            };
            Solid {
                kind: SolidKind::Cylinder {
                    radius,
                    half_length: rng.random_range(0.02..0.1),
                },
                centre: [front + radius, off_y, off_z],
                axes,
            }
        }
        _ => {
            let radius = rng.random_range(0.01..0.05);
            Solid {
                kind: SolidKind::Sphere { radius },
                centre: [front + radius, off_y, off_z],
                axes: tilt,
            }
        }
    }
}

fn random_unit(rng: &mut impl Rng) -> [f32; 3] {
    loop {
        let v: [f32; 3] = [
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        ];
        let n2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
        if n2 > 1e-4 && n2 <= 1.0 {
            let n = n2.sqrt();
            return v.map(|x| x / n);
        }
    }
}

fn random_rotation(rng: &mut impl Rng) -> [[f32; 3]; 3] {
    let a = random_unit(rng);
    let mut b = random_unit(rng);
    let d = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    b = [b[0] - d * a[0], b[1] - d * a[1], b[2] - d * a[2]];
    let nb = (b[0] * b[0] + b[1] * b[1] + b[2] * b[2]).sqrt();
    if nb < 1e-3 {
        return [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    }
    b = b.map(|x| x / nb);
    let c = [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ];
    [a, b, c]
}

fn random_solid(rng: &mut impl Rng) -> Solid {
    let kind = match rng.random_range(0..3) {
        0 => SolidKind::Box {
            half: [
                rng.random_range(0.005..0.06),
                rng.random_range(0.005..0.06),
                rng.random_range(0.005..0.06),
            ],
        },
        1 => SolidKind::Cylinder {
            radius: rng.random_range(0.008..0.05),
            half_length: rng.random_range(0.01..0.08),
        },
        _ => SolidKind::Sphere {
            radius: rng.random_range(0.01..0.05),
        },
    };
    Solid {
        kind,
        centre: [
            rng.random_range(-0.03..0.03),
            rng.random_range(-0.03..0.03),
            rng.random_range(-0.03..0.03),
        ],
        axes: random_rotation(rng),
    }
}
