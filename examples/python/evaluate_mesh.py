"""Load an object mesh with trimesh, stand it on a table, simulate one noisy depth view,
plan grasps on it with graspmatch and score a few perturbed copies of the best one.

    python examples/python/evaluate_mesh.py DATABASE.gmdb MESH.stl
"""

import sys

import numpy as np
import trimesh

import graspmatch


def main(db_path, mesh_path):
    mesh = trimesh.load(mesh_path, force="mesh")
    # Stand it on the table z = 0, centred at the origin.
    lo, hi = mesh.bounds
    mesh.apply_translation([-(lo[0] + hi[0]) / 2, -(lo[1] + hi[1]) / 2, -lo[2]])
    view = graspmatch.simulate_depth(
        [(mesh.vertices, mesh.faces)], eye=[0.5, -0.3, 0.5], target=[0, 0, 0.03]
    )
    evaluator = graspmatch.Evaluator(db_path)
    sensor = dict(depth=view["depth"], intrinsics=view["intrinsics"], camera_pose=view["camera_pose"])
    plan = evaluator.plan(top=5, **sensor)
    if len(plan["grasps"]) == 0:
        print("no grasp:", "; ".join(plan["refusals"]))
        return 1
    print(f"{'grasp':<12} {'score':>6} {'matching':>8} {'baseline':>8}  status")
    for i, g in enumerate(plan["grasps"]):
        print(f"planned {i:<4} {plan['score'][i]:6.3f} {plan['matching'][i]:8.3f} {plan['baseline'][i]:8.3f}  {plan['status'][i]}")
    # The best grasp moved 1 cm along each axis of the world.
    best = plan["grasps"][0]
    moved = np.array([best + np.r_[d, 0, 0, 0, 0] for d in 0.01 * np.eye(3)])
    r = evaluator.evaluate(moved, **sensor)
    for i, axis in enumerate("xyz"):
        print(f"moved +1 cm {axis} {r['score'][i]:6.3f} {r['matching'][i]:8.3f} {r['baseline'][i]:8.3f}  {r['status'][i]}")
    return 0


if __name__ == "__main__":
    sys.exit(main(*sys.argv[1:3]))
