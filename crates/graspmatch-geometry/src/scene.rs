//! An object placed in the world (optionally on a support plane), with the spatial queries
//! grasp simulation needs: ray casts, inside tests, and collision of the open gripper.

use glam::Vec3;
use graspmatch_core::{Aabb, Gripper};
use parry3d::math::Pose;
use parry3d::query::{Ray, RayCast};
use parry3d::shape::TriMesh;

use crate::error::GeometryError;
use crate::mesh::Mesh;

/// Tolerance below the plane before a gripper corner counts as touching it, metres.
pub const PLANE_TOLERANCE_M: f32 = 1e-4;

/// A surface hit of a ray.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    /// Distance along the (unit) ray, metres.
    pub distance_m: f32,
    /// The hit point, world frame.
    pub point: Vec3,
    /// Unit normal of the hit triangle, oriented outward (as the mesh is wound).
    pub normal: Vec3,
}

/// An object mesh in the world frame, with its BVH, and an optional table `z <= plane_z`.
#[derive(Debug, Clone)]
pub struct Scene {
    mesh: Mesh,
    trimesh: TriMesh,
    plane_z: Option<f32>,
}

impl Scene {
    /// A scene of `mesh` (world frame) and, if given, the support plane `z = plane_z`.
    pub fn new(mesh: Mesh, plane_z: Option<f32>) -> Result<Self, GeometryError> {
        let trimesh = mesh.to_trimesh()?;
        Ok(Self {
            mesh,
            trimesh,
            plane_z,
        })
    }

    /// The mesh, world frame.
    pub fn mesh(&self) -> &Mesh {
        &self.mesh
    }

    /// The support plane's height, if any.
    pub fn plane_z(&self) -> Option<f32> {
        self.plane_z
    }

    /// The first surface hit of the ray from `origin` along unit `dir` within `max_m`.
    pub fn cast(&self, origin: Vec3, dir: Vec3, max_m: f32) -> Option<Hit> {
        let ray = Ray::new(origin, dir);
        let hit = self
            .trimesh
            .cast_local_ray_and_get_normal(&ray, max_m, false)?;
        let point = ray.point_at(hit.time_of_impact);
        // The outward normal of the hit triangle as wound (parry's normal faces the ray).
        let t = hit.subshape as usize;
        let normal = if t < self.mesh.triangles.len() {
            let [a, b, c] = self.mesh.corners(t);
            (b - a).cross(c - a).normalize_or_zero()
        } else {
            hit.normal.normalize_or_zero()
        };
        Some(Hit {
            distance_m: hit.time_of_impact,
            point,
            normal,
        })
    }

    /// Number of surface crossings of the ray from `origin` along `dir`.
    fn crossings(&self, origin: Vec3, dir: Vec3) -> usize {
        let mut count = 0;
        let mut o = origin;
        let far = 100.0;
        while count < 10_000 {
            match self.cast(o, dir, far) {
                Some(h) => {
                    count += 1;
                    o = h.point + dir * 1e-6;
                }
                None => break,
            }
        }
        count
    }

    /// True when `p` is inside the object: ray parity along three fixed, skew directions,
    /// majority vote (robust to a hole or a non-manifold edge on one of the rays).
    pub fn contains(&self, p: Vec3) -> bool {
        const DIRS: [Vec3; 3] = [
            Vec3::new(0.267_261_24, 0.534_522_5, 0.801_783_7),
            Vec3::new(-0.801_783_7, 0.267_261_24, 0.534_522_5),
            Vec3::new(0.534_522_5, -0.801_783_7, 0.267_261_24),
        ];
        DIRS.iter()
            .filter(|&&d| self.crossings(p, d) % 2 == 1)
            .count()
            >= 2
    }

    /// True when box `b` (gripper frame) placed at `world_from_gripper` touches the object
    /// or goes below the plane.
    pub fn box_collides(&self, b: &Aabb, world_from_gripper: &Pose) -> bool {
        let lo = Vec3::from(b.min);
        let hi = Vec3::from(b.max);
        let centre = 0.5 * (lo + hi);
        let world_from_box = *world_from_gripper * Pose::from_translation(centre);
        if let Some(z) = self.plane_z {
            for i in 0..8 {
                let c = Vec3::new(
                    if i & 1 == 0 { lo.x } else { hi.x },
                    if i & 2 == 0 { lo.y } else { hi.y },
                    if i & 4 == 0 { lo.z } else { hi.z },
                );
                if world_from_gripper.transform_point(c).z < z - PLANE_TOLERANCE_M {
                    return true;
                }
            }
        }
        let half = 0.5 * (hi - lo);
        let touching = self.box_touches_surface(&world_from_box, half);
        // A box entirely inside the object touches no triangle: test its centre too.
        touching || self.contains(world_from_box.translation)
    }

    /// True when the box of half extents `half` at `world_from_box` overlaps a triangle:
    /// the BVH gives the triangles whose bounds meet the box's world bounds, and each is
    /// tested exactly against the box by the separating-axis theorem.
    pub fn box_touches_surface(&self, world_from_box: &Pose, half: Vec3) -> bool {
        let r = world_from_box.rotation;
        let extent = (r * Vec3::new(half.x, 0.0, 0.0)).abs()
            + (r * Vec3::new(0.0, half.y, 0.0)).abs()
            + (r * Vec3::new(0.0, 0.0, half.z)).abs();
        let c = world_from_box.translation;
        let aabb = parry3d::bounding_volume::Aabb::new(c - extent, c + extent);
        self.trimesh.bvh().intersect_aabb(&aabb).any(|t| {
            let tri = self
                .mesh
                .corners(t as usize)
                .map(|v| world_from_box.inverse_transform_point(v));
            triangle_overlaps_box(tri, half)
        })
    }

    /// True when the open gripper (fingers and palm) at `world_from_gripper` collides with
    /// the object or the plane.
    pub fn gripper_collides(&self, gripper: &Gripper, world_from_gripper: &Pose) -> bool {
        let boxes = gripper.boxes();
        [boxes.fingers[0], boxes.fingers[1], boxes.palm]
            .iter()
            .any(|b| self.box_collides(b, world_from_gripper))
    }
}

/// Whether triangle `t` overlaps the box `[-half, half]` (separating-axis test over the box
/// axes, the triangle normal and the nine edge cross products).
pub fn triangle_overlaps_box(t: [Vec3; 3], half: Vec3) -> bool {
    let axes_box = [Vec3::X, Vec3::Y, Vec3::Z];
    let edges = [t[1] - t[0], t[2] - t[1], t[0] - t[2]];
    let separated = |axis: Vec3| {
        if axis.length_squared() < 1e-20 {
            return false;
        }
        let p = [axis.dot(t[0]), axis.dot(t[1]), axis.dot(t[2])];
        let r = half.x * axis.x.abs() + half.y * axis.y.abs() + half.z * axis.z.abs();
        p[0].min(p[1]).min(p[2]) > r || p[0].max(p[1]).max(p[2]) < -r
    };
    if axes_box.iter().any(|&a| separated(a)) {
        return false;
    }
    if separated(edges[0].cross(edges[1])) {
        return false;
    }
    for a in axes_box {
        for e in edges {
            if separated(a.cross(e)) {
                return false;
            }
        }
    }
    true
}
