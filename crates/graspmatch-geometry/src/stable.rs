//! Stable resting poses of an object on a horizontal plane.
//!
//! The object rests on a face of its convex hull. A hull face is a candidate when the
//! centre of mass projects inside it (otherwise the object tips off it). Its probability is
//! the quasi-static estimate: the fraction of directions from the centre of mass whose ray
//! leaves the hull through that face (the face's solid angle seen from the centre of mass),
//! with the share of the unstable faces handed to the stable ones in proportion. Directions
//! are a fixed Fibonacci sphere, so the result is deterministic.

use glam::{Quat, Vec3};
use parry3d::math::Pose;

use crate::error::GeometryError;
use crate::mesh::Mesh;

/// Directions sampled on the sphere for the probabilities.
const DIRECTIONS: usize = 4096;
/// Hull triangles whose normals differ by less than this (radians) and whose planes are
/// within [`PLANE_MERGE_M`] of each other form one face.
const NORMAL_MERGE_RAD: f32 = 0.02;
/// See [`NORMAL_MERGE_RAD`].
const PLANE_MERGE_M: f32 = 1e-3;

/// A way the object rests on the table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StablePose {
    /// The object's pose in the table frame: the table is `z = 0`, the object above it,
    /// its centre of mass above the origin.
    pub table_from_object: Pose,
    /// Estimated probability of landing in this pose, in (0, 1].
    pub probability: f32,
}

struct Face {
    normal: Vec3,
    offset: f32,
    triangles: Vec<[Vec3; 3]>,
}

/// The most probable resting poses of `mesh`, most probable first: at most `max_poses`,
/// each with probability at least `min_probability` (the most probable is always kept).
pub fn stable_poses(
    mesh: &Mesh,
    max_poses: usize,
    min_probability: f32,
) -> Result<Vec<StablePose>, GeometryError> {
    let com = mesh.mass_properties().centre_of_mass;
    // The project's own hull: parry's is unsound on many meshes (`crate::hull`).
    let hull = crate::hull::convex_hull(&mesh.vertices).ok_or_else(|| {
        GeometryError::InvalidMesh("flat mesh: its vertices span no volume".into())
    })?;
    let mut faces: Vec<Face> = Vec::new();
    for (n, d, corners) in hull.planes() {
        if n == glam::DVec3::ZERO {
            continue;
        }
        // The offset from the centre of mass taken in f64: which faces hold it is decided
        // on millimetres, and f32 offsets would blur the thin objects' ones.
        let (n, d) = (
            n.as_vec3(),
            n.as_vec3().dot(com) + (d - n.dot(com.as_dvec3())) as f32,
        );
        let [a, b, c] = corners.map(|v| v.as_vec3());
        match faces.iter_mut().find(|f| {
            f.normal.angle_between(n) < NORMAL_MERGE_RAD && (f.offset - d).abs() < PLANE_MERGE_M
        }) {
            Some(f) => f.triangles.push([a, b, c]),
            None => faces.push(Face {
                normal: n,
                offset: d,
                triangles: vec![[a, b, c]],
            }),
        }
    }
    if faces.is_empty() {
        return Err(GeometryError::InvalidMesh(
            "flat mesh: its convex hull has no face".into(),
        ));
    }
    // Solid angle of each face from the centre of mass.
    let mut hits = vec![0usize; faces.len()];
    for k in 0..DIRECTIONS {
        let d = fibonacci(k, DIRECTIONS);
        let mut best = (f32::INFINITY, usize::MAX);
        for (i, f) in faces.iter().enumerate() {
            let nd = f.normal.dot(d);
            if nd > 1e-6 {
                let t = (f.offset - f.normal.dot(com)) / nd;
                if t >= 0.0 && t < best.0 {
                    best = (t, i);
                }
            }
        }
        if best.1 != usize::MAX {
            hits[best.1] += 1;
        }
    }
    let stable: Vec<usize> = (0..faces.len())
        .filter(|&i| {
            let f = &faces[i];
            let p = com - (f.normal.dot(com) - f.offset) * f.normal;
            f.triangles.iter().any(|t| in_triangle(p, t, f.normal))
        })
        .collect();
    let total: usize = stable.iter().map(|&i| hits[i]).sum();
    if total == 0 {
        return Err(GeometryError::InvalidMesh(
            "no stable resting face (centre of mass outside every hull face)".into(),
        ));
    }
    let mut poses: Vec<StablePose> = stable
        .iter()
        .filter(|&&i| hits[i] > 0)
        .map(|&i| StablePose {
            table_from_object: resting_pose(mesh, com, faces[i].normal),
            probability: hits[i] as f32 / total as f32,
        })
        .collect();
    poses.sort_by(|a, b| b.probability.total_cmp(&a.probability));
    let keep = poses
        .iter()
        .enumerate()
        .take_while(|(k, p)| *k < max_poses.max(1) && (*k == 0 || p.probability >= min_probability))
        .count();
    poses.truncate(keep);
    Ok(poses)
}

