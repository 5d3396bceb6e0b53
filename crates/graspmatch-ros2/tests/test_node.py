"""graspmatch-ros2 against an independent DDS implementation (Eclipse Cyclone DDS's Python
binding): a simulated scene's PointCloud2 (and depth Image) published with ROS 2's wire
conventions, the plan and evaluate services called over rq/ and rr/ topics, the answers
held to the CLI's on the same data. Run inside a network namespace of its own
(scripts/ros2-tests.sh), so that DDS discovery never reaches the machine's interfaces."""

import json
import os
import signal
import subprocess
import threading
import time
from pathlib import Path

import numpy as np
import png
import pytest

os.environ.setdefault(
    "CYCLONEDDS_URI",
    "<CycloneDDS><Domain><General><Interfaces>"
    '<NetworkInterface name="gm0" multicast="true"/>'
    "</Interfaces></General></Domain></CycloneDDS>",
)

from cyclonedds.core import Policy, Qos  # noqa: E402
from cyclonedds.domain import DomainParticipant  # noqa: E402
from cyclonedds.pub import DataWriter  # noqa: E402
from cyclonedds.sub import DataReader  # noqa: E402
from cyclonedds.topic import Topic  # noqa: E402
from cyclonedds.util import duration  # noqa: E402

import ros2_types as m  # noqa: E402

BIN = os.environ.get("GRASPMATCH_BIN", "graspmatch")
NODE = os.environ.get("GRASPMATCH_ROS2_BIN", "graspmatch-ros2")
XCDR1 = Policy.DataRepresentation(use_cdrv0_representation=True)


def qos(transient_local=False):
    p = [Policy.Reliability.Reliable(duration(seconds=2)), Policy.History.KeepLast(10), XCDR1]
    if transient_local:
        p.append(Policy.Durability.TransientLocal)
    return Qos(*p)


