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
    exact: SharedShape,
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
        let shape = SharedShape::compound(parts);
        let exact = SharedShape::trimesh(mesh.vertices.clone(), mesh.triangles.clone())
            .map_err(|e| PhysicsError::BadObject(format!("cannot index the mesh: {e:?}")))?;
        Ok(Self {
            mesh: mesh.clone(),
            mass: shape.mass_properties(params.density_kg_m3),
            shape,
            exact,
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
            exact: self.exact.clone(),
            mass: self.mass,
            params: self.params.clone(),
            mass_kg: self.mass_kg(),
            world_from_object,
            lowest_z_m: lowest,
            scene: Scene::new(placed, Some(0.0))?,
        })
    }
}

/// An object in the world of a trial: the support plane is `z = 0`, gravity along `−z`.
pub struct PlacedObject {
    shape: SharedShape,
    exact: SharedShape,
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

    /// The exact mesh as a collider shape, object frame: used instead of the convex parts
    /// when those fill a gap the open gripper occupies.
    pub fn exact_shape(&self) -> &SharedShape {
        &self.exact
    }

    /// Mass properties of the convex parts (object frame), whichever collider is used.
    pub fn mass_properties(&self) -> MassProperties {
        self.mass
    }

    /// True when the convex parts intersect the box of half extents `half` at
    /// `world_from_box`.
    pub fn parts_overlap(&self, world_from_box: &Pose, half: Vec3) -> bool {
        parry3d::query::intersection_test(
            world_from_box,
            &parry3d::shape::Cuboid::new(half),
            &self.world_from_object,
            self.shape.as_ref(),
        )
        .is_ok_and(|i| i.intersecting)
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
