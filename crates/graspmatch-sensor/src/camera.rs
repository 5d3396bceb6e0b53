//! Pinhole cameras, depth images and poses as `INTERFACE.md` writes them.

use glam::{Quat, Vec3};
use graspmatch_geometry::Pose;
use serde::{Deserialize, Serialize};

use crate::error::SensorError;

/// Pinhole intrinsics, no distortion: pixel `(u, v)` of a point `(x, y, z)` in the camera's
/// optical frame (`+z` forward, `+x` right, `+y` down) is `(fx x/z + cx, fy y/z + cy)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Intrinsics {
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Focal length along x, pixels.
    pub fx: f32,
    /// Focal length along y, pixels.
    pub fy: f32,
    /// Principal point x, pixels.
    pub cx: f32,
    /// Principal point y, pixels.
    pub cy: f32,
}

impl Intrinsics {
    /// A 640 × 480 camera with a 58° horizontal field of view (a Kinect-class sensor).
    pub fn vga() -> Self {
        let fx = 320.0 / (29.0f32.to_radians()).tan();
        Self {
            width: 640,
            height: 480,
            fx,
            fy: fx,
            cx: 319.5,
            cy: 239.5,
        }
    }

    /// Checks sizes (1 to 16384 pixels a side) and finite, positive focal lengths.
    pub fn validate(&self) -> Result<(), SensorError> {
        let ok = (1..=16384).contains(&self.width)
            && (1..=16384).contains(&self.height)
            && [self.fx, self.fy].iter().all(|f| f.is_finite() && *f > 0.0)
            && [self.cx, self.cy].iter().all(|c| c.is_finite());
        if ok {
            Ok(())
        } else {
            Err(SensorError::Invalid(format!(
                "intrinsics {self:?} are not a camera (sizes 1..16384, fx, fy > 0, all finite)"
            )))
        }
    }

    /// The unit ray direction through the centre of pixel `(u, v)`, optical frame.
    pub fn ray(&self, u: u32, v: u32) -> Vec3 {
        Vec3::new(
            (u as f32 + 0.5 - self.cx) / self.fx,
            (v as f32 + 0.5 - self.cy) / self.fy,
            1.0,
        )
        .normalize()
    }

    /// The pixel holding optical-frame point `p`, if it is in front of the camera and in
    /// the image.
    pub fn pixel(&self, p: Vec3) -> Option<(u32, u32)> {
        if p.z <= 0.0 {
            return None;
        }
        let u = self.fx * p.x / p.z + self.cx;
        let v = self.fy * p.y / p.z + self.cy;
        if u >= 0.0 && v >= 0.0 && u < self.width as f32 && v < self.height as f32 {
            Some((u as u32, v as u32))
        } else {
            None
        }
    }
}

/// A depth image: depth along the optical axis, metres, row-major; 0 is "no return".
#[derive(Debug, Clone, PartialEq)]
pub struct DepthImage {
    /// The camera.
    pub intrinsics: Intrinsics,
    /// `width × height` depths, metres (0 = no return).
    pub depth_m: Vec<f32>,
}

impl DepthImage {
    /// Depth at pixel `(u, v)`, metres (0 for no return).
    #[inline]
    pub fn at(&self, u: u32, v: u32) -> f32 {
        self.depth_m[(v * self.intrinsics.width + u) as usize]
    }

    /// The optical-frame point of pixel `(u, v)` at its depth, if it has a return.
    pub fn point(&self, u: u32, v: u32) -> Option<Vec3> {
        let d = self.at(u, v);
        (d > 0.0 && d.is_finite()).then(|| {
            let i = &self.intrinsics;
            Vec3::new(
                (u as f32 + 0.5 - i.cx) / i.fx * d,
                (v as f32 + 0.5 - i.cy) / i.fy * d,
                d,
            )
        })
    }
}

/// A pose as `INTERFACE.md` writes it: `{"position": [x, y, z], "orientation": [x, y, z, w]}`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PoseJson {
    /// Position, metres.
    pub position: [f64; 3],
    /// Unit quaternion `[x, y, z, w]`.
    pub orientation: [f64; 4],
}

impl PoseJson {
    /// The pose, after the interface's checks: finite values, a quaternion whose norm is
    /// within 1e-3 of 1 (then normalised).
    pub fn to_pose(&self) -> Result<Pose, String> {
        if self
            .position
            .iter()
            .chain(&self.orientation)
            .any(|x| !x.is_finite())
        {
            return Err("non-finite number in a pose".into());
        }
        // Poses are f32 inside: a number finite in f64 but not in f32 (1e39) would become
        // infinite, and beyond 10 km from the origin f32 resolves a millimetre no more.
        if let Some(x) = self.position.iter().find(|x| x.abs() > 1.0e4) {
            return Err(format!(
                "position coordinate {x} is out of range (more than 10 km from the origin)"
            ));
        }
        let q = self.orientation;
        let norm = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
        if (norm - 1.0).abs() > 1e-3 {
            return Err(format!(
                "orientation {q:?} is not a unit quaternion (norm {norm:.4})"
            ));
        }
        // A quaternion already unit to f32 precision passes through unchanged, so that
        // poses written by graspmatch read back bit for bit.
        let scale = if (norm - 1.0).abs() < 1e-6 { 1.0 } else { norm };
        let q = Quat::from_xyzw(
            (q[0] / scale) as f32,
            (q[1] / scale) as f32,
            (q[2] / scale) as f32,
            (q[3] / scale) as f32,
        );
        Ok(Pose::from_parts(
            Vec3::new(
                self.position[0] as f32,
                self.position[1] as f32,
                self.position[2] as f32,
            ),
            q,
        ))
    }

    /// The JSON form of `pose`.
    pub fn from_pose(pose: &Pose) -> Self {
        let t = pose.translation;
        let q = pose.rotation;
        Self {
            position: [t.x as f64, t.y as f64, t.z as f64],
            orientation: [q.x as f64, q.y as f64, q.z as f64, q.w as f64],
        }
    }
}

/// A camera looking from `eye` at `target`, image "up" towards world `+z` where possible:
/// the pose of its optical frame in the world.
pub fn look_at(eye: Vec3, target: Vec3) -> Pose {
    let z = (target - eye).normalize_or(Vec3::X);
    let up = if z.cross(Vec3::Z).length_squared() < 1e-6 {
        Vec3::Y
    } else {
        Vec3::Z
    };
    let x = z.cross(up).normalize(); // right
    let y = z.cross(x); // down
    Pose::from_parts(
        eye,
        Quat::from_mat3(&glam::Mat3::from_cols(x, y, z)).normalize(),
    )
}
