//! `graspmatch-ros2 bench`: from a 640×480 PointCloud2 arriving (CDR bytes, as DDS hands
//! them over) to a plan answer, with the message handling and the plan timed apart.

use std::path::{Path, PathBuf};
use std::time::Instant;

use byteorder::LittleEndian;
use graspmatch_core::{GridDatabase, GridSpec, Gripper};
use graspmatch_sensor::{PoseJson, View};

use crate::msgs::{Header, PlanGraspsRequest, PointCloud2, PointField};
use crate::node::{GraspNode, NodeError};
use crate::params::NodeParams;

/// What the benchmark measured, milliseconds.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct BenchFigures {
    /// Points in the cloud (640 × 480, NaN where the camera saw nothing).
    pub points: usize,
    /// Bytes of the CDR message.
    pub message_bytes: usize,
    /// Database grids.
    pub db_grids: usize,
    /// CDR bytes to the message struct.
    pub ms_deserialise: f64,
    /// The message to a view in the planning frame (points decoded and moved).
    pub ms_view: f64,
    /// Message handling: the two above.
    pub ms_message: f64,
    /// The view prepared for ray tracing (its range image and index; `graspmatch plan`
    /// does the same with a cloud it reads).
    pub ms_prepare: f64,
    /// The plan (as `graspmatch plan` computes it).
    pub ms_plan: f64,
    /// Grasps returned.
    pub grasps: usize,
}

/// The benchmark scene's depth view as an organised PointCloud2 in the camera's optical
/// frame (x, y, z float32 and 4 bytes of padding a point, NaN for no return), and the
/// camera's pose in the world.
pub fn scene_cloud() -> Result<(PointCloud2, graspmatch_geometry::Pose), NodeError> {
    let scene = graspmatch_eval::scenes::tabletop(1)
        .map_err(|e| NodeError::Dds(format!("bench scene: {e}")))?;
    let View::Depth {
        image,
        world_from_camera,
    } = &scene.view
    else {
        return Err(NodeError::Dds("bench scene: not a depth view".into()));
    };
    let i = image.intrinsics;
    let step = 16usize;
    let mut data = Vec::with_capacity((i.width * i.height) as usize * step);
    for v in 0..i.height {
        for u in 0..i.width {
            let d = image.at(u, v);
            let p = if d > 0.0 {
                [
                    (u as f32 - i.cx) / i.fx * d,
                    (v as f32 - i.cy) / i.fy * d,
                    d,
                ]
            } else {
                [f32::NAN; 3]
            };
            for c in p {
                data.extend_from_slice(&c.to_le_bytes());
            }
            data.extend_from_slice(&[0; 4]);
        }
    }
    let field = |name: &str, offset| PointField {
        name: name.into(),
        offset,
        datatype: PointField::FLOAT32,
        count: 1,
    };
    Ok((
        PointCloud2 {
            header: Header {
                frame_id: "camera_depth_optical_frame".into(),
                ..Header::default()
            },
            height: i.height,
            width: i.width,
            fields: vec![field("x", 0), field("y", 4), field("z", 8)],
            is_bigendian: false,
            point_step: step as u32,
            row_step: step as u32 * i.width,
            data,
            is_dense: false,
        },
        *world_from_camera,
    ))
}

/// A database of `count` synthetic grids (the paper's grid, the PR2 gripper) at `path`.
pub fn synthetic_db(path: &Path, count: usize) -> Result<(), NodeError> {
    let spec = GridSpec::zhang2011();
    let mut db = GridDatabase::new(spec.clone());
    for (p, label) in graspmatch_core::synth::database_pyramids(&spec, &Gripper::pr2(), count, 1) {
        db.push(&p, label)?;
    }
    let entries = vec![graspmatch_db::EntryMeta::default(); db.len()];
    let mut meta = graspmatch_db::DbMetadata::new(spec, Gripper::pr2());
    meta.sources
        .push(graspmatch_db::SourceMesh::synthetic("synthetic"));
    graspmatch_db::write(path, &db, &entries, &meta).map_err(|e| NodeError::Pipeline(e.into()))?;
    Ok(())
}

/// Runs the benchmark on `db` (else on `db_grids` synthetic grids in a temporary file)
/// with `candidates` plan candidates.
pub fn run(
    db: Option<PathBuf>,
    db_grids: usize,
    candidates: usize,
) -> Result<BenchFigures, NodeError> {
    let (cloud, world_from_camera) = scene_cloud()?;
    let tmp =
        std::env::temp_dir().join(format!("graspmatch-ros2-bench-{}.gmdb", std::process::id()));
    let path = match db {
        Some(p) => p,
        None => {
            synthetic_db(&tmp, db_grids.max(1))?;
            tmp.clone()
        }
    };
    let j = PoseJson::from_pose(&world_from_camera);
    let params = NodeParams {
        database: Some(path),
        sensor_pose: Some([
            j.position[0],
            j.position[1],
            j.position[2],
            j.orientation[0],
            j.orientation[1],
            j.orientation[2],
            j.orientation[3],
        ]),
        candidates,
        ..NodeParams::default()
    };
    let mut node = GraspNode::new(params)?;
    let bytes = cdr_encoding::to_vec::<PointCloud2, LittleEndian>(&cloud)
        .map_err(|e| NodeError::Dds(format!("CDR: {e}")))?;
    let t = Instant::now();
    let (msg, _) = cdr_encoding::from_bytes::<PointCloud2, LittleEndian>(&bytes)
        .map_err(|e| NodeError::Dds(format!("CDR: {e}")))?;
    let ms_deserialise = t.elapsed().as_secs_f64() * 1e3;
    let t = Instant::now();
    let view = node
        .cloud_view(&msg)
        .map_err(|e| NodeError::Dds(e.to_string()))?;
    let ms_view = t.elapsed().as_secs_f64() * 1e3;
    let points = match &view {
        View::Cloud { points, .. } => points.len(),
        View::Depth { .. } => 0,
    };
    let t = Instant::now();
    node.push_view(msg.header.stamp, view)
        .map_err(|e| NodeError::Dds(e.to_string()))?;
    let ms_prepare = t.elapsed().as_secs_f64() * 1e3;
    let t = Instant::now();
    let resp = node.plan(&PlanGraspsRequest {
        cluster: -1,
        ..PlanGraspsRequest::default()
    });
    let ms_plan = t.elapsed().as_secs_f64() * 1e3;
    let _ = std::fs::remove_file(&tmp);
    if !resp.success {
        return Err(NodeError::Dds(format!("bench plan: {}", resp.message)));
    }
    Ok(BenchFigures {
        points,
        message_bytes: bytes.len(),
        db_grids: node.evaluator().database().len(),
        ms_deserialise,
        ms_view,
        ms_message: ms_deserialise + ms_view,
        ms_prepare,
        ms_plan,
        grasps: resp.grasps.len(),
    })
}
