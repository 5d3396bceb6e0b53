//! From registered views to a tri-state grid around each grasp.
//!
//! Semantics, for every view: a cell is **occupied** when a return (a point) falls in it;
//! **empty** when the sensor's line of sight reached past it, i.e. it lies between the
//! sensor and a return, at least `margin` (one finest cell by default) before that return,
//! so that depth noise does not carve into surfaces; **unknown** otherwise: behind
//! surfaces, outside the field of view, or along pixels with no return (a missing return
//! is not evidence of free space). Views are fused: occupied in any view wins; else empty
//! in any view; else unknown.
//!
//! Two implementations:
//! - [`Observations::extract_reference`] traces every return's ray through the grid cell by
//!   cell ([`crate::raycast::traverse`]): exact, and slow for many grasps.
//! - [`Observations::extract`] looks at it from the cells' side, as TSDF integration does:
//!   each cell centre is projected into the view's range image (the depth image itself, or,
//!   for a point cloud, a spherical range image built once from the cloud around its sensor
//!   origin) and compared with the range there. Occupied cells come from the returns near
//!   the grasp, found through a spatial index built once per view. Building the
//!   observations costs one pass over the data; each grasp then costs one pass over its
//!   cells, independent of the image size.

use std::collections::HashMap;

use glam::{Mat3, Vec3};
use graspmatch_core::{Cell, GridSpec, TriGrid};
use graspmatch_geometry::Pose;

use crate::camera::DepthImage;
use crate::error::SensorError;
use crate::project::DepthTest;
use crate::raycast::traverse;

/// One registered view of the scene.
#[derive(Debug, Clone)]
pub enum View {
    /// A depth image and the pose of the camera's optical frame in the world.
    Depth {
        /// The image.
        image: DepthImage,
        /// `world_from_camera`.
        world_from_camera: Pose,
    },
    /// A point cloud in the world frame and the sensor's origin in the world.
    Cloud {
        /// The returns, world frame, metres.
        points: Vec<Vec3>,
        /// Where the rays start, world frame.
        origin: Vec3,
    },
}

/// Angular resolution of the spherical range image of a point cloud, radians (0.1°:
/// about a VGA depth camera's pixel).
pub const CLOUD_ANGULAR_RESOLUTION_RAD: f32 = 0.1 * std::f32::consts::PI / 180.0;
/// Size of the buckets of the spatial index of returns, metres.
const BUCKET_M: f32 = 0.02;

#[derive(Debug, Clone)]
enum Projector {
    Pinhole {
        image: DepthImage,
        camera_from_world: Pose,
    },
    Spherical {
        /// Rows: the range image's forward, left and up axes in the world.
        basis: Mat3,
        az0: f32,
        el0: f32,
        width: usize,
        height: usize,
        range_m: Vec<f32>,
    },
}

/// A fast hash for bucket keys (three small integers): SipHash's protection against
/// adversarial keys is not needed here, its cost is.
#[derive(Debug, Clone, Copy, Default)]
struct KeyHasher(u64);

impl std::hash::Hasher for KeyHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0.rotate_left(5) ^ b as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15);
        }
    }
    fn write_u64(&mut self, i: u64) {
        // Multiply to mix every input bit into the high bits, then fold them down: the
        // table indexes by the low bits.
        let h = (i ^ (i >> 29)).wrapping_mul(0x9E37_79B9_7F4A_7C15);
        self.0 = h ^ (h >> 32);
    }
}

type Buckets = HashMap<u64, Vec<u32>, std::hash::BuildHasherDefault<KeyHasher>>;

#[derive(Debug, Clone)]
struct Prepared {
    projector: Projector,
    origin: Vec3,
    points: Vec<Vec3>,
    buckets: Buckets,
}

/// Views prepared for extracting many grasp grids.
#[derive(Debug, Clone)]
pub struct Observations {
    views: Vec<Prepared>,
    margin_cells: f32,
}

/// The bucket of `p`, its three integer coordinates packed in a `u64` (21 bits each:
/// ±20 km at 2 cm buckets).
fn bucket_of(p: Vec3) -> u64 {
    let [x, y, z] = bucket_coords(p);
    key(x, y, z)
}

fn key(x: i32, y: i32, z: i32) -> u64 {
    let m = (1u64 << 21) - 1;
    ((x as u64 & m) << 42) | ((y as u64 & m) << 21) | (z as u64 & m)
}

