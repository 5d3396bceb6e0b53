//! A simulated depth camera: ray-cast meshes on a table from a pinhole camera, with a noise
//! model of a consumer depth sensor.

use glam::Vec3;
use graspmatch_geometry::scene::Scene;
use graspmatch_geometry::{GeometryError, Mesh, Pose};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::camera::{DepthImage, Intrinsics};

/// Farthest return the simulated sensor reports, metres.
pub const MAX_RANGE_M: f32 = 4.0;

/// How the simulated sensor errs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct NoiseModel {
    /// Standard deviation of the depth error at 1 m, metres; it grows with depth squared.
    pub sigma_at_1m_m: f32,
    /// Depths are rounded to multiples of this, metres (1 mm for a 16-bit PNG in mm).
    pub quantisation_m: f32,
    /// Probability that a pixel returns nothing.
    pub dropout: f32,
    /// Pixels next to a depth jump larger than this return nothing (the missing edges of
    /// stereo matching); `None` for a time-of-flight-like sensor.
    pub edge_jump_m: Option<f32>,
}

impl Default for NoiseModel {
    fn default() -> Self {
        Self::kinect()
    }
}

impl NoiseModel {
    /// No noise at all (exact depths, no dropouts).
    pub fn none() -> Self {
        Self {
            sigma_at_1m_m: 0.0,
            quantisation_m: 0.0,
            dropout: 0.0,
            edge_jump_m: None,
        }
    }

    /// A structured-light sensor of the Kinect class: 1.5 mm at 1 m, 1 mm steps, 1 %
    /// dropout, no edge loss.
    pub fn kinect() -> Self {
        Self {
            sigma_at_1m_m: 0.0015,
            quantisation_m: 0.001,
            dropout: 0.01,
            edge_jump_m: None,
        }
    }

    /// A stereo camera like the paper's: noisier, and blind along depth edges.
    pub fn stereo() -> Self {
        Self {
            sigma_at_1m_m: 0.004,
            quantisation_m: 0.001,
            dropout: 0.03,
            edge_jump_m: Some(0.02),
        }
    }
}

/// Objects (world frame) and an optional table top `z = plane_z`.
#[derive(Debug, Clone)]
pub struct SimScene {
    scene: Scene,
    plane_z: Option<f32>,
}

impl SimScene {
    /// A scene of `objects` (world frame) on the table `z = plane_z`, if any.
    pub fn new(objects: &[Mesh], plane_z: Option<f32>) -> Result<Self, GeometryError> {
        let mut all = Mesh {
            vertices: Vec::new(),
            triangles: Vec::new(),
        };
        for m in objects {
            let base = all.vertices.len() as u32;
            all.vertices.extend(&m.vertices);
            all.triangles
                .extend(m.triangles.iter().map(|t| t.map(|i| i + base)));
        }
        let all = Mesh::new(all.vertices, all.triangles)?;
        Ok(Self {
            scene: Scene::new(all, plane_z)?,
            plane_z,
        })
    }

    /// The objects as one scene (for ray casts and collision checks).
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// Distance along the unit ray to the first surface (object or table), if any.
    pub fn cast(&self, origin: Vec3, dir: Vec3) -> Option<f32> {
        let obj = self
            .scene
            .cast(origin, dir, MAX_RANGE_M)
            .map(|h| h.distance_m);
        let table = self.plane_z.and_then(|z| {
            (dir.z < -1e-9)
                .then(|| (z - origin.z) / dir.z)
                .filter(|t| *t > 0.0 && *t < MAX_RANGE_M)
        });
        match (obj, table) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        }
    }

    /// The depth image the camera at `world_from_camera` would return, with `noise`,
    /// reproducible from `seed`.
    pub fn render(
        &self,
        intrinsics: &Intrinsics,
        world_from_camera: &Pose,
        noise: &NoiseModel,
        seed: u64,
    ) -> DepthImage {
        let (w, h) = (intrinsics.width, intrinsics.height);
        let mut depth: Vec<f32> = (0..h)
            .into_par_iter()
            .flat_map_iter(|v| {
                (0..w).map(move |u| {
                    let ray = intrinsics.ray(u, v);
                    let dir = world_from_camera.transform_vector(ray);
                    self.cast(world_from_camera.translation, dir)
                        .map_or(0.0, |t| t * ray.z)
                })
            })
            .collect();
        if let Some(jump) = noise.edge_jump_m {
            let exact = depth.clone();
            for v in 0..h as usize {
                for u in 0..w as usize {
                    let d = exact[v * w as usize + u];
                    let mut edge = false;
                    for (du, dv) in [(1i64, 0i64), (-1, 0), (0, 1), (0, -1)] {
                        let (uu, vv) = (u as i64 + du, v as i64 + dv);
                        if uu >= 0 && vv >= 0 && (uu as u32) < w && (vv as u32) < h {
                            let e = exact[vv as usize * w as usize + uu as usize];
                            edge |= (e - d).abs() > jump;
                        }
                    }
                    if edge {
                        depth[v * w as usize + u] = 0.0;
                    }
                }
            }
        }
        depth
            .par_chunks_mut(w as usize)
            .enumerate()
            .for_each(|(v, row)| {
                let mut rng = ChaCha8Rng::seed_from_u64(
                    seed ^ (v as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15),
                );
                for d in row.iter_mut() {
                    if *d <= 0.0 {
                        continue;
                    }
                    if noise.dropout > 0.0 && rng.random::<f32>() < noise.dropout {
                        *d = 0.0;
                        continue;
                    }
                    if noise.sigma_at_1m_m > 0.0 {
                        *d += gaussian(&mut rng) * noise.sigma_at_1m_m * *d * *d;
                    }
                    if noise.quantisation_m > 0.0 {
                        *d = (*d / noise.quantisation_m).round() * noise.quantisation_m;
                    }
                    *d = d.max(0.0);
                }
            });
        DepthImage {
            intrinsics: *intrinsics,
            depth_m: depth,
        }
    }
}

/// A standard normal draw (Box–Muller).
fn gaussian(rng: &mut impl rand::Rng) -> f32 {
    let u1: f32 = rng.random_range(f32::MIN_POSITIVE..1.0);
    let u2: f32 = rng.random();
    (-2.0 * u1.ln()).sqrt() * (std::f32::consts::TAU * u2).cos()
}