/// The pose that puts the face with outward normal `n` down on `z = 0`, centre of mass
/// above the origin.
fn resting_pose(mesh: &Mesh, com: Vec3, n: Vec3) -> Pose {
    let rot = Quat::from_rotation_arc(n, Vec3::NEG_Z);
    let min_z = mesh
        .vertices
        .iter()
        .map(|&v| (rot * v).z)
        .fold(f32::INFINITY, f32::min);
    let c = rot * com;
    Pose::from_parts(Vec3::new(-c.x, -c.y, -min_z), rot)
}

fn in_triangle(p: Vec3, t: &[Vec3; 3], n: Vec3) -> bool {
    let s = |a: Vec3, b: Vec3| (b - a).cross(p - a).dot(n);
    let (w0, w1, w2) = (s(t[0], t[1]), s(t[1], t[2]), s(t[2], t[0]));
    (w0 >= 0.0 && w1 >= 0.0 && w2 >= 0.0) || (w0 <= 0.0 && w1 <= 0.0 && w2 <= 0.0)
}

/// Direction `k` of `n` spread evenly on the unit sphere.
fn fibonacci(k: usize, n: usize) -> Vec3 {
    let golden = std::f32::consts::PI * (3.0 - 5.0f32.sqrt());
    let z = 1.0 - 2.0 * (k as f32 + 0.5) / n as f32;
    let r = (1.0 - z * z).max(0.0).sqrt();
    let phi = golden * k as f32;
    Vec3::new(r * phi.cos(), r * phi.sin(), z)
}

/// `meshes` on the table `z = 0`, each in its most probable resting pose, side by side
/// along `y` with `gap_m` (metres) between their bounds, centred on the origin: the scene
/// of `graspmatch scan` and of the benchmarks.
pub fn place_on_table(meshes: &[Mesh], gap_m: f32) -> Result<Vec<Mesh>, GeometryError> {
    let mut placed = Vec::new();
    for m in meshes {
        let pose = stable_poses(m, 1, 0.0)?
            .first()
            .map(|p| p.table_from_object)
            .ok_or_else(|| GeometryError::InvalidMesh("no resting pose".into()))?;
        placed.push(m.transformed(|v| pose.transform_point(v)));
    }
    let widths: Vec<f32> = placed
        .iter()
        .map(|m| m.bounds().1.y - m.bounds().0.y)
        .collect();
    let total: f32 = widths.iter().sum::<f32>() + gap_m * (placed.len().saturating_sub(1)) as f32;
    let mut y = -0.5 * total;
    for (m, w) in placed.iter_mut().zip(&widths) {
        let (lo, hi) = m.bounds();
        let shift = Vec3::new(-0.5 * (lo.x + hi.x), y - lo.y, 0.0);
        *m = m.translated(shift);
        y += w + gap_m;
    }
    Ok(placed)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_thin_spoon_rests_flat_with_its_centre_of_mass_over_the_face() {
        // The generator's 22nd object of seed 3, a spoon 20 cm long and 2.2 cm thick, on
        // which parry's hull had faces with the centre of mass outside them and no
        // resting face was found.
        let g = crate::generate::generate(3, 21);
        assert!(g.name.ends_with("cutlery"), "{}", g.name);
        let poses = stable_poses(&g.mesh, 3, 0.05).expect("resting poses");
        let first = poses[0];
        assert!(first.probability > 0.2, "{poses:?}");
        let total: f32 = poses.iter().map(|p| p.probability).sum();
        assert!(total <= 1.0 + 1e-5, "{total}");
        // It lies on a broad side: at most its thickness high, centre of mass over the origin.
        let rested = g
            .mesh
            .transformed(|v| first.table_from_object.transform_point(v));
        let (lo, hi) = rested.bounds();
        assert!(lo.z.abs() < 1e-4 && hi.z < 0.025, "{lo} {hi}");
        let com = first
            .table_from_object
            .transform_point(g.mesh.mass_properties().centre_of_mass);
        assert!(com.truncate().length() < 1e-4, "{com}");
    }

    #[test]
    fn objects_placed_on_the_table_rest_on_it_side_by_side_with_the_gap() {
        let meshes = [
            Mesh::cuboid(Vec3::new(0.02, 0.03, 0.05)),
            Mesh::cylinder(0.03, 0.12, 32),
        ];
        let placed = place_on_table(&meshes, 0.05).expect("placed");
        assert_eq!(placed.len(), 2);
        let (a, b) = (placed[0].bounds(), placed[1].bounds());
        for (lo, hi) in [a, b] {
            assert!(lo.z.abs() < 1e-4, "rests on z = 0: {lo}");
            assert!((lo.x + hi.x).abs() < 1e-4, "centred in x");
        }
        assert!((b.0.y - a.1.y - 0.05).abs() < 1e-4, "gap {}", b.0.y - a.1.y);
        assert!((a.0.y + b.1.y).abs() < 1e-4, "centred in y");
        // Each rests in its most probable pose: the height that pose gives.
        for (m, p) in meshes.iter().zip(&placed) {
            let pose = stable_poses(m, 1, 0.0).expect("poses")[0].table_from_object;
            let rested = m.transformed(|v| pose.transform_point(v)).bounds();
            assert!((rested.1.z - p.bounds().1.z).abs() < 1e-5);
        }
    }
}
