//! What the node does with each message and request, apart from DDS: the sensor views it
//! keeps (in the planning frame), the static transforms, and the answers of the plan and
//! evaluate services. [`crate::dds`] feeds it from the topics.

use std::collections::VecDeque;
use std::sync::Arc;

use glam::Vec3;
use graspmatch_db::Database;
use graspmatch_geometry::Pose;
use graspmatch_pipeline::{Evaluator, EvaluatorOptions, PlanOrPipeline, ScoreKind};
use graspmatch_plan::PlanError;
use graspmatch_sensor::{Intrinsics, Observations, View};

use crate::convert::{
    ConvertError, cloud_points, depth_image, intrinsics, pose_from_msg, pose_to_msg,
};
use crate::frames::Frames;
use crate::msgs::{
    CameraInfo, EvaluateGraspsRequest, EvaluateGraspsResponse, Header, Image, MarkerArray,
    PlanGraspsRequest, PlanGraspsResponse, PointCloud2, PoseArray, PoseStamped, ScoredGrasp,
    TfMessage, Time,
};
use crate::params::NodeParams;

/// Why the node cannot start.
#[derive(Debug, thiserror::Error)]
pub enum NodeError {
    /// A parameter.
    #[error(transparent)]
    Params(#[from] crate::params::ParamError),
    /// The database or the settings.
    #[error(transparent)]
    Pipeline(#[from] graspmatch_pipeline::PipelineError),
    /// The gripper named.
    #[error(transparent)]
    Core(#[from] graspmatch_core::CoreError),
    /// DDS.
    #[error("DDS: {0}")]
    Dds(String),
}

/// The grasp node's state.
pub struct GraspNode {
    params: NodeParams,
    evaluator: Evaluator,
    frames: Frames,
    views: VecDeque<(Time, View)>,
    observations: Option<Observations>,
    camera: Option<Intrinsics>,
}

impl GraspNode {
    /// Opens the database and checks the settings.
    pub fn new(params: NodeParams) -> Result<Self, NodeError> {
        let Some(path) = &params.database else {
            return Err(crate::params::ParamError(
                "parameter database is not set (the .gmdb to match against; `graspmatch db default` builds one)".into(),
            )
            .into());
        };
        let db = Database::open(path).map_err(graspmatch_pipeline::PipelineError::from)?;
        let config = params
            .preset
            .as_deref()
            .map(graspmatch_pipeline::settings::preset)
            .transpose()?;
        let score = params.score.as_deref().map(ScoreKind::parse).transpose()?;
        let gripper = params
            .gripper
            .as_deref()
            .map(graspmatch_pipeline::settings::load_gripper)
            .transpose()?;
        let evaluator = Evaluator::new(
            Arc::new(db),
            EvaluatorOptions {
                config,
                score,
                gripper,
                ..EvaluatorOptions::default()
            },
        )?;
        if let Some(p) = &params.sensor_pose {
            pose7(p)
                .map_err(|e| crate::params::ParamError(format!("parameter sensor_pose: {e}")))?;
        }
        Ok(Self {
            params,
            evaluator,
            frames: Frames::default(),
            views: VecDeque::new(),
            observations: None,
            camera: None,
        })
    }

    /// The parameters.
    pub fn params(&self) -> &NodeParams {
        &self.params
    }

    /// The evaluator (database, settings).
    pub fn evaluator(&self) -> &Evaluator {
        &self.evaluator
    }

    /// Views kept.
    pub fn view_count(&self) -> usize {
        self.views.len()
    }

    /// `frame`'s pose in the planning frame: from `/tf_static`, else the `sensor_pose`
    /// parameter.
    pub fn planning_from(&self, frame: &str) -> Result<Pose, ConvertError> {
        let planning = &self.params.planning_frame;
        match self.frames.lookup(planning, frame) {
            Ok(p) => Ok(p),
            Err(e) => match &self.params.sensor_pose {
                Some(p) => pose7(p),
                None => Err(e),
            },
        }
    }

    /// Takes the transforms of a `/tf_static` message; returns the ones refused.
    pub fn on_tf(&mut self, msg: &TfMessage) -> Vec<ConvertError> {
        self.frames.add_tf(msg).1
    }

    fn push(&mut self, stamp: Time, view: View) -> Result<(), ConvertError> {
        self.views.push_back((stamp, view));
        while self.views.len() > self.params.fuse_views.max(1) {
            self.views.pop_front();
        }
        let views = self.views.iter().map(|(_, v)| v.clone()).collect();
        self.observations =
            Some(Observations::new(views).map_err(|e| ConvertError(format!("sensor views: {e}")))?);
        Ok(())
    }

    /// A cloud as a view in the planning frame (its points moved there from the message's
    /// frame, the sensor origin with them), not yet kept.
    pub fn cloud_view(&self, msg: &PointCloud2) -> Result<View, ConvertError> {
        let c = cloud_points(msg)?;
        if c.points.is_empty() {
            return Err(ConvertError("PointCloud2 has no finite point".into()));
        }
        let frame = &msg.header.frame_id;
        if frame.trim_start_matches('/') == self.params.planning_frame
            || (frame.is_empty() && self.params.cloud_origin.is_some())
        {
            let Some(o) = self.params.cloud_origin else {
                return Err(ConvertError(format!(
                    "a PointCloud2 in the planning frame '{}' says nothing of where the sensor was: set the cloud_origin parameter",
                    self.params.planning_frame
                )));
            };
            return Ok(View::Cloud {
                points: c.points,
                origin: Vec3::new(o[0] as f32, o[1] as f32, o[2] as f32),
            });
        }
        let planning_from_sensor = self.planning_from(frame)?;
        Ok(View::Cloud {
            points: c
                .points
                .iter()
                .map(|p| planning_from_sensor.transform_point(*p))
                .collect(),
            origin: planning_from_sensor.translation,
        })
    }

    /// Keeps `view` as the newest (the oldest beyond `fuse_views` dropped) and prepares
    /// the views kept for extraction.
    pub fn push_view(&mut self, stamp: Time, view: View) -> Result<(), ConvertError> {
        self.push(stamp, view)
    }

    /// Takes a cloud as the newest view (in the planning frame); returns its point count.
    pub fn on_cloud(&mut self, msg: &PointCloud2) -> Result<usize, ConvertError> {
        let view = self.cloud_view(msg)?;
        let n = match &view {
            View::Cloud { points, .. } => points.len(),
            View::Depth { .. } => 0,
        };
        self.push(msg.header.stamp, view)?;
        Ok(n)
    }

    /// Takes the camera of the depth images.
    pub fn on_camera_info(&mut self, msg: &CameraInfo) -> Result<(), ConvertError> {
        self.camera = Some(intrinsics(msg)?);
        Ok(())
    }

    /// Takes a depth image as the newest view; returns its returns.
    pub fn on_depth(&mut self, msg: &Image) -> Result<usize, ConvertError> {
        let Some(camera) = &self.camera else {
            return Err(ConvertError(
                "a depth Image before any CameraInfo: waiting for the camera".into(),
            ));
        };
        let image = depth_image(msg, camera)?;
        let returns = image.depth_m.iter().filter(|&&d| d > 0.0).count();
        if returns == 0 {
            return Err(ConvertError("the depth Image has no return".into()));
        }
        let world_from_camera = self.planning_from(&msg.header.frame_id)?;
        self.push(
            msg.header.stamp,
            View::Depth {
                image,
                world_from_camera,
            },
        )?;
        Ok(returns)
    }

    fn header(&self) -> Header {
        Header {
            stamp: self.views.back().map(|(t, _)| *t).unwrap_or_default(),
            frame_id: self.params.planning_frame.clone(),
        }
    }

    fn scored(&self, header: &Header, pose: &Pose, r: Scored) -> ScoredGrasp {
        ScoredGrasp {
            pose: PoseStamped {
                header: header.clone(),
                pose: pose_to_msg(pose),
            },
            score: r.score,
            baseline: r.baseline,
            status: r.status,
            known_fraction: r.known_fraction,
            neighbours: r.neighbours,
        }
    }

    /// Answers a plan request on the views kept.
    pub fn plan(&self, req: &PlanGraspsRequest) -> PlanGraspsResponse {
        let fail = |message: String| PlanGraspsResponse {
            success: false,
            message,
            ..PlanGraspsResponse::default()
        };
        let Some(obs) = &self.observations else {
            return fail("no sensor view received yet".into());
        };
        let region = match req.region[..] {
            [] => None,
            [x0, y0, z0, x1, y1, z1]
                if req.region.iter().all(|v| v.is_finite()) && x0 <= x1 && y0 <= y1 && z0 <= z1 =>
            {
                Some([
                    [x0 as f32, y0 as f32, z0 as f32],
                    [x1 as f32, y1 as f32, z1 as f32],
                ])
            }
            _ => {
                return fail(
                    "region must be empty or xmin ymin zmin xmax ymax zmax with min <= max".into(),
                );
            }
        };
        let top = if req.top_k == 0 {
            self.params.top_k
        } else {
            req.top_k as usize
        };
        let candidates = if req.candidates == 0 {
            self.params.candidates
        } else {
            req.candidates as usize
        };
        let db = self.evaluator.database();
        let base = match graspmatch_pipeline::settings::plan_score_for_db(
            self.evaluator.asked_score(),
            db,
        )
        .and_then(|kind| graspmatch_pipeline::plan_params(db, kind, candidates, top))
        {
            Ok(p) => p,
            Err(e) => return fail(e.to_string()),
        };
        let params = graspmatch_plan::PlanParams {
            region,
            cluster: usize::try_from(req.cluster).ok(),
            seed: self.params.seed,
            min_score: self.params.min_score.unwrap_or(base.min_score),
            ..base
        };
        let plan = match self.evaluator.plan(obs, &params) {
            Ok(p) => p,
            Err(PlanOrPipeline::Plan(PlanError::NoGrasp(refusals))) => {
                let why: Vec<String> = refusals.iter().map(ToString::to_string).collect();
                return fail(format!("no grasp: {}", why.join("; ")));
            }
            Err(e) => return fail(e.to_string()),
        };
        let header = self.header();
        let grasps: Vec<ScoredGrasp> = plan
            .grasps
            .iter()
            .map(|g| {
                self.scored(
                    &header,
                    &g.pose,
                    Scored {
                        score: g.score,
                        baseline: g.baseline,
                        status: status_name(g.evaluation.status),
                        known_fraction: g.evaluation.known_fraction,
                        neighbours: g.evaluation.neighbours.len() as u32,
                    },
                )
            })
            .collect();
        PlanGraspsResponse {
            success: true,
            message: format!(
                "{} grasps from {} candidates on {} objects",
                grasps.len(),
                plan.scored,
                plan.clusters.len()
            ),
            poses: PoseArray {
                header,
                poses: grasps.iter().map(|g| g.pose.pose).collect(),
            },
            grasps,
        }
    }

    /// Answers an evaluate request on the views kept: every grasp (`grasps`, then
    /// `pose_array`'s) in the planning frame, scored.
    pub fn evaluate(&self, req: &EvaluateGraspsRequest) -> EvaluateGraspsResponse {
        let fail = |message: String| EvaluateGraspsResponse {
            success: false,
            message,
            results: Vec::new(),
        };
        let Some(obs) = &self.observations else {
            return fail("no sensor view received yet".into());
        };
        let mut poses = Vec::new();
        let stamped = req.grasps.iter().map(|g| (&g.header.frame_id, &g.pose));
        let arrayed = req
            .pose_array
            .poses
            .iter()
            .map(|p| (&req.pose_array.header.frame_id, p));
        for (i, (frame, pose)) in stamped.chain(arrayed).enumerate() {
            let p = match pose_from_msg(pose) {
                Ok(p) => p,
                Err(e) => return fail(format!("grasp {i}: {e}")),
            };
            let planning_from = if frame.is_empty()
                || frame.trim_start_matches('/') == self.params.planning_frame
            {
                Pose::IDENTITY
            } else {
                match self.frames.lookup(&self.params.planning_frame, frame) {
                    Ok(t) => t,
                    Err(e) => return fail(format!("grasp {i}: {e}")),
                }
            };
            poses.push(planning_from * p);
        }
        let results = match self.evaluator.evaluate(obs, &poses) {
            Ok(r) => r,
            Err(e) => return fail(e.to_string()),
        };
        let header = self.header();
        EvaluateGraspsResponse {
            success: true,
            message: format!("{} grasps scored", results.len()),
            results: poses
                .iter()
                .zip(results)
                .map(|(p, r)| {
                    self.scored(
                        &header,
                        p,
                        Scored {
                            score: r.score,
                            baseline: r.baseline,
                            status: status_name(r.status),
                            known_fraction: r.known_fraction,
                            neighbours: r.neighbours.len() as u32,
                        },
                    )
                })
                .collect(),
        }
    }

    /// RViz markers of a plan's grasps.
    pub fn markers(&self, resp: &PlanGraspsResponse) -> MarkerArray {
        let grasps: Vec<(Pose, f64)> = resp
            .grasps
            .iter()
            .filter_map(|g| pose_from_msg(&g.pose.pose).ok().map(|p| (p, g.score)))
            .collect();
        crate::markers::grasp_markers(
            &self.header(),
            &self.evaluator.database().metadata().gripper,
            &grasps,
        )
    }
}

struct Scored {
    score: f64,
    baseline: f64,
    status: String,
    known_fraction: f64,
    neighbours: u32,
}

/// The scores file's name of a status (`matched`, `no_match`, ...).
pub fn status_name(s: graspmatch_core::Status) -> String {
    serde_json::to_value(s)
        .ok()
        .and_then(|v| v.as_str().map(String::from))
        .unwrap_or_else(|| format!("{s:?}"))
}

/// `[x, y, z, qx, qy, qz, qw]` as a pose, with the interface's checks.
pub fn pose7(p: &[f64; 7]) -> Result<Pose, ConvertError> {
    graspmatch_sensor::PoseJson {
        position: [p[0], p[1], p[2]],
        orientation: [p[3], p[4], p[5], p[6]],
    }
    .to_pose()
    .map_err(ConvertError)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msgs::{Point, Quaternion};

    fn node(path: &std::path::Path, sensor_pose: Option<[f64; 7]>) -> GraspNode {
        GraspNode::new(NodeParams {
            database: Some(path.to_path_buf()),
            sensor_pose,
            fuse_views: 2,
            candidates: 60,
            top_k: 3,
            ..NodeParams::default()
        })
        .expect("node")
    }

    #[test]
    fn clouds_become_planning_frame_views_that_plan_and_evaluate_as_the_library_does() {
        let path = std::env::temp_dir().join(format!("gm-ros2-node-{}.gmdb", std::process::id()));
        crate::bench::synthetic_db(&path, 300).expect("db");
        let (cloud, world_from_camera) = crate::bench::scene_cloud().expect("scene");
        let j = graspmatch_sensor::PoseJson::from_pose(&world_from_camera);
        let pose7 = [
            j.position[0],
            j.position[1],
            j.position[2],
            j.orientation[0],
            j.orientation[1],
            j.orientation[2],
            j.orientation[3],
        ];
        let mut n = node(&path, Some(pose7));
        let none = n.plan(&PlanGraspsRequest::default());
        assert!(!none.success && none.message.contains("no sensor view"));
        let count = n.on_cloud(&cloud).expect("cloud");
        assert!(count > 100_000, "{count} points");
        // The library on the same view, made by hand: the camera-frame points moved into the
        // world by the camera's pose.
        let points: Vec<Vec3> = crate::convert::cloud_points(&cloud)
            .expect("points")
            .points
            .iter()
            .map(|p| world_from_camera.transform_point(*p))
            .collect();
        let obs = Observations::new(vec![View::Cloud {
            points,
            origin: world_from_camera.translation,
        }])
        .expect("obs");
        let plan = n.plan(&PlanGraspsRequest {
            cluster: -1,
            ..PlanGraspsRequest::default()
        });
        assert!(plan.success, "{}", plan.message);
        assert_eq!(plan.grasps.len(), 3);
        let poses: Vec<Pose> = plan
            .grasps
            .iter()
            .map(|g| pose_from_msg(&g.pose.pose).expect("pose"))
            .collect();
        let want = n.evaluator().evaluate(&obs, &poses).expect("library");
        let got = n.evaluate(&EvaluateGraspsRequest {
            grasps: plan.grasps.iter().map(|g| g.pose.clone()).collect(),
            ..EvaluateGraspsRequest::default()
        });
        assert!(got.success, "{}", got.message);
        for (g, w) in got.results.iter().zip(&want) {
            assert_eq!(g.score, w.score);
            assert_eq!(g.baseline, w.baseline);
            assert_eq!(g.status, status_name(w.status));
            assert_eq!(g.neighbours as usize, w.neighbours.len());
        }
        // Markers: the clearing one and one a grasp.
        assert_eq!(n.markers(&plan).markers.len(), 4);
        // Two views fused at most.
        n.on_cloud(&cloud).expect("again");
        n.on_cloud(&cloud).expect("again");
        assert_eq!(n.view_count(), 2);
        // A pose in an unknown frame, and a bad quaternion: refused with the reason.
        let bad = n.evaluate(&EvaluateGraspsRequest {
            grasps: vec![PoseStamped {
                header: Header {
                    frame_id: "moon".into(),
                    ..Header::default()
                },
                ..PoseStamped::default()
            }],
            ..EvaluateGraspsRequest::default()
        });
        assert!(
            !bad.success && bad.message.contains("moon"),
            "{}",
            bad.message
        );
        let bad = n.evaluate(&EvaluateGraspsRequest {
            grasps: vec![PoseStamped {
                pose: crate::msgs::Pose {
                    position: Point::default(),
                    orientation: Quaternion {
                        x: 0.0,
                        y: 0.0,
                        z: 0.0,
                        w: 0.5,
                    },
                },
                ..PoseStamped::default()
            }],
            ..EvaluateGraspsRequest::default()
        });
        assert!(
            !bad.success && bad.message.contains("grasp 0"),
            "{}",
            bad.message
        );
        let bad = n.plan(&PlanGraspsRequest {
            region: vec![1.0, 0.0, 0.0, 0.0, 1.0, 1.0],
            ..PlanGraspsRequest::default()
        });
        assert!(!bad.success && bad.message.contains("region"));
        // Without a sensor pose, a cloud of an unknown frame is refused naming it; one in
        // the planning frame needs the sensor origin.
        let mut bare = node(&path, None);
        let e = bare.on_cloud(&cloud).expect_err("unknown frame");
        assert!(e.0.contains("camera_depth_optical_frame"), "{e}");
        let mut world = cloud.clone();
        world.header.frame_id = "world".into();
        let e = bare.on_cloud(&world).expect_err("no origin");
        assert!(e.0.contains("cloud_origin"), "{e}");
        // /tf_static connects the frame.
        let tf = crate::msgs::TfMessage {
            transforms: vec![crate::msgs::TransformStamped {
                header: Header {
                    frame_id: "world".into(),
                    ..Header::default()
                },
                child_frame_id: "camera_depth_optical_frame".into(),
                transform: crate::msgs::Transform {
                    translation: Point {
                        x: pose7[0],
                        y: pose7[1],
                        z: pose7[2],
                    },
                    rotation: Quaternion {
                        x: pose7[3],
                        y: pose7[4],
                        z: pose7[5],
                        w: pose7[6],
                    },
                },
            }],
        };
        assert!(bare.on_tf(&tf).is_empty());
        assert_eq!(bare.on_cloud(&cloud).expect("via tf"), count);
        let _ = std::fs::remove_file(&path);
        // No database: a clear error.
        let e = GraspNode::new(NodeParams::default()).err().expect("no db");
        assert!(e.to_string().contains("database"), "{e}");
    }
}
