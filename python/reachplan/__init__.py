"""reachplan: where a mobile manipulator's base must stop, in which order, and which arm
configuration and trajectory reach each of many 5-D targets (a point plus a tool direction).

    import reachplan
    plan = reachplan.plan()                       # the paper's wing, built in
    plan.base_poses                               # (C, 3): x, y (m), yaw (rad)
    plan.write("out")                             # plan.json, trajectory.yaml, plan.mcap, report.html, ...

Every function releases the GIL while it computes. Errors raise :class:`ReachplanError` with the
command line's one-line message. numpy is imported only when an array is made.
"""

from __future__ import annotations

import json as _json
import os as _os
from typing import Any, Optional, Sequence, Union

from . import _reachplan
from ._reachplan import Cover, Plan, ReachDatabase, ReachplanError, Robot, robots

__version__ = _reachplan.__version__

__all__ = [
    "Cover",
    "Plan",
    "ReachDatabase",
    "ReachplanError",
    "Robot",
    "cover",
    "ik",
    "plan",
    "reach_database",
    "robots",
    "tsp",
]

PathLike = Union[str, "_os.PathLike[str]"]


def _is_path(x: Any) -> bool:
    return isinstance(x, (str, bytes, _os.PathLike))


def _robot(robot: Union[Robot, PathLike, None]) -> Optional[Robot]:
    if robot is None or isinstance(robot, Robot):
        return robot
    text = _os.fspath(robot)
    if isinstance(text, bytes):
        text = text.decode()
    if text.endswith(".toml") or _os.path.sep in text:
        return Robot.load(text)
    if text.endswith(".urdf"):
        return Robot.from_urdf(text)
    return Robot.preset(text)


def plan(
    targets: Any = None,
    scene: Optional[PathLike] = None,
    robot: Union[Robot, PathLike, None] = None,
    *,
    scenario: Optional[str] = None,
    panel_targets: Optional[int] = None,
    config: Optional[PathLike] = None,
    names: Optional[Sequence[str]] = None,
    method: Optional[str] = None,
    progress: bool = True,
    **params: Any,
) -> Plan:
    """Plans a task through every stage (or up to ``stage=``), as ``reachplan plan`` does.

    targets: a targets file (CSV or JSON) or an array-like ``(N, 6)`` of x, y, z, dx, dy, dz
        (world frame, m; the tool's approach direction), named by ``names`` or t0001, ...
        Needs ``scene``.
    scene: a scene file (JSON): floor region, obstacles, workpiece, home.
    robot: a :class:`Robot`, a preset name, a robot file (``.toml``) or a URDF (an arm alone).
        Default: the run configuration's, else ``vs087-ridgeback-drill``.
    scenario: a built-in task (``wing``, ``wing-one-side``, ``panel``) when no targets are given
        (default ``wing``).
    config: a run configuration file (``reachplan init`` writes one); ``params`` override it.
    method: the placement method (``reachplan``, ``baseline1``, ``baseline2``, ``cluster-rtsp``).
    progress: report long stages on stderr.
    params: any parameter of the run configuration's ``[plan]`` table, by name (``grid_m=0.05``,
        ``dwell_s=1.0``, ``stage="cluster"``, ``seed=3``) or by path (``motion.dwell_s``);
        unknown or ambiguous names raise.
    """
    targets_path = None
    array = None
    if targets is not None:
        if _is_path(targets):
            targets_path = _os.fspath(targets)
        else:
            import numpy as np

            array = np.ascontiguousarray(targets, dtype=np.float64)
            if array.ndim != 2:
                raise ReachplanError(f"targets: an array of shape (N, 6), got shape {array.shape}")
    return _reachplan.plan(
        targets_path=targets_path,
        targets=array,
        names=list(names) if names is not None else None,
        scene_path=_os.fspath(scene) if scene is not None else None,
        robot=_robot(robot),
        scenario=scenario,
        panel_targets=panel_targets,
        config_path=_os.fspath(config) if config is not None else None,
        method=method,
        params_json=_json.dumps(params),
        progress=progress,
    )


def ik(
    robot: Union[Robot, str],
    position: Sequence[float],
    direction: Sequence[float],
    base: Optional[Sequence[float]] = None,
    roll_step_deg: float = 30.0,
):
    """Every IK configuration ``(K, 6)`` (rad) putting the tool tip at ``position`` with its z
    axis along ``direction`` (world frame), from base pose ``base = (x, y, yaw)`` (default: the
    robot's home), the roll about the tool axis sampled every ``roll_step_deg``."""
    r = _robot(robot)
    b = tuple(float(v) for v in base) if base is not None else None
    return _reachplan.ik(r, [float(v) for v in position], [float(v) for v in direction], b, roll_step_deg)


def reach_database(robot: Union[Robot, str], *, progress: bool = True, **params: Any) -> ReachDatabase:
    """The reachability database of ``robot`` for one polar band (built once, then cached):
    ``voxel_m``, ``polar_deg=(lo, hi)``, ``samples``, ``roll_step_deg``, ``j1_res_deg``."""
    if "polar_deg" in params:
        params["polar_deg"] = [float(v) for v in params["polar_deg"]]
    return _reachplan.reach_database(_robot(robot), _json.dumps(params), progress)


def cover(
    columns: Sequence[Sequence[int]],
    n_rows: Optional[int] = None,
    costs: Optional[Sequence[float]] = None,
    solver: str = "lrg",
    time_limit_s: float = 10.0,
    seed: int = 0,
) -> Cover:
    """A set cover: the cheapest columns covering every row, ``columns[j]`` listing the rows
    column ``j`` covers (unit costs by default). ``solver``: ``greedy``, ``lpr``, ``lrg``
    (Lagrangian relaxation, the default) or ``exact``."""
    cols = [[int(r) for r in c] for c in columns]
    c = [float(x) for x in costs] if costs is not None else None
    return _reachplan.cover(cols, n_rows, c, solver, time_limit_s, seed)


def tsp(points: Any, *, matrix: bool = False, seed: int = 0, iterations: Optional[int] = None, time_limit_s: float = 2.0):
    """A closed tour: ``(order, length)`` through points ``(N, 2 | 3)`` (Euclidean), or of a
    distance matrix ``(N, N)`` with ``matrix=True``. Deterministic for a seed and an iteration
    budget; the time limit is only a cap."""
    import numpy as np

    a = np.ascontiguousarray(points, dtype=np.float64)
    if a.ndim != 2:
        raise ReachplanError(f"points: an array of shape (N, 2 | 3), got shape {a.shape}")
    return _reachplan.tsp(a, matrix, seed, iterations, time_limit_s)