def cli(*args, cwd):
    r = subprocess.run([BIN, *map(str, args)], cwd=cwd, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return r.stdout


def read_pcd(path):
    """A binary x y z float32 PCD: its points and the VIEWPOINT's translation."""
    raw = Path(path).read_bytes()
    head, _, body = raw.partition(b"DATA binary\n")
    meta = dict(
        line.split(" ", 1) for line in head.decode().splitlines() if not line.startswith("#")
    )
    assert meta["FIELDS"] == "x y z" and meta["TYPE"] == "F F F"
    n = int(meta["POINTS"])
    pts = np.frombuffer(body[: 12 * n], dtype="<f4").reshape(n, 3)
    return pts, [float(v) for v in meta["VIEWPOINT"].split()[:3]]


def read_depth_mm(path):
    w, h, rows, info = png.Reader(filename=str(path)).read()
    assert info["bitdepth"] == 16 and info["greyscale"]
    return np.array([np.asarray(r, dtype=np.uint16) for r in rows]), w, h


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    """Two generated objects, their database, one simulated view, and the CLI's plans and
    scores of it from the cloud and from the depth image."""
    d = tmp_path_factory.mktemp("ros2")
    cli("objects", "generate", "--count", 2, "--first", 13, "--seed", 4, "--out", "objs", cwd=d)
    cli("build-db", "--objects", "objs", "--out", "db.gmdb", cwd=d)
    cli("scan", "--objects", "objs/gen_00013_box.stl", "--out-dir", "scene", cwd=d)
    depth = ["--depth", "scene/depth.png", "--intrinsics", "scene/intrinsics.json",
             "--camera-pose", "scene/camera_pose.json"]
    for name, sensor in [("cloud", ["--cloud", "scene/cloud.pcd"]), ("depth", depth)]:
        cli("plan", "--db", "db.gmdb", *sensor, "--top", 5, "--out", f"plan_{name}.json", cwd=d)
        cli("evaluate", "--db", "db.gmdb", "--grasps", f"plan_{name}.json", *sensor,
            "--out", f"scores_{name}.json", cwd=d)
    return d


@pytest.fixture(scope="module")
def node(scene):
    """The node on the scene's database, listening for clouds and depth images."""
    _, viewpoint = read_pcd(scene / "scene" / "cloud.pcd")
    params = scene / "params.yaml"
    params.write_text(
        "graspmatch:\n  ros__parameters:\n"
        f"    database: {scene / 'db.gmdb'}\n"
        "    planning_frame: world\n"
        "    cloud_topic: /points\n"
        "    depth_topic: /camera/depth/image_raw\n"
        "    sensor_qos: reliable\n"
        f"    cloud_origin: [{viewpoint[0]!r}, {viewpoint[1]!r}, {viewpoint[2]!r}]\n"
        "    top_k: 5\n"
    )
    p = subprocess.Popen(
        [NODE, "--ros-args", "--params-file", str(params), "--log-level", "debug"],
        stderr=subprocess.PIPE, text=True,
    )
    lines = []
    ready = threading.Event()

    def pump():
        for line in p.stderr:
            lines.append(line)
            if "ready" in line:
                ready.set()

    threading.Thread(target=pump, daemon=True).start()
    assert ready.wait(60), "".join(lines)
    yield p, lines
    if p.poll() is None:
        p.kill()


@pytest.fixture(scope="module")
def dds():
    return DomainParticipant(0)


def wait_matched(endpoint, what, timeout=20):
    end = time.time() + timeout
    get = getattr(endpoint, "get_matched_subscriptions", None) or endpoint.get_matched_publications
    while time.time() < end:
        if get():
            return
        time.sleep(0.05)
    raise AssertionError(f"{what}: no DDS match with the node")


class Service:
    """A ROS 2 service client on plain DDS: requests on rq/<name>Request, replies on
    rr/<name>Reply (the request/reply mapping of ROS 2's default middleware)."""

    def __init__(self, dp, name, req, resp):
        self.w = DataWriter(dp, Topic(dp, f"rq/{name}Request", req), qos=qos())
        self.r = DataReader(dp, Topic(dp, f"rr/{name}Reply", resp), qos=qos())
        self.resp = resp
        wait_matched(self.w, name)
        wait_matched(self.r, name)

    def call(self, request, timeout=60):
        self.w.write(request)
        end = time.time() + timeout
        while time.time() < end:
            for s in self.r.take(N=10):
                if isinstance(s, self.resp):
                    return s
            time.sleep(0.01)
        raise AssertionError("no reply")


def call_with_view(service, request, timeout=60):
    """Calls until the node has the view (a large cloud may arrive after the request)."""
    end = time.time() + timeout
    while True:
        r = service.call(request)
        if r.success or "no sensor view" not in r.message or time.time() > end:
            return r
        time.sleep(0.2)


def same_grasps(got, cli_plan):
    want = json.loads(Path(cli_plan).read_text())["grasps"]
    assert len(got) == len(want) > 0
    for g, w in zip(got, want):
        p, q = g.pose.pose.position, g.pose.pose.orientation
        assert g.pose.header.frame_id == "world"
        assert [p.x, p.y, p.z] == pytest.approx(w["position"], abs=1e-12)
        assert [q.x, q.y, q.z, q.w] == pytest.approx(w["orientation"], abs=1e-12)
        assert g.score == pytest.approx(w["score"], abs=1e-12)


def same_scores(got, cli_scores):
    want = json.loads(Path(cli_scores).read_text())["scores"]
    assert len(got) == len(want)
    for g, w in zip(got, want):
        assert g.score == pytest.approx(w["score"], abs=1e-12)
        assert g.baseline == pytest.approx(w["baseline"], abs=1e-12)
        assert g.status == w["status"]
        assert g.known_fraction == pytest.approx(w["known_fraction"], abs=1e-12)
        assert g.neighbours == w["neighbours"]


def poses_of(cli_plan, stamped=True):
    out = []
    for g in json.loads(Path(cli_plan).read_text())["grasps"]:
        x, y, z = g["position"]
        qx, qy, qz, qw = g["orientation"]
        pose = m.Pose(m.Point(x, y, z), m.Quaternion(qx, qy, qz, qw))
        out.append(m.PoseStamped(m.Header(frame_id="world"), pose) if stamped else pose)
    return out


def test_plan_and_evaluate_on_a_pointcloud2_equal_the_cli(scene, node, dds):
    pts, _ = read_pcd(scene / "scene" / "cloud.pcd")
    f = lambda n, o: m.PointField(name=n, offset=o, datatype=7, count=1)  # noqa: E731
    cloud = m.PointCloud2(
        header=m.Header(frame_id="world"), height=1, width=len(pts),
        fields=[f("x", 0), f("y", 4), f("z", 8)], point_step=12, row_step=12 * len(pts),
        data=pts.astype("<f4").tobytes(), is_dense=True,
    )
    w = DataWriter(dds, Topic(dds, "rt/points", m.PointCloud2), qos=qos())
    markers = DataReader(dds, Topic(dds, "rt/grasp_markers", m.MarkerArray), qos=qos())
    poses = DataReader(dds, Topic(dds, "rt/grasp_poses", m.PoseArray), qos=qos())
    plan = Service(dds, "plan_grasps", m.PlanGraspsRequest, m.PlanGraspsResponse)
    evaluate = Service(dds, "evaluate_grasps", m.EvaluateGraspsRequest, m.EvaluateGraspsResponse)
    wait_matched(w, "rt/points")
    wait_matched(markers, "rt/grasp_markers")
    w.write(cloud)
    r = call_with_view(plan, m.PlanGraspsRequest(top_k=0, candidates=0, region=[], cluster=-1))
    assert r.success, r.message
    same_grasps(r.grasps, scene / "plan_cloud.json")
    assert [p.position.x for p in r.poses.poses] == [g.pose.pose.position.x for g in r.grasps]
    # The planned grasps for RViz: a clearing marker, then one wireframe a grasp.
    end = time.time() + 10
    got = []
    while not got and time.time() < end:
        got = [s for s in markers.take(N=5) if isinstance(s, m.MarkerArray)]
        time.sleep(0.05)
    assert got and len(got[-1].markers) == len(r.grasps) + 1
    assert got[-1].markers[0].action == 3 and got[-1].markers[1].type == 5
    assert any(isinstance(s, m.PoseArray) for s in poses.take(N=5))
    # The same poses evaluated: the CLI's scores, whether sent stamped or as a PoseArray.
    e = evaluate.call(m.EvaluateGraspsRequest(grasps=poses_of(scene / "plan_cloud.json")))
    assert e.success, e.message
    same_scores(e.results, scene / "scores_cloud.json")
    arr = m.PoseArray(m.Header(frame_id="world"), poses_of(scene / "plan_cloud.json", False))
    e = evaluate.call(m.EvaluateGraspsRequest(grasps=[], pose_array=arr))
    same_scores(e.results, scene / "scores_cloud.json")
    # A grasp in a frame the node has no transform for, and a region with nothing in it:
    # answers that say why, and the node goes on.
    e = evaluate.call(m.EvaluateGraspsRequest(grasps=[m.PoseStamped(m.Header(frame_id="moon"))]))
    assert not e.success and "moon" in e.message
    r = plan.call(m.PlanGraspsRequest(region=[5, 5, 5, 6, 6, 6], cluster=-1))
    assert not r.success and r.message


def test_depth_image_with_tf_static_equals_the_cli(scene, node, dds):
    mm, w_px, h_px = read_depth_mm(scene / "scene" / "depth.png")
    intr = json.loads((scene / "scene" / "intrinsics.json").read_text())
    cam = json.loads((scene / "scene" / "camera_pose.json").read_text())
    tf = DataWriter(dds, Topic(dds, "rt/tf_static", m.TFMessage), qos=qos(transient_local=True))
    x, y, z = cam["position"]
    qx, qy, qz, qw = cam["orientation"]
    tf.write(m.TFMessage([m.TransformStamped(
        m.Header(frame_id="world"), "camera_optical",
        m.Transform(m.Vector3(x, y, z), m.Quaternion(qx, qy, qz, qw)),
    )]))
    info = DataWriter(dds, Topic(dds, "rt/camera/depth/camera_info", m.CameraInfo), qos=qos())
    img = DataWriter(dds, Topic(dds, "rt/camera/depth/image_raw", m.Image), qos=qos())
    plan = Service(dds, "plan_grasps", m.PlanGraspsRequest, m.PlanGraspsResponse)
    evaluate = Service(dds, "evaluate_grasps", m.EvaluateGraspsRequest, m.EvaluateGraspsResponse)
    for wr in (tf, info, img):
        wait_matched(wr, "depth topics")
    k = [intr["fx"], 0, intr["cx"], 0, intr["fy"], intr["cy"], 0, 0, 1]
    header = m.Header(frame_id="camera_optical")
    info.write(m.CameraInfo(header=header, height=h_px, width=w_px, distortion_model="plumb_bob",
                            d=[0.0] * 5, k=k))
    time.sleep(0.5)
    img.write(m.Image(header=header, height=h_px, width=w_px, encoding="16UC1", step=2 * w_px,
                      data=mm.astype("<u2").tobytes()))
    # The node takes the newest view: wait until its plan is the depth one.
    end = time.time() + 30
    want = json.loads((scene / "plan_depth.json").read_text())["grasps"]
    while True:
        r = plan.call(m.PlanGraspsRequest(cluster=-1))
        p = r.grasps[0].pose.pose.position if r.success and r.grasps else None
        if p is not None and [p.x, p.y, p.z] == pytest.approx(want[0]["position"], abs=1e-12):
            break
        assert time.time() < end, f"the node's plan never became the depth view's: {r.message}"
        time.sleep(0.2)
    same_grasps(r.grasps, scene / "plan_depth.json")
    e = evaluate.call(m.EvaluateGraspsRequest(grasps=poses_of(scene / "plan_depth.json")))
    same_scores(e.results, scene / "scores_depth.json")


def test_sigint_shuts_the_node_down_cleanly(node):
    p, lines = node
    p.send_signal(signal.SIGINT)
    assert p.wait(20) == 0, "".join(lines)
    time.sleep(0.2)
    assert any("shutting down" in line for line in lines), "".join(lines)
