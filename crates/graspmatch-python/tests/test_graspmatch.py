"""The graspmatch Python package against the CLI, on data the CLI makes."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import graspmatch

EXAMPLES = Path(__file__).resolve().parents[3] / "examples" / "python"
BIN = os.environ.get("GRASPMATCH_BIN", "graspmatch")


def cli(*args, cwd):
    """Runs the graspmatch CLI; its standard output."""
    r = subprocess.run([BIN, *map(str, args)], cwd=cwd, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return r.stdout


@pytest.fixture(scope="session")
def scene(tmp_path_factory):
    """Two generated objects, a database of them, one simulated view of the box, and the
    CLI's plan and evaluation of that view."""
    d = tmp_path_factory.mktemp("graspmatch")
    cli("objects", "generate", "--count", 2, "--first", 13, "--seed", 4, "--out", "objs", cwd=d)
    cli("build-db", "--objects", "objs", "--out", "db.gmdb", cwd=d)
    cli("scan", "--objects", "objs/gen_00013_box.stl", "--out-dir", "scene", cwd=d)
    cli("plan", "--db", "db.gmdb", "--cloud", "scene/cloud.pcd", "--top", 8, "--out", "plan.json", cwd=d)
    cli(
        "evaluate", "--db", "db.gmdb", "--grasps", "plan.json", "--cloud", "scene/cloud.pcd",
        "--out", "scores.json", cwd=d,
    )
    return d


def grasps_of(path):
    g = json.loads(Path(path).read_text())["grasps"]
    return np.array([x["position"] + x["orientation"] for x in g]), g


def matrices(rows):
    """(M, 4, 4) matrices of (M, 7) rows."""
    out = np.zeros((len(rows), 4, 4))
    for m, (x, y, z, qx, qy, qz, qw) in zip(out, rows):
        m[:3, :3] = [
            [1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - qz * qw), 2 * (qx * qz + qy * qw)],
            [2 * (qx * qy + qz * qw), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - qx * qw)],
            [2 * (qx * qz - qy * qw), 2 * (qy * qz + qx * qw), 1 - 2 * (qx * qx + qy * qy)],
        ]
        m[:3, 3] = [x, y, z]
        m[3, 3] = 1
    return out


def test_database_info(scene):
    db = graspmatch.Database.open(scene / "db.gmdb")
    info = db.info()
    assert len(db) == info["entries"] > 0
    assert info["gripper"]["name"] == "pr2"
    assert info["levels"] == [40, 25, 10, 5]
    assert sorted(info["objects"]) == ["gen_00013_box.stl", "gen_00014_cylinder.stl"]
    assert json.loads(info["matching"])["symmetry"] == "half_turn_and_mirrors"
    assert info["calibrated"] is False
    assert "Database(" in repr(db)


def test_an_open_database_is_a_snapshot(scene, tmp_path):
    copy = tmp_path / "copy.gmdb"
    copy.write_bytes((scene / "db.gmdb").read_bytes())
    db = graspmatch.Database(copy)
    assert not db.mapped
    n = len(db)
    with open(copy, "r+b") as f:
        f.truncate(100)  # under the open database: it still holds the old data
    assert len(db) == n and db.info()["entries"] == n
    with pytest.raises(ValueError, match="copy.gmdb"):
        graspmatch.Database(copy)
    mapped = graspmatch.Database.open(scene / "db.gmdb", mmap=True)
    assert mapped.mapped and len(mapped) == n


def test_evaluate_equals_the_cli(scene):
    rows, _ = grasps_of(scene / "plan.json")
    want = json.loads((scene / "scores.json").read_text())["scores"]
    points, viewpoint = graspmatch.read_cloud(scene / "scene" / "cloud.pcd")
    assert points.shape[1] == 3 and viewpoint is not None
    ev = graspmatch.Evaluator(graspmatch.Database(scene / "db.gmdb"))
    got = ev.evaluate(rows, points=points, viewpoint=viewpoint)
    assert got["score"].dtype == np.float64 and got["neighbours"].dtype == np.int64
    assert len(got["score"]) == len(want)
    for i, w in enumerate(want):
        assert got["score"][i] == pytest.approx(w["score"], abs=1e-12)
        assert got["baseline"][i] == pytest.approx(w["baseline"], abs=1e-12)
        assert got["known_fraction"][i] == pytest.approx(w["known_fraction"], abs=1e-12)
        if "nearby_matching" in w:
            assert got["nearby_matching"][i] == pytest.approx(w["nearby_matching"], abs=1e-12)
        else:
            assert np.isnan(got["nearby_matching"][i])
        assert got["status"][i] == w["status"]
        assert got["neighbours"][i] == w["neighbours"]
    # The same grasps as matrices, and the database given by path. A matrix's rounding moves
    # a pose by about 1e-7 m, which can move an observed point into the next cell of a grid
    # (a grasp of the planner's lies where that changes its score by 5e-4): most scores are
    # equal, none far off (a transposed rotation would change them all).
    again = graspmatch.Evaluator(str(scene / "db.gmdb")).evaluate(
        matrices(rows), points=points, viewpoint=viewpoint
    )
    np.testing.assert_allclose(again["score"], got["score"], atol=2e-3)
    assert np.sum(np.abs(again["score"] - got["score"]) < 1e-9) >= len(rows) - 1


