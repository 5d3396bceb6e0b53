//! The sensor-input flags shared by `evaluate`, `grid` and `plan`, and loading them.

use std::path::PathBuf;

use anyhow::{Context, bail};
use clap::Args;
use glam::Vec3;
use graspmatch_sensor::io::{read_cloud, read_depth_png, read_intrinsics, read_pose};
use graspmatch_sensor::{Observations, View};

/// Sensor input: point clouds, or depth images with their intrinsics and camera poses.
#[derive(Debug, Args, Clone)]
pub struct SensorArgs {
    /// A point cloud (PCD or PLY), in the grasps' frame; repeat for several views.
    #[arg(long)]
    pub cloud: Vec<PathBuf>,
    /// The sensor origin `x,y,z` for clouds whose file has no VIEWPOINT (one for all, or
    /// one per cloud in order).
    #[arg(long, value_parser = parse_vec3)]
    pub viewpoint: Vec<Vec3>,
    /// A 16-bit depth PNG; repeat with --intrinsics and --camera-pose for several views.
    #[arg(long)]
    pub depth: Vec<PathBuf>,
    /// Intrinsics JSON of the depth image at the same position.
    #[arg(long)]
    pub intrinsics: Vec<PathBuf>,
    /// Camera pose JSON (optical frame in the grasps' frame) of the depth image at the same
    /// position.
    #[arg(long)]
    pub camera_pose: Vec<PathBuf>,
    /// Metres per depth unit (0.001: millimetres).
    #[arg(long, default_value_t = 0.001)]
    pub depth_scale: f32,
}

/// Parses `x,y,z` (for clap).
pub fn parse_vec3_arg(s: &str) -> Result<Vec3, String> {
    parse_vec3(s)
}

fn parse_vec3(s: &str) -> Result<Vec3, String> {
    let v: Vec<f32> = s
        .split(',')
        .map(|x| x.trim().parse::<f32>().map_err(|e| format!("'{s}': {e}")))
        .collect::<Result<_, _>>()?;
    match v.as_slice() {
        [x, y, z] if v.iter().all(|c| c.is_finite()) => Ok(Vec3::new(*x, *y, *z)),
        _ => Err(format!("'{s}' is not three finite numbers x,y,z")),
    }
}

impl SensorArgs {
    /// Reads every file and prepares the views.
    pub fn load(&self) -> anyhow::Result<Observations> {
        if self.cloud.is_empty() && self.depth.is_empty() {
            bail!(
                "no sensor input: give --cloud FILE or --depth PNG --intrinsics JSON --camera-pose JSON"
            );
        }
        if self.depth.len() != self.intrinsics.len() || self.depth.len() != self.camera_pose.len() {
            bail!(
                "each --depth needs one --intrinsics and one --camera-pose (got {}, {} and {})",
                self.depth.len(),
                self.intrinsics.len(),
                self.camera_pose.len()
            );
        }
        if self.viewpoint.len() > 1 && self.viewpoint.len() != self.cloud.len() {
            bail!(
                "give one --viewpoint for all clouds or one per cloud ({} clouds, {} viewpoints)",
                self.cloud.len(),
                self.viewpoint.len()
            );
        }
        let mut views = Vec::new();
        for (i, path) in self.cloud.iter().enumerate() {
            let c = read_cloud(path)?;
            let origin = match (
                self.viewpoint.get(i).or(self.viewpoint.first()),
                c.viewpoint,
            ) {
                (Some(v), _) => *v,
                (None, Some(vp)) => vp.translation,
                (None, None) => bail!(
                    "{}: the file has no VIEWPOINT: give --viewpoint x,y,z",
                    path.display()
                ),
            };
            if c.skipped > 0 {
                tracing::info!(file = %path.display(), skipped = c.skipped, "non-finite points skipped");
            }
            views.push(View::Cloud {
                points: c.points,
                origin,
            });
        }
        for ((d, i), p) in self
            .depth
            .iter()
            .zip(&self.intrinsics)
            .zip(&self.camera_pose)
        {
            let intrinsics = read_intrinsics(i)?;
            let image = read_depth_png(d, &intrinsics, self.depth_scale)?;
            let world_from_camera = read_pose(p)?;
            if image.depth_m.iter().all(|&x| x <= 0.0) {
                bail!("{}: the depth image has no return", d.display());
            }
            views.push(View::Depth {
                image,
                world_from_camera,
            });
        }
        Observations::new(views).context("sensor input")
    }
}
