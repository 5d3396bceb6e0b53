//! Segmenting a tabletop: the support plane by RANSAC, the objects on it by Euclidean
//! clustering, and surface normals by local principal components.

use glam::{Mat3, Vec3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::index::PointIndex;

/// A plane `normal · p = offset`, `normal` a unit vector pointing to the side the sensor
/// is on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plane {
    /// Unit normal, towards the sensor.
    pub normal: Vec3,
    /// Offset, metres.
    pub offset: f32,
}

impl Plane {
    /// Signed distance of `p` (positive on the sensor's side), metres.
    pub fn distance(&self, p: Vec3) -> f32 {
        self.normal.dot(p) - self.offset
    }
}

/// The dominant plane of `points` by RANSAC (`iterations` tries, inliers within
/// `threshold_m`), refined by least squares on its inliers, oriented towards `sensor`.
/// `None` when fewer than 3 points or no plane holds 10 % of them.
pub fn fit_plane(
    points: &[Vec3],
    sensor: Vec3,
    threshold_m: f32,
    iterations: usize,
    seed: u64,
) -> Option<Plane> {
    if points.len() < 3 {
        return None;
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut best: Option<(usize, Plane)> = None;
    // Score on a subsample: planes are big.
    let step = (points.len() / 20_000).max(1);
    for _ in 0..iterations {
        let a = points[rng.random_range(0..points.len())];
        let b = points[rng.random_range(0..points.len())];
        let c = points[rng.random_range(0..points.len())];
        let n = (b - a).cross(c - a);
        if n.length_squared() < 1e-12 {
            continue;
        }
        let n = n.normalize();
        let plane = Plane {
            normal: n,
            offset: n.dot(a),
        };
        let count = points
            .iter()
            .step_by(step)
            .filter(|&&p| plane.distance(p).abs() < threshold_m)
            .count();
        if best.is_none_or(|(c, _)| count > c) {
            best = Some((count, plane));
        }
    }
    let (count, plane) = best?;
    if count * step * 10 < points.len() {
        return None;
    }
    // Least squares on the inliers: the normal is the smallest principal axis.
    let inliers: Vec<Vec3> = points
        .iter()
        .copied()
        .filter(|&p| plane.distance(p).abs() < threshold_m)
        .collect();
    let (centroid, axes, _) = pca(&inliers);
    let mut n = axes.z_axis;
    if n.dot(sensor - centroid) < 0.0 {
        n = -n;
    }
    Some(Plane {
        normal: n,
        offset: n.dot(centroid),
    })
}

/// Centroid, principal axes (columns, by decreasing variance) and variances of `pts`.
pub fn pca(pts: &[Vec3]) -> (Vec3, Mat3, Vec3) {
    let n = pts.len().max(1) as f32;
    let c = pts.iter().copied().sum::<Vec3>() / n;
    let mut cov = Mat3::ZERO;
    for &p in pts {
        let d = p - c;
        cov += Mat3::from_cols(d * d.x, d * d.y, d * d.z);
    }
    cov *= 1.0 / n;
    let eig = parry3d::math::SymmetricEigen3::new(cov);
    let mut idx = [0usize, 1, 2];
    let vals = eig.eigenvalues;
    idx.sort_by(|&a, &b| vals[b].total_cmp(&vals[a]));
    let cols = [
        eig.eigenvectors.col(idx[0]),
        eig.eigenvectors.col(idx[1]),
        eig.eigenvectors.col(idx[2]),
    ];
    (
        c,
        Mat3::from_cols(cols[0], cols[1], cols[2]),
        Vec3::new(vals[idx[0]], vals[idx[1]], vals[idx[2]]),
    )
}

/// Groups `points` (indices `candidates`) into clusters whose members are within `radius_m`
/// of another member; clusters smaller than `min_points` are dropped. Largest first.
pub fn clusters(
    points: &[Vec3],
    candidates: &[u32],
    radius_m: f32,
    min_points: usize,
) -> Vec<Vec<u32>> {
    let sub: Vec<Vec3> = candidates.iter().map(|&i| points[i as usize]).collect();
    let index = PointIndex::new(&sub, radius_m);
    let mut label = vec![u32::MAX; sub.len()];
    let mut out = Vec::new();
    for start in 0..sub.len() {
        if label[start] != u32::MAX {
            continue;
        }
        let id = out.len() as u32;
        let mut stack = vec![start as u32];
        label[start] = id;
        let mut members = Vec::new();
        while let Some(i) = stack.pop() {
            members.push(candidates[i as usize]);
            let p = sub[i as usize];
            index.near(p, radius_m, |j| {
                if label[j as usize] == u32::MAX
                    && sub[j as usize].distance_squared(p) <= radius_m * radius_m
                {
                    label[j as usize] = id;
                    stack.push(j);
                }
            });
        }
        out.push(members);
    }
    out.retain(|c| c.len() >= min_points);
    out.sort_by_key(|c| std::cmp::Reverse(c.len()));
    out
}

/// A surface normal (towards `sensor`) and the local principal frame at each point of
/// `ids`, from the points of `points` within `radius_m`: `(normal, major axis)`.
pub fn normals(
    points: &[Vec3],
    index: &PointIndex,
    ids: &[u32],
    sensor: Vec3,
    radius_m: f32,
) -> Vec<Option<(Vec3, Vec3)>> {
    use rayon::prelude::*;
    ids.par_iter()
        .map(|&i| {
            let p = points[i as usize];
            let mut nb = Vec::new();
            index.near(p, radius_m, |j| {
                let q = points[j as usize];
                if q.distance_squared(p) <= radius_m * radius_m {
                    nb.push(q);
                }
            });
            if nb.len() < 6 {
                return None;
            }
            let (_, axes, _) = pca(&nb);
            let mut n = axes.z_axis;
            if n.dot(sensor - p) < 0.0 {
                n = -n;
            }
            Some((n, axes.x_axis))
        })
        .collect()
}

/// The direction, in `plane`, of the longer side of the smallest-area rectangle holding
/// `pts` projected onto it (searched in 3° steps): a box's edges, even for a cube whose
/// principal axes are arbitrary.
pub fn footprint_axis(pts: &[Vec3], plane: &Plane) -> Vec3 {
    let (u, v) = plane.normal.any_orthonormal_pair();
    let flat: Vec<(f32, f32)> = pts.iter().map(|p| (p.dot(u), p.dot(v))).collect();
    let mut best = (f32::INFINITY, u);
    for step in 0..30 {
        let a = (step as f32 * 3.0).to_radians();
        let (s, c) = a.sin_cos();
        let (mut lo, mut hi) = ([f32::INFINITY; 2], [f32::NEG_INFINITY; 2]);
        for &(x, y) in &flat {
            let e = [c * x + s * y, -s * x + c * y];
            for k in 0..2 {
                lo[k] = lo[k].min(e[k]);
                hi[k] = hi[k].max(e[k]);
            }
        }
        let (w0, w1) = (hi[0] - lo[0], hi[1] - lo[1]);
        let area = w0 * w1;
        if area < best.0 {
            let first = u * c + v * s;
            let second = -u * s + v * c;
            best = (area, if w0 >= w1 { first } else { second });
        }
    }
    best.1
}

/// The parameters of [`segment`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SegmentParams {
    /// Inlier distance of the support plane, metres.
    pub plane_threshold_m: f32,
    /// Points closer than this belong to the same object, metres.
    pub cluster_radius_m: f32,
    /// Smallest object, points.
    pub min_cluster_points: usize,
    /// Only points inside this box (world frame, `[min, max]`) are objects.
    pub region: Option<[[f32; 3]; 2]>,
    /// Seed of the plane's RANSAC.
    pub seed: u64,
}

