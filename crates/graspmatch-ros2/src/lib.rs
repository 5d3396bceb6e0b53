//! # graspmatch-ros2
//!
//! graspmatch as a ROS 2 node, on the library pipelines (`graspmatch_pipeline::Evaluator`)
//! and a pure-Rust DDS stack (ros2-client on RustDDS), so that it builds with cargo alone.
//! It subscribes to a `sensor_msgs/PointCloud2` topic (or a depth `sensor_msgs/Image` with
//! its `sensor_msgs/CameraInfo`), keeps the last views in the planning frame (transforms
//! from `/tf_static` or the `sensor_pose` parameter), and answers two services whose types
//! are the ROS interface package `graspmatch_msgs` beside this crate:
//! `graspmatch_msgs/srv/PlanGrasps` (the top grasps on the latest views) and
//! `graspmatch_msgs/srv/EvaluateGrasps` (scores of given poses). Planned grasps are also
//! published as `visualization_msgs/MarkerArray` and `geometry_msgs/PoseArray`.
//!
//! The modules without DDS ([`convert`], [`frames`], [`node`], [`params`], [`markers`]) are
//! what the tests hold; [`dds`] connects them to the topics.
//!
//! ```no_run
//! use graspmatch_ros2::{node::GraspNode, params::NodeParams};
//! let (params, _level) = NodeParams::from_args(&["-p".into(), "database:=objects.gmdb".into()])?;
//! let node = GraspNode::new(params)?;
//! let stop = std::sync::atomic::AtomicBool::new(false);
//! graspmatch_ros2::dds::run(node, &stop)?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod bench;
pub mod convert;
pub mod dds;
pub mod frames;
pub mod markers;
pub mod msgs;
pub mod node;
pub mod params;