def test_plan_equals_the_cli(scene):
    rows, records = grasps_of(scene / "plan.json")
    points, viewpoint = graspmatch.read_cloud(scene / "scene" / "cloud.pcd")
    ev = graspmatch.Evaluator(scene / "db.gmdb")
    p = ev.plan(points=points, viewpoint=viewpoint, top=8)
    assert p["grasps"].shape == (len(records), 7)
    np.testing.assert_allclose(p["grasps"], rows, atol=1e-6)
    np.testing.assert_allclose(p["score"], [r["score"] for r in records], atol=1e-12)
    assert list(p["score"]) == sorted(p["score"], reverse=True)


def test_a_ball_too_wide_is_refused_with_the_reason(scene):
    # A 12 cm sphere of points on a table, seen from above: wider than the 8.3 cm opening.
    rng = np.random.default_rng(1)
    v = rng.normal(size=(4000, 3))
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    ball = v * 0.06 + [0.0, 0.0, 0.06]
    ball = ball[ball[:, 2] > 0.03]
    xs, ys = np.meshgrid(np.linspace(-0.3, 0.3, 120), np.linspace(-0.3, 0.3, 120))
    table = np.stack([xs.ravel(), ys.ravel(), np.zeros(xs.size)], axis=1)
    p = graspmatch.Evaluator(scene / "db.gmdb").plan(
        points=np.vstack([ball, table]), viewpoint=[0.0, 0.0, 0.8]
    )
    assert p["grasps"].shape == (0, 7)
    assert p["refusals"], p


def test_extract_grid_from_a_depth_image():
    # A camera 0.5 m above a flat floor, looking straight down: the floor is at depth 0.5.
    k = [300.0, 300.0, 79.5, 59.5]
    depth = np.full((120, 160), 0.5, dtype=np.float32)
    camera = np.array([[1, 0, 0, 0], [0, -1, 0, 0], [0, 0, -1, 0.5], [0, 0, 0, 1]], float)
    # A top-down grasp (approach -z) centred 2 cm above the floor.
    grasp = np.array([[0, 0, 1, 0], [0, 1, 0, 0], [-1, 0, 0, 0.02], [0, 0, 0, 1]], float)
    g = graspmatch.extract_grid(grasp, depth=depth, intrinsics=k, camera_pose=camera)
    assert g.shape == (40, 40, 40) and g.dtype == np.int8
    assert set(np.unique(g)) <= {-1, 0, 1}
    # Along the approach (i, gripper x = world -z): empty above the floor, then the floor,
    # then unknown below it. The cell centres are 3 mm apart; the floor is 2 cm past the
    # centre, at i = 26.
    column = g[:, 20, 20]
    assert (column[:24] == 0).all(), column
    assert 1 in column[24:29], column
    assert (column[30:] == -1).all(), column


