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
    /// The sensor origin `x,y,z` (the cloud's units) for clouds whose file has no VIEWPOINT (one for all, or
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
    /// Metres per cloud unit (0.001 for clouds in millimetres): applied to the points and
    /// their viewpoint.
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    pub cloud_scale: f32,
}

impl SensorArgs {
    /// Every file these flags name (clouds, depth images, intrinsics, camera poses).
    pub fn files(&self) -> Vec<PathBuf> {
        [
            &self.cloud,
            &self.depth,
            &self.intrinsics,
            &self.camera_pose,
        ]
        .into_iter()
        .flatten()
        .cloned()
        .collect()
    }
}

/// Refuses each of `outputs` that is one of `inputs` (outputs are renamed over their path,
/// which would replace the input), before anything is read.
pub fn refuse_outputs_over_inputs(
    outputs: &[Option<&std::path::Path>],
    inputs: &[PathBuf],
) -> anyhow::Result<()> {
    for out in outputs.iter().flatten() {
        graspmatch_pipeline::build::refuse_overwriting_input(out, inputs)?;
    }
    Ok(())
}

/// Clouds whose points span more than this (metres, bounding-box diagonal) are refused: no
/// depth camera sees 50 m, but a tabletop in millimetres spans about 1,000 "metres".
const CLOUD_SPAN_MAX_M: f32 = 50.0;
/// ...and less than this: a cloud in kilometres, or a single point.
const CLOUD_SPAN_MIN_M: f32 = 0.005;

/// Refuses a cloud whose extent is implausible for a depth camera in metres, saying which
/// unit it looks like.
fn check_span(path: &std::path::Path, points: &[Vec3], scale: f32) -> anyhow::Result<()> {
    let (lo, hi) = points.iter().fold(
        (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
        |(lo, hi), p| (lo.min(*p), hi.max(*p)),
    );
    let span = (hi - lo).length();
    if span > CLOUD_SPAN_MAX_M {
        bail!(
            "{}: the points span {span:.0} m (with --cloud-scale {scale}): is the cloud in millimetres? use --cloud-scale 0.001",
            path.display()
        );
    }
    if points.len() > 1 && span < CLOUD_SPAN_MIN_M {
        bail!(
            "{}: the points span {:.2} mm (with --cloud-scale {scale}): is the cloud in another unit? set --cloud-scale to metres per unit",
            path.display(),
            span * 1e3
        );
    }
    Ok(())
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
        if !(self.cloud_scale.is_finite() && self.cloud_scale > 0.0) {
            bail!("--cloud-scale must be positive, got {}", self.cloud_scale);
        }
        let k = self.cloud_scale;
        let mut views = Vec::new();
        for (i, path) in self.cloud.iter().enumerate() {
            let mut c = read_cloud(path)?;
            if k != 1.0 {
                for p in &mut c.points {
                    *p *= k;
                }
            }
            check_span(path, &c.points, k)?;
            let origin = match (
                self.viewpoint.get(i).or(self.viewpoint.first()),
                c.viewpoint,
            ) {
                (Some(v), _) => *v * k,
                (None, Some(vp)) => vp.translation * k,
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
