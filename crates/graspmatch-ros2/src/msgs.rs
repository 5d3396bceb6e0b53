//! The ROS 2 messages the node reads and writes, as serde structs whose fields are in the
//! order of their `.msg` definitions (Humble and later): CDR, the DDS wire encoding,
//! serialises a struct as its fields in order, a `Vec` as a `u32` count and its elements,
//! a fixed array as its elements, a string as its length with the NUL, its bytes and a NUL.

use ros2_client::{Message, MessageTypeName};
use serde::{Deserialize, Serialize};

/// `builtin_interfaces/Time`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Time {
    /// Seconds.
    pub sec: i32,
    /// Nanoseconds, `[0, 1e9)`.
    pub nanosec: u32,
}

/// `builtin_interfaces/Duration`.
pub type Duration = Time;

/// `std_msgs/Header`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Header {
    /// When the data was taken.
    pub stamp: Time,
    /// The frame the data is expressed in.
    pub frame_id: String,
}

/// `sensor_msgs/PointField`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct PointField {
    /// Field name (`x`, `y`, `z`, `rgb`, ...).
    pub name: String,
    /// Byte offset in a point.
    pub offset: u32,
    /// Data type: 1 INT8, 2 UINT8, 3 INT16, 4 UINT16, 5 INT32, 6 UINT32, 7 FLOAT32,
    /// 8 FLOAT64.
    pub datatype: u8,
    /// Elements in the field.
    pub count: u32,
}

impl PointField {
    /// `datatype` of a 32-bit float.
    pub const FLOAT32: u8 = 7;
    /// `datatype` of a 64-bit float.
    pub const FLOAT64: u8 = 8;
}

/// `sensor_msgs/PointCloud2`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct PointCloud2 {
    /// Stamp and the frame the points are in (the sensor's, usually).
    pub header: Header,
    /// Rows (1 for an unorganised cloud).
    pub height: u32,
    /// Points a row.
    pub width: u32,
    /// The layout of a point.
    pub fields: Vec<PointField>,
    /// Byte order of the data.
    pub is_bigendian: bool,
    /// Bytes a point.
    pub point_step: u32,
    /// Bytes a row.
    pub row_step: u32,
    /// The points, `row_step * height` bytes.
    pub data: Vec<u8>,
    /// No invalid (NaN) points.
    pub is_dense: bool,
}

/// `sensor_msgs/Image`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Image {
    /// Stamp and the camera's optical frame.
    pub header: Header,
    /// Rows.
    pub height: u32,
    /// Columns.
    pub width: u32,
    /// Pixel encoding (`16UC1`: millimetres, `32FC1`: metres, for depth).
    pub encoding: String,
    /// Byte order of the data (1: big-endian).
    pub is_bigendian: u8,
    /// Bytes a row.
    pub step: u32,
    /// The pixels, `step * height` bytes.
    pub data: Vec<u8>,
}

/// `sensor_msgs/RegionOfInterest`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct RegionOfInterest {
    /// Left column.
    pub x_offset: u32,
    /// Top row.
    pub y_offset: u32,
    /// Rows.
    pub height: u32,
    /// Columns.
    pub width: u32,
    /// Whether to rectify.
    pub do_rectify: bool,
}

/// `sensor_msgs/CameraInfo`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct CameraInfo {
    /// Stamp and the camera's optical frame.
    pub header: Header,
    /// Image rows.
    pub height: u32,
    /// Image columns.
    pub width: u32,
    /// Distortion model name.
    pub distortion_model: String,
    /// Distortion coefficients.
    pub d: Vec<f64>,
    /// Intrinsic matrix, row-major: `fx 0 cx; 0 fy cy; 0 0 1`.
    pub k: [f64; 9],
    /// Rectification matrix.
    pub r: [f64; 9],
    /// Projection matrix, row-major 3×4.
    pub p: [f64; 12],
    /// Horizontal binning.
    pub binning_x: u32,
    /// Vertical binning.
    pub binning_y: u32,
    /// Region of interest.
    pub roi: RegionOfInterest,
}

/// `geometry_msgs/Point` (metres).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Point {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
}

/// `geometry_msgs/Vector3`.
pub type Vector3 = Point;

/// `geometry_msgs/Quaternion`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Quaternion {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
    /// w.
    pub w: f64,
}

impl Default for Quaternion {
    fn default() -> Self {
        Self {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        }
    }
}

/// `geometry_msgs/Pose`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    /// Position, metres.
    pub position: Point,
    /// Orientation.
    pub orientation: Quaternion,
}

