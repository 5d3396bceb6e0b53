//! The node on DDS (ros2-client on RustDDS, no ROS install): topics and services named and
//! typed as ROS 2 names them (`rt/` topics, `rq/`/`rr/` service topics,
//! `pkg::msg::dds_::Type_` types, CDR), polled in one loop until the stop flag is raised.
//!
//! Services use the request/reply mapping of ROS 2's default middleware (Fast DDS, the
//! "enhanced" mapping: no header in the payload, the request's identity in the reply's
//! inline QoS), which ros2-client implements and clients of other DDS implementations can
//! speak by publishing plain requests on `rq/<service>Request`.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use ros2_client::{
    AService, Context, ContextOptions, MessageTypeName, Name, Node, NodeName, NodeOptions,
    Publisher, Server, ServiceMapping, ServiceTypeName, Subscription,
};
use rustdds::policy::{Durability, History, Reliability};
use rustdds::{QosPolicies, QosPolicyBuilder};

use crate::msgs::{
    CameraInfo, EvaluateGraspsRequest, EvaluateGraspsResponse, Image, MarkerArray,
    PlanGraspsRequest, PlanGraspsResponse, PointCloud2, PoseArray, TfMessage,
};
use crate::node::{GraspNode, NodeError};
use crate::params::SensorQos;

/// How long the loop sleeps when nothing arrived.
const IDLE: Duration = Duration::from_millis(2);

fn qos(reliable: bool, transient_local: bool, depth: i32) -> QosPolicies {
    QosPolicyBuilder::new()
        .reliability(if reliable {
            Reliability::Reliable {
                max_blocking_time: rustdds::Duration::from_millis(100),
            }
        } else {
            Reliability::BestEffort
        })
        .durability(if transient_local {
            Durability::TransientLocal
        } else {
            Durability::Volatile
        })
        .history(History::KeepLast { depth })
        .build()
}

fn dds<E: std::fmt::Debug>(what: &str) -> impl FnOnce(E) -> NodeError + '_ {
    move |e| NodeError::Dds(format!("{what}: {e:?}"))
}

/// `name` (absolute, or relative to `namespace`) as a ROS name.
fn resolve(namespace: &str, name: &str) -> Result<Name, NodeError> {
    let full = if name.starts_with('/') {
        name.to_string()
    } else {
        format!("{}/{name}", namespace.trim_end_matches('/'))
    };
    Name::parse(&full).map_err(|e| NodeError::Dds(format!("name '{full}': {e:?}")))
}

struct Endpoints {
    cloud: Option<Subscription<PointCloud2>>,
    depth: Option<Subscription<Image>>,
    info: Option<Subscription<CameraInfo>>,
    tf: Subscription<TfMessage>,
    plan: Server<AService<PlanGraspsRequest, PlanGraspsResponse>>,
    evaluate: Server<AService<EvaluateGraspsRequest, EvaluateGraspsResponse>>,
    markers: Option<Publisher<MarkerArray>>,
    poses: Option<Publisher<PoseArray>>,
}

fn endpoints(node: &mut Node, g: &GraspNode) -> Result<Endpoints, NodeError> {
    let p = g.params().clone();
    let ns = p.namespace.as_str();
    let sensor = qos(p.sensor_qos == SensorQos::Reliable, false, 2);
    let service = qos(true, false, 10);
    let subscribe = |topic: &str, package: &str, ty: &str, q: &QosPolicies| {
        let t = node
            .create_topic(&resolve(ns, topic)?, MessageTypeName::new(package, ty), q)
            .map_err(dds(topic))?;
        Ok::<_, NodeError>(t)
    };
    let cloud_topic = (!p.cloud_topic.is_empty())
        .then(|| subscribe(&p.cloud_topic, "sensor_msgs", "PointCloud2", &sensor))
        .transpose()?;
    let depth_topic = (!p.depth_topic.is_empty())
        .then(|| subscribe(&p.depth_topic, "sensor_msgs", "Image", &sensor))
        .transpose()?;
    let info_topic = (!p.depth_topic.is_empty())
        .then(|| {
            let name = if p.camera_info_topic.is_empty() {
                // image_transport's convention: camera_info beside the image.
                match p.depth_topic.rsplit_once('/') {
                    Some((dir, _)) => format!("{dir}/camera_info"),
                    None => "camera_info".into(),
                }
            } else {
                p.camera_info_topic.clone()
            };
            subscribe(&name, "sensor_msgs", "CameraInfo", &qos(false, false, 2))
        })
        .transpose()?;
    let tf_topic = subscribe("/tf_static", "tf2_msgs", "TFMessage", &qos(true, true, 100))?;
    let cloud = cloud_topic
        .map(|t| node.create_subscription::<PointCloud2>(&t, None))
        .transpose()
        .map_err(dds("PointCloud2 subscription"))?;
    let depth = depth_topic
        .map(|t| node.create_subscription::<Image>(&t, None))
        .transpose()
        .map_err(dds("Image subscription"))?;
    let info = info_topic
        .map(|t| node.create_subscription::<CameraInfo>(&t, None))
        .transpose()
        .map_err(dds("CameraInfo subscription"))?;
    let tf = node
        .create_subscription::<TfMessage>(&tf_topic, None)
        .map_err(dds("/tf_static subscription"))?;
    let plan = node
        .create_server::<AService<PlanGraspsRequest, PlanGraspsResponse>>(
            ServiceMapping::Enhanced,
            &resolve(ns, &p.plan_service)?,
            &ServiceTypeName::new("graspmatch_msgs", "PlanGrasps"),
            service.clone(),
            service.clone(),
        )
        .map_err(dds("plan service"))?;
    let evaluate = node
        .create_server::<AService<EvaluateGraspsRequest, EvaluateGraspsResponse>>(
            ServiceMapping::Enhanced,
            &resolve(ns, &p.evaluate_service)?,
            &ServiceTypeName::new("graspmatch_msgs", "EvaluateGrasps"),
            service.clone(),
            service.clone(),
        )
        .map_err(dds("evaluate service"))?;
    let out = qos(true, false, 1);
    let markers = if p.markers_topic.is_empty() {
        None
    } else {
        let t = node
            .create_topic(
                &resolve(ns, &p.markers_topic)?,
                MessageTypeName::new("visualization_msgs", "MarkerArray"),
                &out,
            )
            .map_err(dds("markers topic"))?;
        Some(node.create_publisher(&t, None).map_err(dds("markers"))?)
    };
    let poses = if p.poses_topic.is_empty() {
        None
    } else {
        let t = node
            .create_topic(
                &resolve(ns, &p.poses_topic)?,
                MessageTypeName::new("geometry_msgs", "PoseArray"),
                &out,
            )
            .map_err(dds("poses topic"))?;
        Some(node.create_publisher(&t, None).map_err(dds("poses"))?)
    };
    Ok(Endpoints {
        cloud,
        depth,
        info,
        tf,
        plan,
        evaluate,
        markers,
        poses,
    })
}

