//! The node's parameters: defaults, a ROS 2 parameter file (`--params-file`), then
//! `-p name:=value` on the command line, each checked when set.
//!
//! A parameter file is the ROS 2 format: a mapping from node names (`graspmatch`,
//! `/ns/graspmatch` or the wildcard `/**`) to `ros__parameters`, a mapping of names to
//! values. Entries for other nodes are left alone; an unknown parameter of this node is an
//! error naming it.

use std::path::{Path, PathBuf};

use serde_yaml::Value;

/// Why the parameters cannot be used: one line naming the parameter or the file.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct ParamError(pub String);

/// Quality of service of the sensor subscriptions.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SensorQos {
    /// Best effort (ROS's sensor-data profile; matches any publisher).
    BestEffort,
    /// Reliable (matches reliable publishers only).
    Reliable,
}

/// Everything the node is told.
#[derive(Debug, Clone, PartialEq)]
pub struct NodeParams {
    /// Node name.
    pub node_name: String,
    /// Node namespace (`/` or `/robot`...).
    pub namespace: String,
    /// The feature database (`.gmdb`).
    pub database: Option<PathBuf>,
    /// Matching preset (else the database's).
    pub preset: Option<String>,
    /// Score: `matching`, `hybrid` or `probability` (else the database's).
    pub score: Option<String>,
    /// The gripper the robot has (a preset name or a TOML file): refused when the database
    /// was built for another.
    pub gripper: Option<String>,
    /// The frame grasps are planned and answered in.
    pub planning_frame: String,
    /// PointCloud2 topic (empty: none).
    pub cloud_topic: String,
    /// Depth Image topic (empty: none).
    pub depth_topic: String,
    /// CameraInfo topic of the depth images.
    pub camera_info_topic: String,
    /// QoS of the sensor subscriptions.
    pub sensor_qos: SensorQos,
    /// The sensor frame's pose in the planning frame, `[x, y, z, qx, qy, qz, qw]`, for
    /// frames `/tf_static` does not connect to it.
    pub sensor_pose: Option<[f64; 7]>,
    /// The sensor origin in the planning frame, for clouds already in the planning frame.
    pub cloud_origin: Option<[f64; 3]>,
    /// Views fused: the last N.
    pub fuse_views: usize,
    /// Grasps a plan returns.
    pub top_k: usize,
    /// Candidates a plan scores.
    pub candidates: usize,
    /// Seed of the candidate sampling.
    pub seed: u64,
    /// Lowest score a planned grasp may have (else the database's default).
    pub min_score: Option<f64>,
    /// MarkerArray topic of the planned grasps (empty: none).
    pub markers_topic: String,
    /// PoseArray topic of the planned grasps (empty: none).
    pub poses_topic: String,
    /// Plan service name.
    pub plan_service: String,
    /// Evaluate service name.
    pub evaluate_service: String,
}

impl Default for NodeParams {
    fn default() -> Self {
        Self {
            node_name: "graspmatch".into(),
            namespace: "/".into(),
            database: None,
            preset: None,
            score: None,
            gripper: None,
            planning_frame: "world".into(),
            cloud_topic: "points".into(),
            depth_topic: String::new(),
            camera_info_topic: String::new(),
            sensor_qos: SensorQos::BestEffort,
            sensor_pose: None,
            cloud_origin: None,
            fuse_views: 1,
            top_k: 5,
            candidates: 500,
            seed: 1,
            min_score: None,
            markers_topic: "grasp_markers".into(),
            poses_topic: "grasp_poses".into(),
            plan_service: "plan_grasps".into(),
            evaluate_service: "evaluate_grasps".into(),
        }
    }
}

fn text(name: &str, v: &Value) -> Result<String, ParamError> {
    match v {
        Value::String(s) => Ok(s.clone()),
        Value::Number(n) => Ok(n.to_string()),
        Value::Bool(b) => Ok(b.to_string()),
        _ => Err(ParamError(format!("parameter {name}: expected a string"))),
    }
}