def test_bad_input_raises_value_error_with_the_reason(scene):
    ev = graspmatch.Evaluator(scene / "db.gmdb")
    pts = np.zeros((10, 3))
    vp = [0.0, 0.0, 1.0]
    cases = [
        (np.zeros((2, 6)), "(M, 7)"),
        (np.array([[0, 0, 0, 0, 0, 0, 2.0]]), "unit quaternion"),
        (np.array([[np.nan, 0, 0, 0, 0, 0, 1.0]]), "non-finite"),
        ([["a"] * 7], "not an array of numbers"),
    ]
    for grasps, reason in cases:
        with pytest.raises(ValueError, match=reason.replace("(", r"\(").replace(")", r"\)")):
            ev.evaluate(grasps, points=pts, viewpoint=vp)
    with pytest.raises(ValueError, match="viewpoint"):
        ev.evaluate(np.array([[0, 0, 0, 0, 0, 0, 1.0]]), points=pts)
    with pytest.raises(ValueError, match="no sensor input"):
        ev.evaluate(np.array([[0, 0, 0, 0, 0, 0, 1.0]]))
    with pytest.raises(ValueError, match="viewpoint must be 3 finite numbers"):
        ev.evaluate(np.array([[0, 0, 0, 0, 0, 0, 1.0]]), points=pts, viewpoint=[0, np.inf, 0])
    with pytest.raises(ValueError, match="unknown preset"):
        graspmatch.Evaluator(scene / "db.gmdb", preset="nope")
    with pytest.raises(ValueError, match="needs a calibrated database"):
        graspmatch.Evaluator(scene / "db.gmdb", score="probability")
    with pytest.raises(OSError, match="missing.gmdb"):
        graspmatch.Database(scene / "missing.gmdb")
    bad = scene / "bad.gmdb"
    bad.write_bytes(b"not a database")
    with pytest.raises(ValueError, match="bad.gmdb"):
        graspmatch.Database(bad)
    with pytest.raises(ValueError, match="top and candidates"):
        ev.plan(points=pts, viewpoint=vp, top=0)


def test_build_database_equals_the_cli_build(scene, tmp_path):
    calls = []
    r = graspmatch.build_database(
        [scene / "objs"], tmp_path / "py.gmdb", progress=lambda *a: calls.append(a)
    )
    assert r["grids"] == len(graspmatch.Database(scene / "db.gmdb"))
    assert [o["name"] for o in r["objects"]] == ["gen_00013_box.stl", "gen_00014_cylinder.stl"]
    # The same request as `build-db --objects objs`: the same bytes.
    assert (tmp_path / "py.gmdb").read_bytes() == (scene / "db.gmdb").read_bytes()
    stages = {c[0] for c in calls}
    assert stages == {"objects"}
    assert calls[-1][1] == calls[-1][2] == 2


def test_an_exception_in_progress_stops_the_build_and_writes_nothing(scene, tmp_path):
    def stop(stage, done, total):
        if done >= 1:
            raise RuntimeError("enough")

    with pytest.raises(RuntimeError, match="enough"):
        graspmatch.build_database([scene / "objs"], tmp_path / "no.gmdb", progress=stop)
    assert not (tmp_path / "no.gmdb").exists()
    with pytest.raises(ValueError, match="unknown gripper"):
        graspmatch.build_database([scene / "objs"], tmp_path / "no.gmdb", gripper="hand")
    with pytest.raises(ValueError, match="max_opening_m"):
        graspmatch.build_database(
            [scene / "objs"], tmp_path / "no.gmdb",
            gripper=dict(graspmatch.Database(scene / "db.gmdb").info()["gripper"], max_opening_m=-1.0),
        )
    with pytest.raises(OSError, match="nowhere"):
        graspmatch.build_database([scene / "nowhere"], tmp_path / "no.gmdb")


