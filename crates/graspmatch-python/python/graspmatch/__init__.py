"""graspmatch: will a parallel-jaw grasp hold?

Graspable feature matching (Zhang, Ciocarlie, Hsiao, "Grasp Evaluation With Graspable
Feature Matching") from Python: a grid of occupied, empty and unknown cells around each
grasp, traced from a depth camera's point cloud or image, matched against a database of
grids whose outcome is known. The same settings and scores as the ``graspmatch`` CLI.

Poses are ``world_from_gripper`` in the frame of the sensor data, as ``(M, 7)`` rows
``[x, y, z, qx, qy, qz, qw]`` (metres, unit quaternion) or ``(M, 4, 4)`` matrices; the
gripper frame is INTERFACE.md's (x: approach, palm to fingertips; y: closing axis).

>>> import graspmatch
>>> db = graspmatch.Database("objects.gmdb")                     # doctest: +SKIP
>>> ev = graspmatch.Evaluator(db)                                 # doctest: +SKIP
>>> points, viewpoint = graspmatch.read_cloud("scene.pcd")        # doctest: +SKIP
>>> ev.evaluate(grasps, points=points, viewpoint=viewpoint)["score"]  # doctest: +SKIP
"""

from ._native import (
    Database,
    Evaluator,
    __version__,
    build_database,
    extract_grid,
    read_cloud,
    simulate_depth,
)

__all__ = [
    "Database",
    "Evaluator",
    "build_database",
    "extract_grid",
    "read_cloud",
    "simulate_depth",
    "__version__",
]
