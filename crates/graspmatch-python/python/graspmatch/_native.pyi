"""Type stubs of graspmatch's native module."""

from os import PathLike
from typing import Any, Callable, Dict, List, Optional, Tuple, Union

import numpy as np
import numpy.typing as npt

_Path = Union[str, PathLike]
_Array = npt.ArrayLike

__version__: str

class Database:
    """A graspmatch database file, checked on opening and read into memory (a snapshot:
    the file changing afterwards changes nothing); with ``mmap=True`` memory-mapped instead
    (no copy, but a file truncated by another program while open kills the process)."""

    def __init__(self, path: _Path, mmap: bool = False) -> None: ...
    @staticmethod
    def open(path: _Path, mmap: bool = False) -> "Database": ...
    @property
    def mapped(self) -> bool: ...
    def __len__(self) -> int: ...
    @property
    def path(self) -> str: ...
    def info(self) -> Dict[str, Any]:
        """path, format_version, entries, side_m, levels, gripper, label_kind, objects,
        matching (JSON text), calibrated."""
        ...

class Evaluator:
    """Scores grasps against a database with settled settings."""

    def __init__(
        self,
        db: Union[Database, _Path],
        preset: Optional[str] = None,
        score: Optional[str] = None,
        labels: str = "stored",
        mode: str = "pruned",
    ) -> None: ...
    @property
    def config(self) -> str: ...
    @property
    def score_kind(self) -> str: ...
    def plan(
        self,
        *,
        points: Optional[_Array] = None,
        viewpoint: Optional[_Array] = None,
        depth: Optional[_Array] = None,
        intrinsics: Optional[_Array] = None,
        camera_pose: Optional[_Array] = None,
        top: int = 10,
        candidates: int = 500,
        region: Optional[_Array] = None,
        cluster: Optional[int] = None,
        seed: int = 1,
        min_score: Optional[float] = None,
    ) -> Dict[str, Any]:
        """grasps (K, 7), score, matching, baseline, known_fraction, status, cluster,
        refusals; best first."""
        ...
    def evaluate(
        self,
        grasps: _Array,
        *,
        points: Optional[_Array] = None,
        viewpoint: Optional[_Array] = None,
        depth: Optional[_Array] = None,
        intrinsics: Optional[_Array] = None,
        camera_pose: Optional[_Array] = None,
    ) -> Dict[str, Union[npt.NDArray[np.float64], npt.NDArray[np.int64], List[str]]]:
        """score, matching, baseline, known_fraction, nearby_matching (float64; NaN unless
        the calibration reads it), status (list of str), neighbours (int64), one per grasp."""
        ...

def build_database(
    meshes: List[_Path],
    out: _Path,
    *,
    gripper: Union[str, Dict[str, Any], None] = None,
    labels: str = "metric",
    preset: Optional[str] = None,
    seed: int = 1,
    scale: float = 1.0,
    progress: Optional[Callable[[str, int, int], Any]] = None,
) -> Dict[str, Any]:
    """Builds and writes a database; {grids, objects, skipped}."""
    ...

def extract_grid(
    grasp: _Array,
    *,
    points: Optional[_Array] = None,
    viewpoint: Optional[_Array] = None,
    depth: Optional[_Array] = None,
    intrinsics: Optional[_Array] = None,
    camera_pose: Optional[_Array] = None,
    cells: int = 40,
    side_m: float = 0.12,
) -> npt.NDArray[np.int8]:
    """(n, n, n) int8: 1 occupied, 0 empty, -1 unknown, indexed [i, j, k] along the
    gripper's x, y, z."""
    ...

def simulate_depth(
    meshes: List[Tuple[_Array, _Array]],
    *,
    eye: _Array,
    target: _Array,
    table_z: Optional[float] = 0.0,
    noise: str = "kinect",
    seed: int = 1,
) -> Dict[str, Any]:
    """depth (480, 640) float32 metres, intrinsics [fx, fy, cx, cy], camera_pose (4, 4)."""
    ...

def read_cloud(path: _Path) -> Tuple[npt.NDArray[np.float64], Optional[List[float]]]:
    """(points (N, 3), viewpoint or None) of a PCD or PLY file."""
    ...
