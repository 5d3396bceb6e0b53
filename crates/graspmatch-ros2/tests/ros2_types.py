"""ROS 2 message and service types as Eclipse Cyclone DDS Python types, with the names and
layouts ROS 2 puts on the wire (``pkg::msg::dds_::Type_``, XCDR1 little-endian), written
from the .msg/.srv definitions: an implementation independent of graspmatch-ros2's."""

from dataclasses import dataclass, field

import cyclonedds.idl.types as t
from cyclonedds.idl import IdlStruct


def _name(pkg, kind, name):
    return f"{pkg}::{kind}::dds_::{name}_"


@dataclass
class Time(IdlStruct, typename=_name("builtin_interfaces", "msg", "Time")):
    sec: t.int32 = 0
    nanosec: t.uint32 = 0


@dataclass
class Duration(IdlStruct, typename=_name("builtin_interfaces", "msg", "Duration")):
    sec: t.int32 = 0
    nanosec: t.uint32 = 0


@dataclass
class Header(IdlStruct, typename=_name("std_msgs", "msg", "Header")):
    stamp: Time = field(default_factory=Time)
    frame_id: str = ""


@dataclass
class PointField(IdlStruct, typename=_name("sensor_msgs", "msg", "PointField")):
    name: str = ""
    offset: t.uint32 = 0
    datatype: t.uint8 = 0
    count: t.uint32 = 0


@dataclass
class PointCloud2(IdlStruct, typename=_name("sensor_msgs", "msg", "PointCloud2")):
    header: Header = field(default_factory=Header)
    height: t.uint32 = 0
    width: t.uint32 = 0
    fields: t.sequence[PointField] = field(default_factory=list)
    is_bigendian: bool = False
    point_step: t.uint32 = 0
    row_step: t.uint32 = 0
    data: t.sequence[t.uint8] = b""
    is_dense: bool = False


@dataclass
class Image(IdlStruct, typename=_name("sensor_msgs", "msg", "Image")):
    header: Header = field(default_factory=Header)
    height: t.uint32 = 0
    width: t.uint32 = 0
    encoding: str = ""
    is_bigendian: t.uint8 = 0
    step: t.uint32 = 0
    data: t.sequence[t.uint8] = b""


@dataclass
class RegionOfInterest(IdlStruct, typename=_name("sensor_msgs", "msg", "RegionOfInterest")):
    x_offset: t.uint32 = 0
    y_offset: t.uint32 = 0
    height: t.uint32 = 0
    width: t.uint32 = 0
    do_rectify: bool = False


@dataclass
class CameraInfo(IdlStruct, typename=_name("sensor_msgs", "msg", "CameraInfo")):
    header: Header = field(default_factory=Header)
    height: t.uint32 = 0
    width: t.uint32 = 0
    distortion_model: str = ""
    d: t.sequence[t.float64] = field(default_factory=list)
    k: t.array[t.float64, 9] = field(default_factory=lambda: [0.0] * 9)
    r: t.array[t.float64, 9] = field(default_factory=lambda: [0.0] * 9)
    p: t.array[t.float64, 12] = field(default_factory=lambda: [0.0] * 12)
    binning_x: t.uint32 = 0
    binning_y: t.uint32 = 0
    roi: RegionOfInterest = field(default_factory=RegionOfInterest)


@dataclass
class Point(IdlStruct, typename=_name("geometry_msgs", "msg", "Point")):
    x: t.float64 = 0.0
    y: t.float64 = 0.0
    z: t.float64 = 0.0


@dataclass
class Vector3(IdlStruct, typename=_name("geometry_msgs", "msg", "Vector3")):
    x: t.float64 = 0.0
    y: t.float64 = 0.0
    z: t.float64 = 0.0


@dataclass
class Quaternion(IdlStruct, typename=_name("geometry_msgs", "msg", "Quaternion")):
    x: t.float64 = 0.0
    y: t.float64 = 0.0
    z: t.float64 = 0.0
    w: t.float64 = 1.0


@dataclass
class Pose(IdlStruct, typename=_name("geometry_msgs", "msg", "Pose")):
    position: Point = field(default_factory=Point)
    orientation: Quaternion = field(default_factory=Quaternion)


@dataclass
class PoseStamped(IdlStruct, typename=_name("geometry_msgs", "msg", "PoseStamped")):
    header: Header = field(default_factory=Header)
    pose: Pose = field(default_factory=Pose)