fn bucket_coords(p: Vec3) -> [i32; 3] {
    let b = (p / BUCKET_M).floor();
    [b.x as i32, b.y as i32, b.z as i32]
}

impl Observations {
    /// Prepares `views`; fails when there is no view or a view has no return at all.
    pub fn new(views: Vec<View>) -> Result<Self, SensorError> {
        if views.is_empty() {
            return Err(SensorError::Invalid("no sensor view given".into()));
        }
        let prepared = views
            .into_iter()
            .map(prepare)
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Self {
            views: prepared,
            margin_cells: 1.0,
        })
    }

    /// Sets the carving margin before each return, in finest cells (default 1).
    pub fn with_margin_cells(mut self, cells: f32) -> Self {
        self.margin_cells = cells.max(0.0);
        self
    }

    /// Number of views.
    pub fn view_count(&self) -> usize {
        self.views.len()
    }

    /// Total number of returns over all views.
    pub fn point_count(&self) -> usize {
        self.views.iter().map(|v| v.points.len()).sum()
    }

    /// Each view's sensor origin, world frame.
    pub fn origins(&self) -> impl Iterator<Item = Vec3> + '_ {
        self.views.iter().map(|v| v.origin)
    }

    /// All returns, world frame (every view's, in order).
    pub fn points(&self) -> impl Iterator<Item = Vec3> + '_ {
        self.views.iter().flat_map(|v| v.points.iter().copied())
    }

    /// Whether some view's line of sight passed world point `p` at least `margin_m` before
    /// its return there: `p` was seen to be free (the single-point form of the empty cells
    /// of [`extract`](Self::extract)).
    pub fn seen_free(&self, p: Vec3, margin_m: f32) -> bool {
        self.views.iter().any(|v| match &v.projector {
            Projector::Pinhole {
                image,
                camera_from_world,
            } => {
                let c = camera_from_world.transform_point(p);
                let intr = image.intrinsics;
                if c.z.is_nan() || c.z <= 0.0 {
                    return false;
                }
                let u = intr.fx * c.x / c.z + intr.cx;
                let w = intr.fy * c.y / c.z + intr.cy;
                if !(u >= 0.0 && w >= 0.0 && u < intr.width as f32 && w < intr.height as f32) {
                    return false;
                }
                let at = w as usize * intr.width as usize + u as usize;
                let d = image.depth_m.get(at).copied().unwrap_or(0.0);
                d > 0.0 && c.z < d - margin_m
            }
            Projector::Spherical {
                basis,
                az0,
                el0,
                width,
                height,
                range_m,
            } => {
                let q = *basis * (p - v.origin);
                let r = spherical_range(q, (*az0, *el0), (*width, *height), range_m);
                r > 0.0 && q.length() < r - margin_m
            }
        })
    }

    /// The finest grid of `spec` around the gripper at `world_from_gripper` (fast path).
    pub fn extract(&self, world_from_gripper: &Pose, spec: &GridSpec) -> TriGrid {
        let n = spec.finest();
        let cell = spec.cell_size_m(0);
        let margin = self.margin_cells * cell;
        let mut fused: Option<TriGrid> = None;
        for v in &self.views {
            let mut words = vec![0u64; 2 * graspmatch_core::words_for(n)];
            let half = words.len() / 2;
            free_cells(v, world_from_gripper, spec, margin, &mut words[half..]);
            occupied_cells(v, world_from_gripper, spec, &mut words);
            let g = TriGrid::from_words(n, words).unwrap_or_else(|_| TriGrid::unknown(n));
            match &mut fused {
                None => fused = Some(g),
                Some(f) => {
                    let _ = f.fuse(&g);
                }
            }
        }
        fused.unwrap_or_else(|| TriGrid::unknown(n))
    }

    /// The same grid by tracing every return's ray cell by cell (the reference).
    pub fn extract_reference(&self, world_from_gripper: &Pose, spec: &GridSpec) -> TriGrid {
        let n = spec.finest();
        let cell = spec.cell_size_m(0);
        let lo = Vec3::splat(-0.5 * spec.side_m());
        let margin = self.margin_cells * cell;
        let mut fused: Option<TriGrid> = None;
        for v in &self.views {
            let mut free = vec![false; n * n * n];
            let mut occ = vec![false; n * n * n];
            let o = world_from_gripper.inverse_transform_point(v.origin);
            for &p in &v.points {
                let p = world_from_gripper.inverse_transform_point(p);
                let d = p - o;
                let len = d.length();
                if len <= margin {
                    continue;
                }
                let end = o + d * ((len - margin) / len);
                traverse(o, end, lo, cell, n, |i, j, k| {
                    free[i + n * (j + n * k)] = true
                });
                if let Some([i, j, k]) = spec.cell_of_point(0, p.to_array()) {
                    occ[i + n * (j + n * k)] = true;
                }
            }
            let g = TriGrid::from_fn(n, |i, j, k| {
                let idx = i + n * (j + n * k);
                if occ[idx] {
                    Cell::Occupied
                } else if free[idx] {
                    Cell::Empty
                } else {
                    Cell::Unknown
                }
            });
            match &mut fused {
                None => fused = Some(g),
                Some(f) => {
                    let _ = f.fuse(&g);
                }
            }
        }
        fused.unwrap_or_else(|| TriGrid::unknown(n))
    }
}