fn count(name: &str, v: &Value, lo: u64, hi: u64) -> Result<u64, ParamError> {
    match v.as_u64() {
        Some(n) if (lo..=hi).contains(&n) => Ok(n),
        _ => Err(ParamError(format!(
            "parameter {name}: expected an integer from {lo} to {hi}, got {}",
            show(v)
        ))),
    }
}

fn numbers<const N: usize>(name: &str, v: &Value) -> Result<[f64; N], ParamError> {
    let err = || {
        ParamError(format!(
            "parameter {name}: expected {N} finite numbers, got {}",
            show(v)
        ))
    };
    let seq = v.as_sequence().ok_or_else(err)?;
    if seq.len() != N {
        return Err(err());
    }
    let mut out = [0.0; N];
    for (o, x) in out.iter_mut().zip(seq) {
        *o = x.as_f64().filter(|x| x.is_finite()).ok_or_else(err)?;
    }
    Ok(out)
}

fn show(v: &Value) -> String {
    serde_yaml::to_string(v)
        .map(|s| s.trim().replace('\n', " "))
        .unwrap_or_else(|_| "?".into())
}

fn topic(name: &str, v: &Value) -> Result<String, ParamError> {
    let t = text(name, v)?;
    if !t.is_empty() && ros2_client::Name::parse(&t).is_err() {
        return Err(ParamError(format!(
            "parameter {name}: '{t}' is not a ROS name"
        )));
    }
    Ok(t)
}

impl NodeParams {
    /// Sets the parameter `name` to `v`, checked.
    pub fn set(&mut self, name: &str, v: &Value) -> Result<(), ParamError> {
        let opt = |v: &Value| !matches!(v, Value::Null) && v.as_str() != Some("");
        match name {
            "database" => {
                self.database = opt(v)
                    .then(|| text(name, v).map(PathBuf::from))
                    .transpose()?
            }
            "preset" => self.preset = opt(v).then(|| text(name, v)).transpose()?,
            "score" => {
                self.score = opt(v).then(|| text(name, v)).transpose()?;
                if let Some(s) = &self.score
                    && !["matching", "hybrid", "probability"].contains(&s.as_str())
                {
                    return Err(ParamError(format!(
                        "parameter score: '{s}' is not matching, hybrid or probability"
                    )));
                }
            }
            "gripper" => self.gripper = opt(v).then(|| text(name, v)).transpose()?,
            "planning_frame" => {
                self.planning_frame = text(name, v)?;
                if self.planning_frame.is_empty() {
                    return Err(ParamError("parameter planning_frame: empty".into()));
                }
            }
            "cloud_topic" => self.cloud_topic = topic(name, v)?,
            "depth_topic" => self.depth_topic = topic(name, v)?,
            "camera_info_topic" => self.camera_info_topic = topic(name, v)?,
            "markers_topic" => self.markers_topic = topic(name, v)?,
            "poses_topic" => self.poses_topic = topic(name, v)?,
            "plan_service" => self.plan_service = topic(name, v)?,
            "evaluate_service" => self.evaluate_service = topic(name, v)?,
            "sensor_qos" => {
                self.sensor_qos = match text(name, v)?.as_str() {
                    "best_effort" => SensorQos::BestEffort,
                    "reliable" => SensorQos::Reliable,
                    s => {
                        return Err(ParamError(format!(
                            "parameter sensor_qos: '{s}' is not best_effort or reliable"
                        )));
                    }
                }
            }
            "sensor_pose" => {
                self.sensor_pose = opt(v).then(|| numbers::<7>(name, v)).transpose()?;
            }
            "cloud_origin" => {
                self.cloud_origin = opt(v).then(|| numbers::<3>(name, v)).transpose()?;
            }
            "fuse_views" => self.fuse_views = count(name, v, 1, 64)? as usize,
            "top_k" => self.top_k = count(name, v, 1, 10_000)? as usize,
            "candidates" => self.candidates = count(name, v, 1, 1_000_000)? as usize,
            "seed" => self.seed = count(name, v, 0, u64::MAX)?,
            "min_score" => {
                self.min_score = match v.as_f64() {
                    _ if !opt(v) => None,
                    Some(x) if (0.0..=1.0).contains(&x) => Some(x),
                    _ => {
                        return Err(ParamError(format!(
                            "parameter min_score: expected a number in [0, 1], got {}",
                            show(v)
                        )));
                    }
                }
            }
            _ => return Err(ParamError(format!("unknown parameter '{name}'"))),
        }
        Ok(())
    }