@dataclass
class PoseArray(IdlStruct, typename=_name("geometry_msgs", "msg", "PoseArray")):
    header: Header = field(default_factory=Header)
    poses: t.sequence[Pose] = field(default_factory=list)


@dataclass
class Transform(IdlStruct, typename=_name("geometry_msgs", "msg", "Transform")):
    translation: Vector3 = field(default_factory=Vector3)
    rotation: Quaternion = field(default_factory=Quaternion)


@dataclass
class TransformStamped(IdlStruct, typename=_name("geometry_msgs", "msg", "TransformStamped")):
    header: Header = field(default_factory=Header)
    child_frame_id: str = ""
    transform: Transform = field(default_factory=Transform)


@dataclass
class TFMessage(IdlStruct, typename=_name("tf2_msgs", "msg", "TFMessage")):
    transforms: t.sequence[TransformStamped] = field(default_factory=list)


@dataclass
class ColorRGBA(IdlStruct, typename=_name("std_msgs", "msg", "ColorRGBA")):
    r: t.float32 = 0.0
    g: t.float32 = 0.0
    b: t.float32 = 0.0
    a: t.float32 = 0.0


@dataclass
class CompressedImage(IdlStruct, typename=_name("sensor_msgs", "msg", "CompressedImage")):
    header: Header = field(default_factory=Header)
    format: str = ""
    data: t.sequence[t.uint8] = b""


@dataclass
class UVCoordinate(IdlStruct, typename=_name("visualization_msgs", "msg", "UVCoordinate")):
    u: t.float32 = 0.0
    v: t.float32 = 0.0


@dataclass
class MeshFile(IdlStruct, typename=_name("visualization_msgs", "msg", "MeshFile")):
    filename: str = ""
    data: t.sequence[t.uint8] = b""


@dataclass
class Marker(IdlStruct, typename=_name("visualization_msgs", "msg", "Marker")):
    header: Header = field(default_factory=Header)
    ns: str = ""
    id: t.int32 = 0
    type: t.int32 = 0
    action: t.int32 = 0
    pose: Pose = field(default_factory=Pose)
    scale: Vector3 = field(default_factory=Vector3)
    color: ColorRGBA = field(default_factory=ColorRGBA)
    lifetime: Duration = field(default_factory=Duration)
    frame_locked: bool = False
    points: t.sequence[Point] = field(default_factory=list)
    colors: t.sequence[ColorRGBA] = field(default_factory=list)
    texture_resource: str = ""
    texture: CompressedImage = field(default_factory=CompressedImage)
    uv_coordinates: t.sequence[UVCoordinate] = field(default_factory=list)
    text: str = ""
    mesh_resource: str = ""
    mesh_file: MeshFile = field(default_factory=MeshFile)
    mesh_use_embedded_materials: bool = False


@dataclass
class MarkerArray(IdlStruct, typename=_name("visualization_msgs", "msg", "MarkerArray")):
    markers: t.sequence[Marker] = field(default_factory=list)


@dataclass
class ScoredGrasp(IdlStruct, typename=_name("graspmatch_msgs", "msg", "ScoredGrasp")):
    pose: PoseStamped = field(default_factory=PoseStamped)
    score: t.float64 = 0.0
    baseline: t.float64 = 0.0
    status: str = ""
    known_fraction: t.float64 = 0.0
    neighbours: t.uint32 = 0


@dataclass
class PlanGraspsRequest(IdlStruct, typename=_name("graspmatch_msgs", "srv", "PlanGrasps_Request")):
    top_k: t.uint32 = 0
    candidates: t.uint32 = 0
    region: t.sequence[t.float64] = field(default_factory=list)
    cluster: t.int32 = -1


@dataclass
class PlanGraspsResponse(IdlStruct, typename=_name("graspmatch_msgs", "srv", "PlanGrasps_Response")):
    success: bool = False
    message: str = ""
    grasps: t.sequence[ScoredGrasp] = field(default_factory=list)
    poses: PoseArray = field(default_factory=PoseArray)


@dataclass
class EvaluateGraspsRequest(
    IdlStruct, typename=_name("graspmatch_msgs", "srv", "EvaluateGrasps_Request")
):
    grasps: t.sequence[PoseStamped] = field(default_factory=list)
    pose_array: PoseArray = field(default_factory=PoseArray)


@dataclass
class EvaluateGraspsResponse(
    IdlStruct, typename=_name("graspmatch_msgs", "srv", "EvaluateGrasps_Response")
):
    success: bool = False
    message: str = ""
    results: t.sequence[ScoredGrasp] = field(default_factory=list)