fn prepare(view: View) -> Result<Prepared, SensorError> {
    let (projector, origin, points) = match view {
        View::Depth {
            image,
            world_from_camera,
        } => {
            image.intrinsics.validate()?;
            let i = image.intrinsics;
            if image.depth_m.len() != (i.width * i.height) as usize {
                return Err(SensorError::Invalid(format!(
                    "depth image has {} pixels, the intrinsics say {} × {}",
                    image.depth_m.len(),
                    i.width,
                    i.height
                )));
            }
            use rayon::prelude::*;
            let points: Vec<Vec3> = (0..i.height)
                .into_par_iter()
                .flat_map_iter(|v| {
                    let image = &image;
                    (0..i.width).filter_map(move |u| {
                        image
                            .point(u, v)
                            .map(|p| world_from_camera.transform_point(p))
                    })
                })
                .collect();
            let origin = world_from_camera.translation;
            (
                Projector::Pinhole {
                    image,
                    camera_from_world: world_from_camera.inverse(),
                },
                origin,
                points,
            )
        }
        View::Cloud { points, origin } => {
            let points: Vec<Vec3> = points
                .into_iter()
                .filter(|p| p.is_finite() && (*p - origin).length() > 1e-4)
                .collect();
            if !origin.is_finite() {
                return Err(SensorError::Invalid(
                    "the sensor origin is not finite".into(),
                ));
            }
            (spherical(&points, origin), origin, points)
        }
    };
    if points.is_empty() {
        return Err(SensorError::Invalid("a view has no valid return".into()));
    }
    // Depth images find a grasp's returns through the image itself; clouds need an index.
    let mut buckets: Buckets = HashMap::with_hasher(Default::default());
    if matches!(projector, Projector::Spherical { .. }) {
        for (i, &p) in points.iter().enumerate() {
            buckets.entry(bucket_of(p)).or_default().push(i as u32);
        }
    }
    Ok(Prepared {
        projector,
        origin,
        points,
        buckets,
    })
}

/// The spherical range image of a cloud around its origin: the shortest return per
/// direction bin.
fn spherical(points: &[Vec3], origin: Vec3) -> Projector {
    let mean = points
        .iter()
        .map(|&p| (p - origin).normalize_or_zero())
        .sum::<Vec3>()
        .normalize_or(Vec3::X);
    let up0 = if mean.cross(Vec3::Z).length_squared() < 1e-6 {
        Vec3::Y
    } else {
        Vec3::Z
    };
    let left = up0.cross(mean).normalize();
    let up = mean.cross(left);
    let basis = Mat3::from_cols(mean, left, up).transpose();
    let angles: Vec<(f32, f32, f32)> = points
        .iter()
        .map(|&p| {
            let v = basis * (p - origin);
            (v.y.atan2(v.x), v.z.atan2(v.x.hypot(v.y)), v.length())
        })
        .collect();
    let res = CLOUD_ANGULAR_RESOLUTION_RAD;
    let (mut az0, mut az1, mut el0, mut el1) = (
        f32::INFINITY,
        f32::NEG_INFINITY,
        f32::INFINITY,
        f32::NEG_INFINITY,
    );
    for &(a, e, _) in &angles {
        az0 = az0.min(a);
        az1 = az1.max(a);
        el0 = el0.min(e);
        el1 = el1.max(e);
    }
    let width = (((az1 - az0) / res).floor() as usize + 1).min(1 << 14);
    let height = (((el1 - el0) / res).floor() as usize + 1).min(1 << 14);
    let mut range_m = vec![0.0f32; width * height];
    for &(a, e, r) in &angles {
        let u = (((a - az0) / res) as usize).min(width - 1);
        let v = (((e - el0) / res) as usize).min(height - 1);
        let slot = &mut range_m[v * width + u];
        if *slot == 0.0 || r < *slot {
            *slot = r;
        }
    }
    Projector::Spherical {
        basis,
        az0,
        el0,
        width,
        height,
        range_m,
    }
}

