#!/usr/bin/env python3
"""Where a returned grasp touches the true mesh, and whether the view saw that part.

For scenes written by `graspmatch experiment plan --save-scenes DIR`: samples the true mesh
(object-0.stl), moves the samples into the gripper frame of the grasp of the given rank, and
for every gripper box (the default PR2 gripper of INTERFACE.md) that holds samples prints how
deep they are, how far behind the observed surface along the camera's rays, and how far from
the nearest observed point. Needs numpy and pillow.

    python3 scripts/touching.py DIR/scene-004:2 [SCENE:RANK ...]
    python3 scripts/touching.py --all DIR      # every grasp result.json marks as colliding
"""
import glob
import json
import struct
import sys

import numpy as np
from PIL import Image

# Gripper frame, metres (INTERFACE.md, the default gripper): +x approach, +y closing.
BOXES = {
    "finger +y": ([-0.021, 0.0415, -0.010], [0.021, 0.0515, 0.010]),
    "finger -y": ([-0.021, -0.0515, -0.010], [0.021, -0.0415, 0.010]),
    "palm": ([-0.061, -0.0515, -0.025], [-0.021, 0.0515, 0.025]),
}


def read_stl(path):
    data = open(path, "rb").read()
    if data[:5] == b"solid" and b"facet" in data[:512]:
        sys.exit(f"{path}: ASCII STL is not read here (the benchmark writes binary)")
    n = struct.unpack("<I", data[80:84])[0]
    rec = np.dtype([("n", "<3f4"), ("v", "<9f4"), ("a", "<u2")])
    return np.frombuffer(data[84 : 84 + 50 * n], dtype=rec)["v"].reshape(n, 3, 3).astype(float)


def rotation(q):
    x, y, z, w = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def surface_samples(tri, per_triangle=40, seed=0):
    u = np.random.default_rng(seed).random((len(tri), per_triangle, 2))
    flip = u.sum(-1) > 1
    u[flip] = 1 - u[flip]
    e1, e2 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    pts = tri[:, 0, None] + u[..., :1] * e1[:, None] + u[..., 1:] * e2[:, None]
    return np.concatenate([pts.reshape(-1, 3), tri.reshape(-1, 3)])


def analyse(scene, rank):
    result = json.load(open(f"{scene}/result.json"))
    grasp = next((g for g in result["grasps"] if g["rank"] == rank), None)
    if grasp is None:
        sys.exit(f"{scene}/result.json: no grasp of rank {rank}")
    t, rot = np.array(grasp["pose"][0]), rotation(grasp["pose"][1])
    pts = surface_samples(read_stl(f"{scene}/object-0.stl"))
    local = (pts - t) @ rot
    cam = json.load(open(f"{scene}/camera_pose.json"))
    k = json.load(open(f"{scene}/intrinsics.json"))
    rc, tc = rotation(cam["orientation"]), np.array(cam["position"])
    depth = np.asarray(Image.open(f"{scene}/depth.png"), dtype=float) / 1000.0
    vy, ux = np.nonzero(depth > 0)
    z = depth[vy, ux]
    observed = np.stack([(ux - k["cx"]) * z / k["fx"], (vy - k["cy"]) * z / k["fy"], z], 1)
    observed = observed @ rc.T + tc
    # The benchmark's table is the plane z = 0: what stands on it is the object.
    observed = observed[observed[:, 2] > 0.004]
    print(f"{scene} rank {rank}: held {grasp['held']}, score {grasp['score']:.3f}")
    for name, (lo, hi) in BOXES.items():
        inside = np.all((local > lo) & (local < hi), axis=1)
        if not inside.any():
            continue
        p, q = pts[inside], local[inside]
        depth_in = np.minimum(q - lo, hi - q).min(1)
        pc = (p - tc) @ rc
        u = np.round(k["fx"] * pc[:, 0] / pc[:, 2] + k["cx"]).astype(int)
        v = np.round(k["fy"] * pc[:, 1] / pc[:, 2] + k["cy"]).astype(int)
        ok = (u >= 0) & (u < k["width"]) & (v >= 0) & (v < k["height"])
        seen_depth = np.where(ok, depth[v.clip(0, k["height"] - 1), u.clip(0, k["width"] - 1)], 0)
        behind = pc[:, 2] - seen_depth
        few = p[:: max(1, len(p) // 50)]
        nearest = np.sqrt(((few[:, None] - observed[None]) ** 2).sum(-1)).min(1)
        print(
            f"  {name}: {inside.sum()} samples, up to {depth_in.max() * 1000:.1f} mm deep, "
            f"{(np.abs(behind) < 0.004).sum()} on the observed surface, "
            f"{behind.min() * 1000:.0f}-{behind.max() * 1000:.0f} mm behind it along the rays, "
            f"{nearest.min() * 1000:.0f}-{nearest.max() * 1000:.0f} mm from the nearest observed point"
        )


def main(args):
    if not args:
        sys.exit(__doc__)
    if args[0] == "--all":
        for result in sorted(glob.glob(f"{args[1]}/scene-*/result.json")):
            for g in json.load(open(result))["grasps"]:
                if g["collides"]:
                    analyse(result.rsplit("/", 1)[0], g["rank"])
        return
    for a in args:
        scene, _, rank = a.rpartition(":")
        analyse(scene, int(rank))


if __name__ == "__main__":
    main(sys.argv[1:])
