//! Pictures of a scene with planned grasps: the observed points seen through a pinhole
//! from near the sensor, shaded by height, and each grasp's open gripper (fingers and palm)
//! drawn as a wire box on top, the first in green, the others in orange.

use crate::{Rgb, RgbImage};
use graspmatch_core::Gripper;

use crate::{cross, dot, normalise, put};

/// A grasp to draw: the gripper frame's origin and axes in the world, metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GraspFrame {
    /// The grasp centre.
    pub origin: [f32; 3],
    /// The approach axis (`+x`), unit.
    pub x: [f32; 3],
    /// The closing axis (`+y`), unit.
    pub y: [f32; 3],
    /// `x × y`, unit.
    pub z: [f32; 3],
}

/// Where the picture is taken from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SceneCamera {
    /// The eye, world frame, metres.
    pub eye: [f32; 3],
    /// The point looked at.
    pub target: [f32; 3],
    /// Horizontal field of view, radians.
    pub fov_rad: f32,
    /// Image width and height, pixels.
    pub size_px: u32,
}

const BEST: Rgb = Rgb([20, 150, 50]);
const OTHER: Rgb = Rgb([230, 140, 20]);

struct Pinhole {
    eye: [f32; 3],
    right: [f32; 3],
    down: [f32; 3],
    forward: [f32; 3],
    f: f32,
    c: f32,
}

impl Pinhole {
    fn new(cam: &SceneCamera) -> Self {
        let forward = normalise(std::array::from_fn(|i| cam.target[i] - cam.eye[i]));
        // World +z is up; a camera looking straight down takes +y as up instead.
        let up0 = if forward[2].abs() > 0.99 {
            [0.0, 1.0, 0.0]
        } else {
            [0.0, 0.0, 1.0]
        };
        let right = normalise(cross(forward, up0));
        let down = cross(forward, right);
        let size = cam.size_px.max(16) as f32;
        Self {
            eye: cam.eye,
            right,
            down,
            forward,
            f: 0.5 * size / (0.5 * cam.fov_rad.clamp(0.1, 3.0)).tan(),
            c: 0.5 * size,
        }
    }

    /// Pixel and depth of `p`, if it is in front of the camera.
    fn project(&self, p: [f32; 3]) -> Option<([f32; 2], f32)> {
        let d: [f32; 3] = std::array::from_fn(|i| p[i] - self.eye[i]);
        let z = dot(d, self.forward);
        (z > 1e-3).then(|| {
            (
                [
                    self.c + self.f * dot(d, self.right) / z,
                    self.c + self.f * dot(d, self.down) / z,
                ],
                z,
            )
        })
    }
}

/// Renders `points` (world frame) and `grasps` (best first) for `gripper` from `camera`.
pub fn render_scene(
    points: &[[f32; 3]],
    grasps: &[GraspFrame],
    gripper: &Gripper,
    camera: &SceneCamera,
) -> RgbImage {
    let size = camera.size_px.max(16);
    let mut img = RgbImage::from_pixel(size, size, Rgb([255, 255, 255]));
    let cam = Pinhole::new(camera);
    let (lo, hi) = points
        .iter()
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), p| {
            (a.min(p[2]), b.max(p[2]))
        });
    let span = (hi - lo).max(1e-6);
    // Nearest point per pixel wins (a z-buffer), splatted 2 × 2.
    let mut depth = vec![f32::INFINITY; (size * size) as usize];
    for p in points {
        let Some((px, z)) = cam.project(*p) else {
            continue;
        };
        let t = ((p[2] - lo) / span).clamp(0.0, 1.0);
        // Low (the table) pale grey, high dark blue-grey; nearer is brighter.
        let shade = (1.0 - 0.25 * ((z - 0.2) / 1.0).clamp(0.0, 1.0)).clamp(0.5, 1.0);
        let rgb = [
            (200.0 - 150.0 * t) * shade,
            (200.0 - 120.0 * t) * shade,
            (205.0 - 60.0 * t) * shade,
        ];
        let colour = Rgb(rgb.map(|v| v.clamp(0.0, 255.0) as u8));
        for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
            let (x, y) = (px[0].floor() as i64 + dx, px[1].floor() as i64 + dy);
            if x < 0 || y < 0 || x >= size as i64 || y >= size as i64 {
                continue;
            }
            let i = (y as u32 * size + x as u32) as usize;
            if z < depth[i] {
                depth[i] = z;
                img.put_pixel(x as u32, y as u32, colour);
            }
        }
    }
    let boxes = gripper.boxes();
    // The others first, so that the best is drawn over them.
    for (k, g) in grasps.iter().enumerate().rev() {
        let colour = if k == 0 { BEST } else { OTHER };
        for b in [boxes.fingers[0], boxes.fingers[1], boxes.palm] {
            let corner = |i: usize| {
                let l = [
                    if i & 1 == 0 { b.min[0] } else { b.max[0] },
                    if i & 2 == 0 { b.min[1] } else { b.max[1] },
                    if i & 4 == 0 { b.min[2] } else { b.max[2] },
                ];
                std::array::from_fn(|a| g.origin[a] + g.x[a] * l[0] + g.y[a] * l[1] + g.z[a] * l[2])
            };
            for a in 0..8usize {
                for bit in [1usize, 2, 4] {
                    if a & bit == 0
                        && let (Some((p, _)), Some((q, _))) =
                            (cam.project(corner(a)), cam.project(corner(a | bit)))
                    {
                        thick_line(&mut img, p, q, colour);
                    }
                }
            }
        }
    }
    img
}

fn thick_line(img: &mut RgbImage, a: [f32; 2], b: [f32; 2], c: Rgb) {
    let steps = ((b[0] - a[0]).abs().max((b[1] - a[1]).abs()).ceil() as usize).clamp(1, 1 << 14);
    for s in 0..=steps {
        let t = s as f32 / steps as f32;
        let x = (a[0] + t * (b[0] - a[0])).round() as i64;
        let y = (a[1] + t * (b[1] - a[1])).round() as i64;
        for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
            put(img, x + dx, y + dy, c);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn points_and_the_best_grasp_show_where_they_project() {
        let cam = SceneCamera {
            eye: [0.0, -0.5, 0.5],
            target: [0.0, 0.0, 0.0],
            fov_rad: 0.8,
            size_px: 200,
        };
        let points: Vec<[f32; 3]> = (0..400)
            .map(|i| {
                [
                    (i % 20) as f32 * 0.005 - 0.05,
                    (i / 20) as f32 * 0.005 - 0.05,
                    0.0,
                ]
            })
            .collect();
        let grasp = GraspFrame {
            origin: [0.0, 0.0, 0.05],
            x: [0.0, 0.0, -1.0],
            y: [0.0, 1.0, 0.0],
            z: [-1.0, 0.0, 0.0],
        };
        let img = render_scene(&points, &[grasp], &Gripper::pr2(), &cam);
        // The target is the image centre and holds a point.
        assert_ne!(img.get_pixel(100, 100), Some(Rgb([255, 255, 255])));
        assert!(img.pixels().any(|p| p == BEST));
        assert!(!img.pixels().any(|p| p == OTHER));
        // Nothing behind the camera is drawn.
        let behind = render_scene(&[[0.0, -1.0, 1.0]], &[], &Gripper::pr2(), &cam);
        assert!(behind.pixels().all(|p| p == Rgb([255, 255, 255])));
    }
}