    /// The node's fully qualified name (`/graspmatch`, `/robot/graspmatch`).
    pub fn fully_qualified(&self) -> String {
        let ns = self.namespace.trim_end_matches('/');
        format!("{ns}/{}", self.node_name)
    }

    /// Applies the parameters a ROS 2 parameter file (YAML text `yaml`, read from `path`)
    /// gives this node.
    pub fn apply_file(&mut self, yaml: &str, path: &Path) -> Result<(), ParamError> {
        let err = |m: String| ParamError(format!("{}: {m}", path.display()));
        let doc: Value = serde_yaml::from_str(yaml).map_err(|e| err(format!("not YAML: {e}")))?;
        let Some(nodes) = doc.as_mapping() else {
            return Err(err(
                "not a ROS 2 parameter file (no mapping of node names)".into()
            ));
        };
        let me = self.fully_qualified();
        for (key, body) in nodes {
            let key = key.as_str().unwrap_or_default();
            let mine = key == "/**"
                || key == self.node_name
                || key == me
                || key == format!("/**/{}", self.node_name);
            if !mine {
                continue;
            }
            let Some(params) = body.get("ros__parameters").and_then(Value::as_mapping) else {
                return Err(err(format!("'{key}' has no ros__parameters mapping")));
            };
            for (name, value) in params {
                let name = name.as_str().unwrap_or_default();
                self.set(name, value).map_err(|e| err(e.0))?;
            }
        }
        Ok(())
    }