/// Sets the bits (in `empty`, one per cell in linear order) of the cells this view saw
/// through.
fn free_cells(
    v: &Prepared,
    world_from_gripper: &Pose,
    spec: &GridSpec,
    margin: f32,
    empty: &mut [u64],
) {
    let n = spec.finest();
    let cell = spec.cell_size_m(0);
    let half = 0.5 * spec.side_m();
    let axes = Mat3::from_quat(world_from_gripper.rotation);
    // Cell centres in the world: base + i dx + j dy + k dz.
    let base_w = world_from_gripper.transform_point(Vec3::splat(-half + 0.5 * cell));
    let (dx, dy, dz) = (axes.x_axis * cell, axes.y_axis * cell, axes.z_axis * cell);
    match &v.projector {
        Projector::Pinhole {
            image,
            camera_from_world,
        } => {
            // Homogeneous pixel coordinates (fx x + cx z, fy y + cy z, z) are linear in the
            // cell index, so each step along a row is three additions.
            let r = Mat3::from_quat(camera_from_world.rotation);
            let intr = image.intrinsics;
            let k_mat = Mat3::from_cols(
                Vec3::new(intr.fx, 0.0, 0.0),
                Vec3::new(0.0, intr.fy, 0.0),
                Vec3::new(intr.cx, intr.cy, 1.0),
            );
            let base = k_mat * camera_from_world.transform_point(base_w);
            let (cx, cy, cz) = (k_mat * (r * dx), k_mat * (r * dy), k_mat * (r * dz));
            let test = DepthTest {
                depth: &image.depth_m,
                width: intr.width,
                height: intr.height,
                margin_m: margin,
            };
            test.free_bits(n, base, [cx, cy, cz], empty);
        }
        Projector::Spherical {
            basis,
            az0,
            el0,
            width,
            height,
            range_m,
        } => {
            let base = *basis * (base_w - v.origin);
            let (cx, cy, cz) = (*basis * dx, *basis * dy, *basis * dz);
            let mut idx = 0;
            for k in 0..n {
                for j in 0..n {
                    let mut p = base + cy * j as f32 + cz * k as f32;
                    for _ in 0..n {
                        let r = spherical_range(p, (*az0, *el0), (*width, *height), range_m);
                        if r > 0.0 && p.length() < r - margin {
                            empty[idx / 64] |= 1 << (idx % 64);
                        }
                        p += cx;
                        idx += 1;
                    }
                }
            }
        }
    }
}

/// The range a spherical range image holds towards `q` (the range image's frame, relative to
/// its origin), metres; 0 outside the image or where it has no return. `start` is its first
/// pixel's (azimuth, elevation), radians; `size` its (width, height), pixels.
#[inline]
fn spherical_range(q: Vec3, start: (f32, f32), size: (usize, usize), range_m: &[f32]) -> f32 {
    let res = CLOUD_ANGULAR_RESOLUTION_RAD;
    let a = (q.y.atan2(q.x) - start.0) / res;
    let e = (q.z.atan2(q.x.hypot(q.y)) - start.1) / res;
    if a >= 0.0 && e >= 0.0 && (a as usize) < size.0 && (e as usize) < size.1 {
        range_m
            .get(e as usize * size.0 + a as usize)
            .copied()
            .unwrap_or(0.0)
    } else {
        0.0
    }
}