def test_a_simulated_depth_view_scores_as_the_cli_scores_it(scene, tmp_path):
    # Render the box with the package, plan on the render, and score the plan both here
    # (depth array) and with the CLI (the same depth as a 16-bit PNG of millimetres; the
    # Kinect model quantises to 1 mm, so nothing is lost).
    v, f = stl(scene / "objs" / "gen_00013_box.stl")
    v = v - [v[:, 0].mean(), v[:, 1].mean(), v[:, 2].min()]
    view = graspmatch.simulate_depth([(v, f)], eye=[0.5, -0.3, 0.5], target=[0, 0, 0.03])
    depth = view["depth"]
    assert depth.shape == (480, 640) and depth.dtype == np.float32
    assert (depth > 0).mean() > 0.5
    ev = graspmatch.Evaluator(scene / "db.gmdb")
    sensor = dict(depth=depth, intrinsics=view["intrinsics"], camera_pose=view["camera_pose"])
    plan = ev.plan(top=6, **sensor)
    assert len(plan["grasps"]) > 0, plan["refusals"]
    got = ev.evaluate(plan["grasps"], **sensor)
    np.testing.assert_allclose(got["score"], plan["score"], atol=1e-12)
    mm = np.rint(depth * 1000.0).astype(np.uint16)
    np.testing.assert_allclose(mm / 1000.0, depth, atol=1e-6)
    write_png16(tmp_path / "depth.png", mm)
    fx, fy, cx, cy = view["intrinsics"]
    (tmp_path / "k.json").write_text(json.dumps(
        {"width": 640, "height": 480, "fx": fx, "fy": fy, "cx": cx, "cy": cy}))
    m = view["camera_pose"]
    (tmp_path / "cam.json").write_text(json.dumps(
        {"position": list(m[:3, 3]), "orientation": quaternion(m[:3, :3])}))
    (tmp_path / "g.json").write_text(json.dumps({"grasps": [
        {"id": f"g{i}", "position": list(g[:3]), "orientation": list(g[3:])}
        for i, g in enumerate(plan["grasps"])]}))
    out = cli("evaluate", "--db", scene / "db.gmdb", "--grasps", "g.json", "--depth", "depth.png",
              "--intrinsics", "k.json", "--camera-pose", "cam.json", cwd=tmp_path)
    want = [s["score"] for s in json.loads(out)["scores"]]
    # The camera pose went through a matrix and back to a quaternion here: a ray may land
    # in the next cell, so scores agree closely rather than to the last bit.
    np.testing.assert_allclose(got["score"], want, atol=0.005)
    assert np.isclose(got["score"], want, atol=1e-9).mean() >= 0.5
    with pytest.raises(ValueError, match="face index"):
        graspmatch.simulate_depth([(v, f + 10**6)], eye=[1, 0, 0], target=[0, 0, 0])


def write_png16(path, a):
    """A 16-bit greyscale PNG of `a` (no Pillow needed)."""
    import struct
    import zlib

    def chunk(kind, data):
        c = kind + data
        return struct.pack(">I", len(data)) + c + struct.pack(">I", zlib.crc32(c) & 0xFFFFFFFF)

    h, w = a.shape
    raw = b"".join(b"\x00" + row.astype(">u2").tobytes() for row in a)
    Path(path).write_bytes(
        b"\x89PNG\r\n\x1a\n"
        + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 16, 0, 0, 0, 0))
        + chunk(b"IDAT", zlib.compress(raw))
        + chunk(b"IEND", b"")
    )


def quaternion(r):
    """[x, y, z, w] of a rotation matrix."""
    w = np.sqrt(max(0.0, 1 + r[0, 0] + r[1, 1] + r[2, 2])) / 2
    x = np.sqrt(max(0.0, 1 + r[0, 0] - r[1, 1] - r[2, 2])) / 2
    y = np.sqrt(max(0.0, 1 - r[0, 0] + r[1, 1] - r[2, 2])) / 2
    z = np.sqrt(max(0.0, 1 - r[0, 0] - r[1, 1] + r[2, 2])) / 2
    x = np.copysign(x, r[2, 1] - r[1, 2])
    y = np.copysign(y, r[0, 2] - r[2, 0])
    z = np.copysign(z, r[1, 0] - r[0, 1])
    q = np.array([x, y, z, w])
    return list(q / np.linalg.norm(q))


def stl(path):
    """Vertices and faces of a binary STL (what trimesh would give, without it)."""
    data = Path(path).read_bytes()
    n = int.from_bytes(data[80:84], "little")
    tri = np.frombuffer(data[84 : 84 + 50 * n], dtype=np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")]))
    v = tri["v"].reshape(-1, 3).astype(np.float64)
    return v, np.arange(len(v)).reshape(-1, 3)


def test_the_trimesh_example_plans_and_scores(scene):
    pytest.importorskip("trimesh")
    r = subprocess.run(
        [sys.executable, str(EXAMPLES / "evaluate_mesh.py"), str(scene / "db.gmdb"),
         str(scene / "objs" / "gen_00013_box.stl")],
        capture_output=True, text=True,
    )
    assert r.returncode == 0, r.stderr + r.stdout
    assert "planned 0" in r.stdout and "moved +1 cm z" in r.stdout, r.stdout


def test_the_open3d_example(scene):
    pytest.importorskip("open3d")
    points, viewpoint = graspmatch.read_cloud(scene / "scene" / "cloud.pcd")
    r = subprocess.run(
        [sys.executable, str(EXAMPLES / "open3d_cloud.py"), str(scene / "db.gmdb"),
         str(scene / "scene" / "cloud.pcd"), str(scene / "plan.json"), *map(str, viewpoint)],
        capture_output=True, text=True,
    )
    assert r.returncode == 0, r.stderr
    assert "p0" in r.stdout
