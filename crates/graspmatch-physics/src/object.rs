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
                    .filter_map(|(points, _)| convex_part(&support_points(&points)))
                    .map(|s| (Pose::IDENTITY, s)),
            );
        }
        if parts.is_empty() {
            // A mesh too thin for the voxels still has a hull.
            let hull = convex_part(&mesh.vertices).ok_or_else(|| {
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

    /// The convex parts rapier collides with, object frame, metres.
    pub fn convex_parts(&self) -> &[SharedShape] {
        &self.hulls
    }

    /// The vertices of each convex part, object frame, metres (to rebuild the same body in
    /// another engine).
    pub fn hull_points(&self) -> Vec<Vec<Vec3>> {
        self.hulls
            .iter()
            .filter_map(|h| h.as_convex_polyhedron().map(|c| c.points().to_vec()))
            .collect()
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

/// Share of the closing region a convex part may fill where the mesh is empty before the
/// part gives way to the mesh's own triangles.
pub const PHANTOM_SHARE: f32 = 0.03;

/// The colliders of the object for one trial (object frame).
pub struct ObjectColliders {
    /// Convex parts that touch the plane and the fingers.
    pub parts: Option<SharedShape>,
    /// Convex parts that fill a gap the open gripper occupies: they touch only the plane.
    pub plane_only: Option<SharedShape>,
    /// The hull of the mesh clipped to the closing region, touching only the fingers; set
    /// only with `plane_only`, and only when the mesh enters the closing region.
    pub between_pads: Option<SharedShape>,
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

    /// The object's colliders for a trial with the open gripper at `world_from_gripper`:
    /// its `fingers` and `palm` (centre and half extents in the gripper frame) and `closing`,
    /// the region between the fingers. Convex parts that overlap a box fill a gap the real gripper fits
    /// in (a concavity narrower than the decomposition resolves); parts that fill more than
    /// [`PHANTOM_SHARE`] of the closing region with volume the mesh does not have (the
    /// chord of a thin curved wall) would be squeezed as if solid. Both keep only their
    /// contact with the plane, and the hull of the mesh clipped to the closing region takes
    /// over their contact with the fingers.
    pub fn colliders(
        &self,
        fingers: [(Vec3, Vec3); 2],
        palm: (Vec3, Vec3),
        closing: (Vec3, Vec3),
        world_from_gripper: &Pose,
    ) -> ObjectColliders {
        let boxes = [fingers[0], fingers[1], palm];
        let object_from_gripper = self.world_from_object.inverse() * *world_from_gripper;
        let phantom = self.phantom_parts(closing, world_from_gripper);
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
        let mut filling: Vec<&SharedShape> = Vec::new();
        let mut kept: Vec<&SharedShape> = Vec::new();
        for (i, h) in self.hulls.iter().enumerate() {
            if phantom[i] || overlaps(h) {
                filling.push(h);
            } else {
                kept.push(h);
            }
        }
        if filling.is_empty() {
            return ObjectColliders {
                parts: Some(self.shape.clone()),
                plane_only: None,
                between_pads: None,
            };
        }
        // What the pads will squeeze: the mesh clipped to the closing region, as one convex
        // shape (a trimesh collider cost 5 times the whole trial; a thin wall clipped is a
        // thin slab, as it should be).
        let (cc, ch) = closing;
        let (lo, hi) = (cc - ch, cc + ch);
        let gripper_from_object = object_from_gripper.inverse();
        let mut points = Vec::new();
        for t in 0..self.mesh.triangles.len() {
            let tri = self
                .mesh
                .corners(t)
                .map(|v| gripper_from_object.transform_point(v));
            let tlo = tri[0].min(tri[1]).min(tri[2]);
            let thi = tri[0].max(tri[1]).max(tri[2]);
            if tlo.cmple(hi).all() && thi.cmpge(lo).all() {
                points.extend(
                    clip_to_box(&tri, lo, hi)
                        .into_iter()
                        .map(|p| object_from_gripper.transform_point(p)),
                );
            }
        }
        let between_pads = if points.len() >= 4 {
            convex_part(&support_points(&points))
        } else {
            None
        };
        let compound = |v: Vec<&SharedShape>| {
            (!v.is_empty()).then(|| {
                SharedShape::compound(v.into_iter().map(|s| (Pose::IDENTITY, s.clone())).collect())
            })
        };
        ObjectColliders {
            parts: compound(kept),
            plane_only: compound(filling),
            between_pads,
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

    /// For each convex part, whether it fills more than [`PHANTOM_SHARE`] of the closing
    /// region (probed at 8 × 10 × 4 points) where the mesh itself is empty.
    fn phantom_parts(&self, closing: (Vec3, Vec3), world_from_gripper: &Pose) -> Vec<bool> {
        const N: [usize; 3] = [8, 10, 4];
        let (c, h) = closing;
        let object_from_world = self.world_from_object.inverse();
        let mut counts = vec![0usize; self.hulls.len()];
        for i in 0..N[0] {
            for j in 0..N[1] {
                for k in 0..N[2] {
                    let f = Vec3::new(
                        (i as f32 + 0.5) / N[0] as f32,
                        (j as f32 + 0.5) / N[1] as f32,
                        (k as f32 + 0.5) / N[2] as f32,
                    );
                    let p_world = world_from_gripper.transform_point(c - h + 2.0 * h * f);
                    let p = object_from_world.transform_point(p_world);
                    let inside: Vec<usize> = (0..self.hulls.len())
                        .filter(|&n| self.hulls[n].contains_point(&Pose::IDENTITY, p))
                        .collect();
                    if !inside.is_empty() && !self.scene.contains(p_world) {
                        for n in inside {
                            counts[n] += 1;
                        }
                    }
                }
            }
        }
        let limit = (PHANTOM_SHARE * (N[0] * N[1] * N[2]) as f32).ceil() as usize;
        counts.into_iter().map(|n| n >= limit.max(1)).collect()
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

/// The polygon of triangle `tri` inside the box `[lo, hi]` (Sutherland–Hodgman against its
/// six planes): its corners, none if the triangle misses the box.
pub fn clip_to_box(tri: &[Vec3; 3], lo: Vec3, hi: Vec3) -> Vec<Vec3> {
    let mut poly: Vec<Vec3> = tri.to_vec();
    for axis in 0..3 {
        for (bound, keep_below) in [(lo[axis], false), (hi[axis], true)] {
            if poly.is_empty() {
                return poly;
            }
            let inside = |p: &Vec3| {
                if keep_below {
                    p[axis] <= bound
                } else {
                    p[axis] >= bound
                }
            };
            let mut out = Vec::with_capacity(poly.len() + 1);
            for k in 0..poly.len() {
                let a = poly[k];
                let b = poly[(k + 1) % poly.len()];
                let (ia, ib) = (inside(&a), inside(&b));
                if ia {
                    out.push(a);
                }
                if ia != ib {
                    let t = (bound - a[axis]) / (b[axis] - a[axis]);
                    out.push(a + (b - a) * t);
                }
            }
            poly = out;
        }
    }
    poly
}

/// Directions whose extreme points stand in for a convex part's hull.
const SUPPORT_DIRECTIONS: usize = 64;

/// The convex polyhedron around `points` (metres) as rapier collides with it; `None` when
/// they span no volume.
///
/// Built on [`graspmatch_geometry::hull`], not on parry's own quickhull: that one (f32) left
/// vertices outside faces of its own polyhedron on 148 of 165 objects' parts, by up to
/// 5 cm, and rapier clips contact manifolds against those faces.
///
/// Slivers are removed first: parry recomputes each triangle's normal in f32, and for a
/// triangle a few nanometres wide (three nearly collinear points on a rim) that normal is
/// off by degrees, which put a mug's vertex 0.4 mm outside the sliver's face. The middle
/// point of each triangle narrower than [`SLIVER_M`] is dropped and the hull retaken; the
/// part shrinks by less than that width.
pub fn convex_part(points: &[Vec3]) -> Option<SharedShape> {
    let mut points = points.to_vec();
    loop {
        let hull = graspmatch_geometry::hull::convex_hull(&points)?;
        let mut middles: Vec<u32> = hull
            .triangles
            .iter()
            .filter_map(|&t| {
                let [a, b, c] = t.map(|i| hull.vertices[i as usize]);
                let twice_area = (b - a).cross(c - a).length();
                // The corner facing the longest side is the one near the others' line.
                let (side, opposite) = [((c - b).length(), t[0]), ((a - c).length(), t[1])]
                    .into_iter()
                    .fold(
                        ((b - a).length(), t[2]),
                        |m, x| if x.0 > m.0 { x } else { m },
                    );
                (twice_area < f64::from(SLIVER_M) * side).then_some(opposite)
            })
            .collect();
        if middles.is_empty() {
            let vertices = hull.vertices.iter().map(|v| v.as_vec3()).collect();
            return SharedShape::convex_mesh(vertices, &hull.triangles);
        }
        middles.sort_unstable();
        middles.dedup();
        // The hull's vertices stand for input points to within the joggle: keep the rest.
        points = hull
            .vertices
            .iter()
            .enumerate()
            .filter(|(i, _)| middles.binary_search(&(*i as u32)).is_err())
            .map(|(_, v)| v.as_vec3())
            .collect();
    }
}

/// The least width of a convex part's triangle, metres (see [`convex_part`]).
pub const SLIVER_M: f32 = 1e-6;

/// The extreme points of `points` along 64 directions spread evenly
/// over the sphere (a Fibonacci lattice), without repeats. Their hull lies inside the hull
/// of `points` and touches it at every one of them: never proud of the surface, and with a
/// few dozen vertices instead of the hundreds a part of a dense scan has, which is what
/// contact generation costs (a part with 400 vertices made a trial four times slower).
pub fn support_points(points: &[Vec3]) -> Vec<Vec3> {
    if points.len() <= SUPPORT_DIRECTIONS {
        return points.to_vec();
    }
    // Directions spread evenly in the part's own bounding box, not in the world: a flat
    // part would otherwise get most of its points on its two big faces.
    let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    for &p in points {
        lo = lo.min(p);
        hi = hi.max(p);
    }
    let scale = (0.5 * (hi - lo)).max(Vec3::splat(1e-9));
    let golden = std::f32::consts::PI * (3.0 - 5f32.sqrt());
    let mut chosen: Vec<usize> = (0..SUPPORT_DIRECTIONS)
        .filter_map(|i| {
            let z = 1.0 - 2.0 * (i as f32 + 0.5) / SUPPORT_DIRECTIONS as f32;
            let r = (1.0 - z * z).max(0.0).sqrt();
            let a = golden * i as f32;
            // A normal in the box-normalised space is d / scale in the original one.
            let d = Vec3::new(r * a.cos(), r * a.sin(), z) / scale;
            (0..points.len()).max_by(|&x, &y| points[x].dot(d).total_cmp(&points[y].dot(d)))
        })
        .collect();
    chosen.sort_unstable();
    chosen.dedup();
    chosen.into_iter().map(|i| points[i]).collect()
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
