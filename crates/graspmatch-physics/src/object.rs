//! The object as a rigid body: a convex decomposition (V-HACD) for contacts, mass from its
//! volume, and the exact mesh for the collision checks made before a trial.

use glam::Vec3;
use graspmatch_geometry::Mesh;
use graspmatch_geometry::scene::Scene;
use parry3d::mass_properties::MassProperties;
use parry3d::math::Pose;
use parry3d::shape::SharedShape;
use parry3d::transformation::vhacd::{VHACD, VHACDParameters};

use crate::error::PhysicsError;
use crate::params::ObjectParams;

/// An object ready for physics trials, in its own frame (metres).
#[derive(Clone)]
pub struct PhysicsObject {
    mesh: Mesh,
    shape: SharedShape,
    hulls: Vec<SharedShape>,
    mass: MassProperties,
    parts: usize,
    volume_m3: f32,
    params: ObjectParams,
}

impl std::fmt::Debug for PhysicsObject {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PhysicsObject")
            .field("parts", &self.parts)
            .field("volume_m3", &self.volume_m3)
            .field("mass_kg", &self.mass_kg())
            .finish()
    }
}

impl PhysicsObject {
    /// Decomposes `mesh` (object frame, metres) into convex parts. Costs tens to hundreds
    /// of milliseconds: build once per object and share across its grasps.
    pub fn new(mesh: &Mesh, params: &ObjectParams) -> Result<Self, PhysicsError> {
        let vhacd = VHACDParameters {
            resolution: params.vhacd_resolution,
            concavity: params.vhacd_concavity,
            max_convex_hulls: params.vhacd_max_hulls,
            ..VHACDParameters::default()
        };
        // Each connected piece on its own: a scan of several loose pieces (a set of blocks)
        // decomposed as one would get hulls bridging the gaps between them.
        let mut parts: Vec<(Pose, SharedShape)> = Vec::new();
        for piece in components(mesh) {
            // Hulls of the mesh's own triangles in each part, not of the voxels: voxel hulls
            // stand up to half a voxel proud of the surface, which the fingers would feel.
            let decomposition = VHACD::decompose(&vhacd, &piece.vertices, &piece.triangles, true);
            parts.extend(
                decomposition
                    .compute_exact_convex_hulls(&piece.vertices, &piece.triangles)
                    .into_iter()
                    .filter_map(|(points, _)| SharedShape::convex_hull(&points))
                    .map(|s| (Pose::IDENTITY, s)),
            );
        }
        if parts.is_empty() {
            // A mesh too thin for the voxels still has a hull.
            let hull = SharedShape::convex_hull(&mesh.vertices).ok_or_else(|| {
                PhysicsError::BadObject("neither V-HACD nor a convex hull found a volume".into())
            })?;
            parts.push((Pose::IDENTITY, hull));
        }
        let volume_m3: f32 = parts
            .iter()
            .map(|(_, s)| s.mass_properties(1.0).mass())
            .sum();
        if !(volume_m3.is_finite() && volume_m3 > 1e-9) {
            return Err(PhysicsError::BadObject(format!(
                "the convex parts have no volume ({volume_m3} m³)"
            )));
        }
        let count = parts.len();
        let hulls = parts.iter().map(|(_, s)| s.clone()).collect();
        let shape = SharedShape::compound(parts);
        Ok(Self {
            mesh: mesh.clone(),
            mass: shape.mass_properties(params.density_kg_m3),
            shape,
            hulls,
            parts: count,
            volume_m3,
            params: params.clone(),
        })
    }

    /// Number of convex parts.
    pub fn parts(&self) -> usize {
        self.parts
    }

    /// Volume of the convex parts, cubic metres (at least the mesh's own).
    pub fn volume_m3(&self) -> f32 {
        self.volume_m3
    }

    /// Mass, kilograms.
    pub fn mass_kg(&self) -> f32 {
        self.volume_m3 * self.params.density_kg_m3
    }

    /// The body's parameters.
    pub fn params(&self) -> &ObjectParams {
        &self.params
    }

