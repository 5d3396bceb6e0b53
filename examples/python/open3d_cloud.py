"""Score the grasps of a grasps file (INTERFACE.md) on a point cloud read with Open3D.

    python examples/python/open3d_cloud.py DATABASE.gmdb CLOUD.pcd GRASPS.json VX VY VZ

VX VY VZ: the sensor's position in the cloud's frame (Open3D does not keep a PCD's
VIEWPOINT). Needs `pip install open3d`.
"""

import json
import sys

import numpy as np

import graspmatch

try:
    import open3d as o3d
except ImportError:  # pragma: no cover - depends on the machine
    o3d = None


def main(db_path, cloud_path, grasps_path, *viewpoint):
    if o3d is None:
        print("this example needs Open3D: pip install open3d")
        return 2
    cloud = o3d.io.read_point_cloud(cloud_path)
    points = np.asarray(cloud.points)
    grasps = json.load(open(grasps_path))["grasps"]
    rows = np.array([g["position"] + g["orientation"] for g in grasps])
    r = graspmatch.Evaluator(db_path).evaluate(
        rows, points=points, viewpoint=[float(v) for v in viewpoint]
    )
    for g, s, st in zip(grasps, r["score"], r["status"]):
        print(f"{g['id']:<10} {s:6.3f}  {st}")
    return 0


if __name__ == "__main__":
    sys.exit(main(*sys.argv[1:]))