/// `geometry_msgs/PoseStamped`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct PoseStamped {
    /// Stamp and the frame the pose is in.
    pub header: Header,
    /// The pose.
    pub pose: Pose,
}

/// `geometry_msgs/PoseArray`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct PoseArray {
    /// Stamp and the frame of every pose.
    pub header: Header,
    /// The poses.
    pub poses: Vec<Pose>,
}

/// `geometry_msgs/Transform`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Transform {
    /// Translation, metres.
    pub translation: Vector3,
    /// Rotation.
    pub rotation: Quaternion,
}

/// `geometry_msgs/TransformStamped`: `header.frame_id` from `child_frame_id`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct TransformStamped {
    /// Stamp and the parent frame.
    pub header: Header,
    /// The child frame.
    pub child_frame_id: String,
    /// The child's pose in the parent.
    pub transform: Transform,
}

/// `tf2_msgs/TFMessage` (`/tf_static`).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct TfMessage {
    /// The transforms.
    pub transforms: Vec<TransformStamped>,
}

/// `std_msgs/ColorRGBA`, each in [0, 1].
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct ColorRgba {
    /// Red.
    pub r: f32,
    /// Green.
    pub g: f32,
    /// Blue.
    pub b: f32,
    /// Opacity.
    pub a: f32,
}

/// `sensor_msgs/CompressedImage` (in a marker, always empty here).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct CompressedImage {
    /// Header.
    pub header: Header,
    /// Format.
    pub format: String,
    /// Bytes.
    pub data: Vec<u8>,
}

/// `visualization_msgs/UVCoordinate`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct UvCoordinate {
    /// u.
    pub u: f32,
    /// v.
    pub v: f32,
}

/// `visualization_msgs/MeshFile`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct MeshFile {
    /// File name.
    pub filename: String,
    /// Bytes.
    pub data: Vec<u8>,
}

/// `visualization_msgs/Marker` (Humble and later).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Marker {
    /// Stamp and frame.
    pub header: Header,
    /// Namespace.
    pub ns: String,
    /// Id within the namespace.
    pub id: i32,
    /// Shape (5: LINE_LIST).
    pub r#type: i32,
    /// 0: ADD, 3: DELETEALL.
    pub action: i32,
    /// Pose of the points' frame.
    pub pose: Pose,
    /// Line width in `x`, for lines.
    pub scale: Vector3,
    /// Colour.
    pub color: ColorRgba,
    /// How long RViz keeps it (0: forever).
    pub lifetime: Duration,
    /// Whether it follows its frame.
    pub frame_locked: bool,
    /// Points (pairs, for a line list).
    pub points: Vec<Point>,
    /// Per-point colours.
    pub colors: Vec<ColorRgba>,
    /// Texture resource.
    pub texture_resource: String,
    /// Texture.
    pub texture: CompressedImage,
    /// Texture coordinates.
    pub uv_coordinates: Vec<UvCoordinate>,
    /// Text.
    pub text: String,
    /// Mesh resource.
    pub mesh_resource: String,
    /// Mesh file.
    pub mesh_file: MeshFile,
    /// Mesh materials.
    pub mesh_use_embedded_materials: bool,
}

impl Marker {
    /// `type` of a line list.
    pub const LINE_LIST: i32 = 5;
    /// `action` adding or replacing.
    pub const ADD: i32 = 0;
    /// `action` deleting every marker.
    pub const DELETE_ALL: i32 = 3;
}

/// `visualization_msgs/MarkerArray`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct MarkerArray {
    /// The markers.
    pub markers: Vec<Marker>,
}

/// `graspmatch_msgs/ScoredGrasp`: a grasp and its evaluation.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ScoredGrasp {
    /// The gripper pose (INTERFACE.md's gripper frame) in the planning frame.
    pub pose: PoseStamped,
    /// The score in [0, 1] (the database's score rule).
    pub score: f64,
    /// The database-free baseline's score, in [0, 1].
    pub baseline: f64,
    /// `matched`, `no_match`, `outside_grid`, ... (the scores file's `status`).
    pub status: String,
    /// Share of the grid's cells observed.
    pub known_fraction: f64,
    /// Neighbours the score rests on.
    pub neighbours: u32,
}

/// `graspmatch_msgs/srv/PlanGrasps` request.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct PlanGraspsRequest {
    /// Grasps to return (0: the node's `top_k`).
    pub top_k: u32,
    /// Candidates to score (0: the node's `candidates`).
    pub candidates: u32,
    /// Empty, or `xmin ymin zmin xmax ymax zmax` (planning frame, metres).
    pub region: Vec<f64>,
    /// Only this object cluster (0 = the largest); -1: all.
    pub cluster: i32,
}