/// Marks the cells holding a return of this view occupied (and not empty) in `words`
/// (`[occupied | empty]`, one bit per cell).
fn occupied_cells(v: &Prepared, world_from_gripper: &Pose, spec: &GridSpec, words: &mut [u64]) {
    if let Projector::Pinhole {
        image,
        camera_from_world,
    } = &v.projector
    {
        occupied_from_image(image, camera_from_world, world_from_gripper, spec, words);
        return;
    }
    let n = spec.finest();
    let wn = words.len() / 2;
    // Grid coordinates of a world point: (R^T (p - t) + L/2) n / L, as one affine map.
    let to_cells =
        Mat3::from_quat(world_from_gripper.rotation).transpose() * (n as f32 / spec.side_m());
    let offset = Vec3::splat(0.5 * n as f32) - to_cells * world_from_gripper.translation;
    let reach = 0.5 * spec.side_m() * 3f32.sqrt();
    let c = world_from_gripper.translation;
    let lo = bucket_coords(c - Vec3::splat(reach));
    let hi = bucket_coords(c + Vec3::splat(reach));
    for bx in lo[0]..=hi[0] {
        for by in lo[1]..=hi[1] {
            for bz in lo[2]..=hi[2] {
                let Some(ids) = v.buckets.get(&key(bx, by, bz)) else {
                    continue;
                };
                for &i in ids {
                    let q = to_cells * v.points[i as usize] + offset;
                    if q.min_element() >= 0.0 && q.max_element() < n as f32 {
                        let idx = q.x as usize + n * (q.y as usize + n * q.z as usize);
                        words[idx / 64] |= 1 << (idx % 64);
                        words[wn + idx / 64] &= !(1 << (idx % 64));
                    }
                }
            }
        }
    }
}

/// [`occupied_cells`] for a depth image: the pixels inside the projection of the grid's
/// cube, back-projected and binned.
fn occupied_from_image(
    image: &DepthImage,
    camera_from_world: &Pose,
    world_from_gripper: &Pose,
    spec: &GridSpec,
    words: &mut [u64],
) {
    let n = spec.finest();
    let wn = words.len() / 2;
    let intr = image.intrinsics;
    let half = 0.5 * spec.side_m();
    let camera_from_gripper = *camera_from_world * *world_from_gripper;
    // The pixel rectangle holding the cube (the whole image if a corner is behind).
    let (mut u0, mut u1, mut v0, mut v1) = (
        f32::INFINITY,
        f32::NEG_INFINITY,
        f32::INFINITY,
        f32::NEG_INFINITY,
    );
    let mut behind = false;
    for i in 0..8 {
        let c = Vec3::new(
            if i & 1 == 0 { -half } else { half },
            if i & 2 == 0 { -half } else { half },
            if i & 4 == 0 { -half } else { half },
        );
        let p = camera_from_gripper.transform_point(c);
        if p.z <= 1e-6 {
            behind = true;
            break;
        }
        let (u, v) = (intr.fx * p.x / p.z + intr.cx, intr.fy * p.y / p.z + intr.cy);
        u0 = u0.min(u);
        u1 = u1.max(u);
        v0 = v0.min(v);
        v1 = v1.max(v);
    }
    let (w, h) = (intr.width as f32, intr.height as f32);
    if behind {
        (u0, u1, v0, v1) = (0.0, w - 1.0, 0.0, h - 1.0);
    }
    if u1 < 0.0 || v1 < 0.0 || u0 >= w || v0 >= h {
        return;
    }
    let (ua, ub) = (u0.max(0.0) as u32, (u1.min(w - 1.0)) as u32);
    let (va, vb) = (v0.max(0.0) as u32, (v1.min(h - 1.0)) as u32);
    // Camera frame to cell coordinates.
    let gripper_from_camera = camera_from_gripper.inverse();
    let to_cells = Mat3::from_quat(gripper_from_camera.rotation) * (n as f32 / spec.side_m());
    let offset =
        Vec3::splat(0.5 * n as f32) + gripper_from_camera.translation * (n as f32 / spec.side_m());
    for v in va..=vb {
        for u in ua..=ub {
            let Some(p) = image.point(u, v) else { continue };
            let q = to_cells * p + offset;
            if q.min_element() >= 0.0 && q.max_element() < n as f32 {
                let idx = q.x as usize + n * (q.y as usize + n * q.z as usize);
                words[idx / 64] |= 1 << (idx % 64);
                words[wn + idx / 64] &= !(1 << (idx % 64));
            }
        }
    }
}