    /// The compound of convex parts, object frame.
    pub fn shape(&self) -> &SharedShape {
        &self.shape
    }

    /// The object resting at `world_from_object` on the support plane `z = 0` of the world.
    /// The placed object shares the convex parts (no copy) and owns the moved mesh.
    pub fn place(&self, world_from_object: Pose) -> Result<PlacedObject, PhysicsError> {
        let placed = self
            .mesh
            .transformed(|v| world_from_object.transform_point(v));
        let lowest = placed
            .vertices
            .iter()
            .map(|v| v.z)
            .fold(f32::INFINITY, f32::min);
        Ok(PlacedObject {
            shape: self.shape.clone(),
            hulls: self.hulls.clone(),
            mesh: self.mesh.clone(),
            mass: self.mass,
            params: self.params.clone(),
            mass_kg: self.mass_kg(),
            world_from_object,
            lowest_z_m: lowest,
            scene: Scene::new(placed, Some(0.0))?,
        })
    }
}

/// The colliders of the object for one trial (object frame).
pub struct ObjectColliders {
    /// Convex parts that touch the plane and the fingers.
    pub parts: Option<SharedShape>,
    /// Convex parts that fill a gap the open gripper occupies: they touch only the plane.
    pub plane_only: Option<SharedShape>,
    /// The mesh's own triangles around the gripper, touching only the fingers; present
    /// exactly when `plane_only` is.
    pub local_mesh: Option<SharedShape>,
}

/// An object in the world of a trial: the support plane is `z = 0`, gravity along `−z`.
pub struct PlacedObject {
    shape: SharedShape,
    hulls: Vec<SharedShape>,
    mesh: Mesh,
    mass: MassProperties,
    params: ObjectParams,
    mass_kg: f32,
    world_from_object: Pose,
    lowest_z_m: f32,
    scene: Scene,
}

impl PlacedObject {
    /// The compound of convex parts, object frame.
    pub fn shape(&self) -> &SharedShape {
        &self.shape
    }

    /// The body's parameters.
    pub fn params(&self) -> &ObjectParams {
        &self.params
    }

    /// Mass, kilograms.
    pub fn mass_kg(&self) -> f32 {
        self.mass_kg
    }

    /// Mass properties of the convex parts (object frame), whichever colliders are used.
    pub fn mass_properties(&self) -> MassProperties {
        self.mass
    }

    /// The object's colliders for a trial with the open gripper's boxes `boxes` (centre and
    /// half extents in the gripper frame) at `world_from_gripper`. Convex parts that
    /// overlap a box fill a gap the real gripper fits in (a concavity narrower than the
    /// decomposition resolves): they keep only their contact with the plane, and the mesh's
    /// own triangles around the gripper take over their contact with the fingers.
    pub fn colliders(&self, boxes: &[(Vec3, Vec3)], world_from_gripper: &Pose) -> ObjectColliders {
        let object_from_gripper = self.world_from_object.inverse() * *world_from_gripper;
        let overlaps = |hull: &SharedShape| {
            boxes.iter().any(|&(c, h)| {
                parry3d::query::intersection_test(
                    &(object_from_gripper * Pose::from_translation(c)),
                    &parry3d::shape::Cuboid::new(h),
                    &Pose::IDENTITY,
                    hull.as_ref(),
                )
                .is_ok_and(|i| i.intersecting)
            })
        };
        let (filling, kept): (Vec<&SharedShape>, Vec<&SharedShape>) =
            self.hulls.iter().partition(|h| overlaps(h));
        if filling.is_empty() {
            return ObjectColliders {
                parts: Some(self.shape.clone()),
                plane_only: None,
                local_mesh: None,
            };
        }
        // The mesh's triangles in the gripper's bounds (object frame), 1 cm wider.
        let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
        for &(c, h) in boxes {
            for i in 0..8 {
                let corner = c + h * Vec3::new(
                    if i & 1 == 0 { -1.0 } else { 1.0 },
                    if i & 2 == 0 { -1.0 } else { 1.0 },
                    if i & 4 == 0 { -1.0 } else { 1.0 },
                );
                let p = object_from_gripper.transform_point(corner);
                lo = lo.min(p);
                hi = hi.max(p);
            }
        }
        let (lo, hi) = (lo - Vec3::splat(0.01), hi + Vec3::splat(0.01));
        let mut vertices = Vec::new();
        let mut triangles = Vec::new();
        for t in 0..self.mesh.triangles.len() {
            let c = self.mesh.corners(t);
            let tlo = c[0].min(c[1]).min(c[2]);
            let thi = c[0].max(c[1]).max(c[2]);
            if tlo.cmple(hi).all() && thi.cmpge(lo).all() {
                let base = vertices.len() as u32;
                vertices.extend_from_slice(&c);
                triangles.push([base, base + 1, base + 2]);
            }
        }
        let compound = |v: Vec<&SharedShape>| {
            (!v.is_empty()).then(|| {
                SharedShape::compound(v.into_iter().map(|s| (Pose::IDENTITY, s.clone())).collect())
            })
        };
        ObjectColliders {
            parts: compound(kept),
            plane_only: compound(filling),
            local_mesh: SharedShape::trimesh(vertices, triangles).ok(),
        }
    }