    /// The parameters from the command line: `[--ros-args] [--params-file FILE]
    /// [-p name:=value]... [-r __node:=name] [-r __ns:=/ns] [--log-level LEVEL]`, in that
    /// precedence (file first, then `-p`); returns them and the log level.
    pub fn from_args(args: &[String]) -> Result<(Self, String), ParamError> {
        let mut p = Self::default();
        let mut files = Vec::new();
        let mut sets = Vec::new();
        let mut level = "info".to_string();
        let mut it = args.iter();
        let need = |flag: &str, v: Option<&String>| {
            v.cloned()
                .ok_or_else(|| ParamError(format!("{flag} needs a value")))
        };
        while let Some(a) = it.next() {
            match a.as_str() {
                "--ros-args" | "--" => {}
                "--params-file" => files.push(PathBuf::from(need(a, it.next())?)),
                "-p" | "--param" => {
                    let s = need(a, it.next())?;
                    let Some((k, v)) = s.split_once(":=") else {
                        return Err(ParamError(format!("-p {s}: expected name:=value")));
                    };
                    sets.push((k.to_string(), v.to_string()));
                }
                "-r" | "--remap" => {
                    let s = need(a, it.next())?;
                    match s.split_once(":=") {
                        Some(("__node" | "__name", n)) => p.node_name = n.to_string(),
                        Some(("__ns", n)) => p.namespace = n.to_string(),
                        _ => {
                            return Err(ParamError(format!(
                                "-r {s}: only __node:=NAME and __ns:=/NS are taken (set topics as parameters)"
                            )));
                        }
                    }
                }
                "--log-level" => {
                    level = need(a, it.next())?.to_lowercase();
                    if !["debug", "info", "warn", "error", "fatal"].contains(&level.as_str()) {
                        return Err(ParamError(format!(
                            "--log-level {level}: expected debug, info, warn, error or fatal"
                        )));
                    }
                }
                other => {
                    return Err(ParamError(format!(
                        "unexpected argument '{other}' (usage: graspmatch-ros2 [--ros-args] [--params-file FILE] [-p name:=value]...)"
                    )));
                }
            }
        }
        if !p.namespace.starts_with('/') {
            p.namespace.insert(0, '/');
        }
        ros2_client::NodeName::new(&p.namespace, &p.node_name).map_err(|e| {
            ParamError(format!(
                "node name '{}' in '{}': {e:?}",
                p.node_name, p.namespace
            ))
        })?;
        for f in &files {
            let text = std::fs::read_to_string(f)
                .map_err(|e| ParamError(format!("{}: {e}", f.display())))?;
            p.apply_file(&text, f)?;
        }
        for (k, v) in &sets {
            let value: Value = serde_yaml::from_str(v)
                .map_err(|e| ParamError(format!("-p {k}:={v}: not a value: {e}")))?;
            p.set(k, &value)?;
        }
        Ok((p, level))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(s: &str) -> Vec<String> {
        s.split_whitespace().map(String::from).collect()
    }

    #[test]
    fn a_parameter_file_then_the_command_line_set_the_node_and_bad_values_are_named() {
        let dir = std::env::temp_dir().join(format!("gm-ros2-params-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let file = dir.join("p.yaml");
        std::fs::write(
            &file,
            "other_node:\n  ros__parameters:\n    anything: 1\n\
             /**:\n  ros__parameters:\n    top_k: 3\n\
             graspmatch:\n  ros__parameters:\n    database: /tmp/x.gmdb\n    planning_frame: base_link\n    \
             sensor_pose: [0.5, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]\n    sensor_qos: reliable\n    fuse_views: 2\n",
        )
        .expect("write");
        let (p, level) = NodeParams::from_args(&args(&format!(
            "--ros-args --params-file {} -p top_k:=7 -p score:=hybrid --log-level WARN",
            file.display()
        )))
        .expect("params");
        assert_eq!(level, "warn");
        assert_eq!(p.database, Some(PathBuf::from("/tmp/x.gmdb")));
        assert_eq!(p.planning_frame, "base_link");
        assert_eq!(p.top_k, 7, "the command line wins over the file");
        assert_eq!(p.fuse_views, 2);
        assert_eq!(p.sensor_qos, SensorQos::Reliable);
        assert_eq!(p.sensor_pose, Some([0.5, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]));
        assert_eq!(p.score.as_deref(), Some("hybrid"));
        for (bad, says) in [
            ("-p top_k:=0", "top_k"),
            ("-p top_k:=many", "top_k"),
            ("-p sensor_pose:=[1,2]", "sensor_pose"),
            ("-p score:=best", "score"),
            ("-p min_score:=2", "min_score"),
            ("-p cloud_topic:=a//b", "cloud_topic"),
            ("-p nonsense:=1", "nonsense"),
            ("-p top_k", "name:=value"),
            ("--params-file /no/such/file.yaml", "/no/such/file.yaml"),
            ("--log-level loud", "loud"),
            ("-r __node:=9bad", "9bad"),
            ("extra", "extra"),
        ] {
            let e = NodeParams::from_args(&args(bad)).expect_err(bad);
            assert!(e.0.contains(says), "{bad}: {e}");
            assert!(!e.0.contains('\n'), "one line: {e}");
        }
        std::fs::write(&file, "graspmatch:\n  ros__parameters:\n    top_k: -1\n").expect("write");
        let e = NodeParams::from_args(&args(&format!("--params-file {}", file.display())))
            .expect_err("negative");
        assert!(e.0.contains("p.yaml") && e.0.contains("top_k"), "{e}");
        std::fs::write(&file, "[1, 2").expect("write");
        assert!(
            NodeParams::from_args(&args(&format!("--params-file {}", file.display()))).is_err()
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
}