/// The DDS domain: `ROS_DOMAIN_ID`, else 0.
fn domain_id() -> Result<u16, NodeError> {
    match std::env::var("ROS_DOMAIN_ID") {
        Ok(s) if !s.trim().is_empty() => s
            .trim()
            .parse::<u16>()
            .ok()
            .filter(|d| *d <= 232)
            .ok_or_else(|| {
                NodeError::Dds(format!("ROS_DOMAIN_ID '{s}' is not a domain id (0 to 232)"))
            }),
        _ => Ok(0),
    }
}

/// Runs `g` on DDS until `stop` is raised.
pub fn run(mut g: GraspNode, stop: &AtomicBool) -> Result<(), NodeError> {
    let context = Context::with_options(ContextOptions::new().domain_id(domain_id()?))
        .map_err(dds("DDS participant"))?;
    let p = g.params().clone();
    let mut node = context
        .new_node(
            NodeName::new(&p.namespace, &p.node_name).map_err(dds("node name"))?,
            NodeOptions::new().enable_rosout(false),
        )
        .map_err(dds("node"))?;
    let e = endpoints(&mut node, &g)?;
    tracing::info!(
        node = %p.fully_qualified(),
        database = %g.evaluator().database().path().display(),
        grids = g.evaluator().database().len(),
        planning_frame = %p.planning_frame,
        "ready: services {}, {}",
        p.plan_service,
        p.evaluate_service
    );
    while !stop.load(Ordering::Relaxed) {
        let mut busy = false;
        while let Ok(Some((msg, _))) = e.tf.take() {
            busy = true;
            for err in g.on_tf(&msg) {
                tracing::warn!("{err}");
            }
        }
        if let Some(s) = &e.info {
            while let Ok(Some((msg, _))) = s.take() {
                busy = true;
                if let Err(err) = g.on_camera_info(&msg) {
                    tracing::warn!("{err}");
                }
            }
        }
        if let Some(s) = &e.cloud {
            loop {
                match s.take() {
                    Ok(Some((msg, _))) => {
                        busy = true;
                        let t = Instant::now();
                        match g.on_cloud(&msg) {
                            Ok(n) => tracing::debug!(
                                points = n,
                                ms = t.elapsed().as_secs_f64() * 1e3,
                                "view from PointCloud2"
                            ),
                            Err(err) => tracing::warn!("{err}"),
                        }
                    }
                    Ok(None) => break,
                    Err(err) => {
                        tracing::warn!("PointCloud2 not read: {err:?}");
                        break;
                    }
                }
            }
        }
        if let Some(s) = &e.depth {
            while let Ok(Some((msg, _))) = s.take() {
                busy = true;
                match g.on_depth(&msg) {
                    Ok(n) => tracing::debug!(returns = n, "view from depth Image"),
                    Err(err) => tracing::warn!("{err}"),
                }
            }
        }
        while let Ok(Some((id, req))) = e.plan.receive_request() {
            busy = true;
            let t = Instant::now();
            let resp = g.plan(&req);
            tracing::info!(
                ms = t.elapsed().as_secs_f64() * 1e3,
                "plan: {}",
                resp.message
            );
            if resp.success {
                if let Some(m) = &e.markers
                    && let Err(err) = m.publish(g.markers(&resp))
                {
                    tracing::warn!("markers not published: {err:?}");
                }
                if let Some(pa) = &e.poses
                    && let Err(err) = pa.publish(resp.poses.clone())
                {
                    tracing::warn!("poses not published: {err:?}");
                }
            }
            if let Err(err) = e.plan.send_response(id, resp) {
                tracing::error!("plan answer not sent: {err:?}");
            }
        }
        while let Ok(Some((id, req))) = e.evaluate.receive_request() {
            busy = true;
            let resp = g.evaluate(&req);
            tracing::info!("evaluate: {}", resp.message);
            if let Err(err) = e.evaluate.send_response(id, resp) {
                tracing::error!("evaluate answer not sent: {err:?}");
            }
        }
        if !busy {
            std::thread::sleep(IDLE);
        }
    }
    tracing::info!("shutting down");
    Ok(())
}