    /// Its pose in the world.
    pub fn world_from_object(&self) -> Pose {
        self.world_from_object
    }

    /// The exact mesh in the world with the plane, as used for the pre-trial checks.
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// Height of the object's lowest vertex above the plane, metres (a resting pose has 0).
    pub fn clearance_m(&self) -> f32 {
        self.lowest_z_m
    }

    /// The object's centre in the world: the mean of its vertices, metres.
    pub fn centre(&self) -> Vec3 {
        let m = self.scene.mesh();
        m.vertices.iter().copied().sum::<Vec3>() / m.vertices.len().max(1) as f32
    }
}

/// The connected pieces of `mesh`: triangles sharing a vertex position (to 1 µm, as STL files
/// repeat every vertex per triangle) belong to one piece. Pieces of fewer than 4 triangles
/// (stray slivers of a scan) are dropped.
pub fn components(mesh: &Mesh) -> Vec<Mesh> {
    use std::collections::HashMap;
    let key = |v: Vec3| -> [i64; 3] { (v * 1e6).round().as_i64vec3().to_array() };
    let mut ids: HashMap<[i64; 3], usize> = HashMap::new();
    let welded: Vec<usize> = mesh
        .vertices
        .iter()
        .map(|&v| {
            let n = ids.len();
            *ids.entry(key(v)).or_insert(n)
        })
        .collect();
    let mut parent: Vec<usize> = (0..ids.len()).collect();
    fn find(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    for t in &mesh.triangles {
        let a = find(&mut parent, welded[t[0] as usize]);
        for &c in &t[1..] {
            let b = find(&mut parent, welded[c as usize]);
            parent[b] = a;
        }
    }
    let mut pieces: HashMap<usize, Vec<[u32; 3]>> = HashMap::new();
    let mut order: Vec<usize> = Vec::new();
    for t in &mesh.triangles {
        let root = find(&mut parent, welded[t[0] as usize]);
        pieces
            .entry(root)
            .or_insert_with(|| {
                order.push(root);
                Vec::new()
            })
            .push(*t);
    }
    order
        .into_iter()
        .filter_map(|root| {
            let tris = pieces.remove(&root)?;
            if tris.len() < 4 {
                return None;
            }
            // Re-index the piece's own vertices.
            let mut map: HashMap<u32, u32> = HashMap::new();
            let mut vertices = Vec::new();
            let triangles = tris
                .iter()
                .map(|t| {
                    t.map(|i| {
                        *map.entry(i).or_insert_with(|| {
                            vertices.push(mesh.vertices[i as usize]);
                            (vertices.len() - 1) as u32
                        })
                    })
                })
                .collect();
            Some(Mesh {
                vertices,
                triangles,
            })
        })
        .collect()
}