/// `graspmatch_msgs/srv/PlanGrasps` response.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct PlanGraspsResponse {
    /// Whether grasps were planned.
    pub success: bool,
    /// Why not, or a summary.
    pub message: String,
    /// The grasps, best first.
    pub grasps: Vec<ScoredGrasp>,
    /// The same poses.
    pub poses: PoseArray,
}

/// `graspmatch_msgs/srv/EvaluateGrasps` request.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct EvaluateGraspsRequest {
    /// Grasps, each in its own frame.
    pub grasps: Vec<PoseStamped>,
    /// More grasps, in one frame.
    pub pose_array: PoseArray,
}

/// `graspmatch_msgs/srv/EvaluateGrasps` response.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct EvaluateGraspsResponse {
    /// Whether every grasp was scored.
    pub success: bool,
    /// Why not, or a summary.
    pub message: String,
    /// One result a grasp, `grasps` first then `pose_array`'s, in the planning frame.
    pub results: Vec<ScoredGrasp>,
}

macro_rules! messages {
    ($($t:ty),*) => { $(impl Message for $t {})* };
}
messages!(
    PointCloud2,
    Image,
    CameraInfo,
    PoseArray,
    TfMessage,
    MarkerArray,
    PlanGraspsRequest,
    PlanGraspsResponse,
    EvaluateGraspsRequest,
    EvaluateGraspsResponse
);

/// The ROS type name of a message (`sensor_msgs`, `PointCloud2`).
pub fn type_name(package: &str, name: &str) -> MessageTypeName {
    MessageTypeName::new(package, name)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Field names of a `.msg` part (or a `.srv` half), in order.
    fn fields(text: &str) -> Vec<String> {
        text.lines()
            .map(|l| l.split('#').next().unwrap_or("").trim())
            .filter(|l| !l.is_empty())
            .filter_map(|l| l.split_whitespace().nth(1).map(String::from))
            .collect()
    }

    /// A struct's serde field names, in order (read off its JSON, whose maps would sort).
    fn keys<T: Serialize + Default>() -> Vec<String> {
        struct Keys;
        impl<'de> serde::de::Visitor<'de> for Keys {
            type Value = Vec<String>;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a struct")
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(
                self,
                mut m: A,
            ) -> Result<Self::Value, A::Error> {
                let mut out = Vec::new();
                while let Some(k) = m.next_key::<String>()? {
                    m.next_value::<serde::de::IgnoredAny>()?;
                    out.push(k);
                }
                Ok(out)
            }
        }
        let json = serde_json::to_string(&T::default()).expect("json");
        let mut d = serde_json::Deserializer::from_str(&json);
        serde::Deserializer::deserialize_map(&mut d, Keys).expect("a struct")
    }

    #[test]
    fn the_rust_types_are_the_interface_package_s_definitions() {
        let msg = include_str!("../graspmatch_msgs/msg/ScoredGrasp.msg");
        assert_eq!(fields(msg), keys::<ScoredGrasp>());
        for (srv, req, resp) in [
            (
                include_str!("../graspmatch_msgs/srv/PlanGrasps.srv"),
                keys::<PlanGraspsRequest>(),
                keys::<PlanGraspsResponse>(),
            ),
            (
                include_str!("../graspmatch_msgs/srv/EvaluateGrasps.srv"),
                keys::<EvaluateGraspsRequest>(),
                keys::<EvaluateGraspsResponse>(),
            ),
        ] {
            let (a, b) = srv.split_once("\n---\n").expect("request --- response");
            assert_eq!(fields(a), req);
            assert_eq!(fields(b), resp);
        }
    }

    #[test]
    fn cdr_round_trips_and_strings_carry_their_nul() {
        let r = PlanGraspsResponse {
            success: true,
            message: "ok".into(),
            grasps: vec![ScoredGrasp {
                score: 0.5,
                status: "matched".into(),
                ..ScoredGrasp::default()
            }],
            ..PlanGraspsResponse::default()
        };
        let bytes = cdr_encoding::to_vec::<_, byteorder::LittleEndian>(&r).expect("cdr");
        // bool, then the string's length 3 ("ok" and its NUL) at offset 4.
        assert_eq!(&bytes[..11], &[1, 0, 0, 0, 3, 0, 0, 0, b'o', b'k', 0]);
        let (back, _) =
            cdr_encoding::from_bytes::<PlanGraspsResponse, byteorder::LittleEndian>(&bytes)
                .expect("back");
        assert_eq!(back, r);
    }
}