/// A segmented tabletop.
#[derive(Debug, Clone)]
pub struct Segmentation {
    /// Every observed point, world frame.
    pub points: Vec<Vec3>,
    /// The first view's sensor origin.
    pub sensor: Vec3,
    /// The support plane, if one was found.
    pub plane: Option<Plane>,
    /// Points further than this from the plane stand on it, metres.
    pub band_m: f32,
    /// The objects: indices into `points`, largest first.
    pub objects: Vec<Vec<u32>>,
}

/// Segments the observed points of `obs`: the support plane, then the clusters of the
/// points standing on it (in `params.region`).
pub fn segment(obs: &graspmatch_sensor::Observations, params: &SegmentParams) -> Segmentation {
    let sensor = obs.origins().next().unwrap_or(Vec3::ZERO);
    let points: Vec<Vec3> = obs.points().collect();
    let plane = fit_plane(&points, sensor, params.plane_threshold_m, 300, params.seed);
    // Points further from the plane than its noise stand on it: thin objects (cutlery)
    // are only a few millimetres high.
    let band_m = plane.map_or(params.plane_threshold_m, |pl| {
        (5.0 * plane_noise(&points, &pl, params.plane_threshold_m))
            .clamp(0.003, params.plane_threshold_m)
    });
    let in_region = |p: Vec3| {
        params
            .region
            .is_none_or(|[lo, hi]| (0..3).all(|a| p[a] >= lo[a] && p[a] <= hi[a]))
    };
    let above: Vec<u32> = (0..points.len() as u32)
        .filter(|&i| {
            let p = points[i as usize];
            in_region(p) && plane.is_none_or(|pl| pl.distance(p) > band_m)
        })
        .collect();
    let objects = clusters(
        &points,
        &above,
        params.cluster_radius_m,
        params.min_cluster_points,
    );
    Segmentation {
        points,
        sensor,
        plane,
        band_m,
        objects,
    }
}

/// The RMS distance from `plane` of the points within `threshold_m` of it (a subsample),
/// metres: the sensor's noise on the table.
fn plane_noise(points: &[Vec3], plane: &Plane, threshold_m: f32) -> f32 {
    let step = (points.len() / 20_000).max(1);
    let (mut sum, mut n) = (0.0f64, 0usize);
    for p in points.iter().step_by(step) {
        let d = plane.distance(*p);
        if d.abs() < threshold_m {
            sum += (d * d) as f64;
            n += 1;
        }
    }
    if n == 0 {
        return threshold_m;
    }
    (sum / n as f64).sqrt() as f32
}
