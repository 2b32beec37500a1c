"""parakin: kinematics, direct kinematics, path planning and simulation of planar, redundantly
actuated parallel robots (after Böhm, Belda and Valášek, "The Direct Kinematics for Path Control
of Redundant Parallel Robots").

The work is done in Rust over whole arrays, with the GIL released:

>>> import numpy as np, parakin
>>> robot = parakin.Robot.builtin("paper")
>>> q = robot.ik([[0.55, 0.45, 0.1], [0.5, 0.5, 0.0]])          # (N, 3) poses -> (N, 4) drive angles
>>> poses, status = robot.fk(q, method="newton")                  # back again
>>> bool(np.allclose(poses, [[0.55, 0.45, 0.1], [0.5, 0.5, 0.0]], atol=1e-12))
True

Units are SI: metres, radians, seconds, kilograms, newton metres. Errors are exceptions derived
from :class:`ParakinError`, itself a ``ValueError``, with the library's messages (what is wrong
and where).
"""

from __future__ import annotations

import json
import numbers
import os
import warnings
from typing import Any, Dict, Optional, Tuple, Union

from ._parakin import (  # noqa: F401  (re-exported)
    METHODS,
    SAMPLE_BUDGET,
    CalibrationError,
    Estimator,
    EstimatorError,
    FileError,
    ParakinError,
    PathError,
    Robot,
    RobotError,
    ScenarioError,
    UnreachableError,
    __version__,
)
from . import _parakin

__all__ = [
    "Robot",
    "Estimator",
    "plan",
    "simulate",
    "METHODS",
    "SAMPLE_BUDGET",
    "ParakinError",
    "RobotError",
    "UnreachableError",
    "EstimatorError",
    "PathError",
    "ScenarioError",
    "CalibrationError",
    "FileError",
]

_GCODE_EXTENSIONS = (".ngc", ".gcode", ".nc", ".tap")


def _read_text(path: str, what: str) -> str:
    try:
        with open(path, encoding="utf-8") as f:
            return f.read()
    except OSError as e:
        raise FileError(f"cannot read {what} {path}: {e.strerror or e}") from None
    except UnicodeDecodeError as e:
        raise FileError(f"{path}: not a text file ({e.reason} at byte {e.start})") from None


def _looks_like_gcode(text: str) -> bool:
    for line in text.splitlines():
        line = line.strip()
        if not line or line[0] in "(;%":
            continue
        return len(line) > 1 and line[0].upper() in "GMNOXYFTS" and (line[1].isdigit() or line[1] in " -")
    return False


def _name(path: Any, what: str) -> str:
    if isinstance(path, bytes):
        return os.fsdecode(path)
    try:
        return os.fspath(path)
    except TypeError:
        raise ParakinError(f"{what} must be a file name or a file's text, got {type(path).__name__}") from None


def _number(value: Any, what: str, error: type) -> float:
    """``value`` as a float, or ``error`` naming ``what`` (``float("x")`` would not say which)."""
    if isinstance(value, (str, bytes)):
        raise error(f"{what} must be a number, got the string {value!r}")
    try:
        return float(value)
    except (TypeError, ValueError):
        raise error(f"{what} must be a number, got {type(value).__name__}") from None


def _count(value: Any, what: str, error: type) -> int:
    """``value`` as an int (an integer, or a float that is one), or ``error`` naming ``what``."""
    if not isinstance(value, bool) and isinstance(value, numbers.Integral):
        return int(value)
    if not isinstance(value, bool) and isinstance(value, numbers.Real) and float(value).is_integer():
        return int(value)
    raise error(f"{what} must be a whole number, got {value!r}")


def _missing(name: str, looks_like_text: bool) -> bool:
    """Whether a one-line argument that names no file is a mistyped file name rather than text."""
    return "\n" not in name and not os.path.exists(name) and not looks_like_text


def plan(
    path: Union[str, os.PathLike],
    ts: float,
    robot: Optional[Robot] = None,
    *,
    gcode: Optional[bool] = None,
    origin: Optional[Tuple[float, float]] = None,
    scale: float = 1.0,
    stop_at_curvature_jumps: bool = False,
    as_frame: Optional[bool] = None,
    speed: Optional[float] = None,
    accel: Optional[float] = None,
    omega: Optional[float] = None,
    alpha: Optional[float] = None,
    tolerance: Optional[float] = None,
    drive_speed: Optional[float] = None,
    drive_accel: Optional[float] = None,
    jerk: Optional[float] = None,
    dynamics: bool = False,
    torque_min: Optional[float] = None,
    max_condition: Optional[float] = None,
    max_samples: int = SAMPLE_BUDGET,
) -> Any:
    """Plan a path into a trajectory sampled every ``ts`` seconds (the paper's time law, eqs. 4-15).

    ``path`` is a path file (TOML), a G-code program (``*.ngc``, ``*.nc``, ``*.gcode``,
    ``*.tap``), ``"demo"`` (the built-in demonstration path), or the text of a path file or
    program itself (``gcode=True`` says it is G-code; otherwise it is guessed from its first
    line). ``robot`` places G-code (program zero at its home position unless ``origin``) and
    enables the drive limits.

    The limits (``speed`` [m/s], ``accel`` [m/s^2], ``omega`` [rad/s], ``alpha`` [rad/s^2],
    ``tolerance`` [m] of the corner blends, ``drive_speed`` [rad/s], ``drive_accel`` [rad/s^2],
    ``jerk`` [m/s^3], the cap on the platform's jerk in the plane), where given, replace the path file's and G-code's defaults.
    ``dynamics=True`` (with a robot) keeps every drive's torque within its ``torque_limit``, the
    torques of the dynamics model split optimally among the drives, and adds the columns
    ``tau1..tauN`` [N m]; ``torque_min`` [N m] then preloads them (every ``|tau_i| >= torque_min``,
    the signs never changing). With a robot every sample is
    checked against it as ``parakin plan --robot`` does: reach, the condition number of J1
    (``max_condition``, default 100) and the drive limits. ``max_samples`` (default ``SAMPLE_BUDGET``, 10^7) bounds the arrays
    (the command ``parakin plan`` streams any length to a file).

    Returns the trajectory's columns ``t, x, y, psi, vx, vy, omega, ax, ay, alpha, segment,
    line, motion`` (and with ``dynamics``, ``tau1..tauN``): a pandas DataFrame when pandas is installed (``as_frame=None``, the default,
    or ``True``), a dict of NumPy arrays otherwise (or with ``as_frame=False``). G-code warnings
    are issued as Python warnings.
    """
    name = _name(path, "path")
    if name == "demo":
        text, origin_name, is_gcode = "demo", "demo", False
    elif "\n" not in name and os.path.exists(name):
        text = _read_text(name, "path file")
        origin_name = name
        is_gcode = gcode if gcode is not None else name.lower().endswith(_GCODE_EXTENSIONS)
    elif _missing(name, "=" in name or _looks_like_gcode(name) or bool(gcode)):
        raise FileError(f"cannot read path file {name}: no such file (nor is it a path file's or a program's text)")
    else:
        text, origin_name = name, "path"
        is_gcode = gcode if gcode is not None else _looks_like_gcode(name)
    if origin is not None:
        try:
            origin = tuple(float(v) for v in origin)
        except (TypeError, ValueError):
            raise PathError(f"origin must be two numbers (x, y) [m], got {origin!r}") from None
        if len(origin) != 2 or not all(v == v and abs(v) != float("inf") for v in origin):
            raise PathError(f"origin must be two finite numbers (x, y) [m], got {origin!r}")
    limits = {
        "speed": speed,
        "accel": accel,
        "omega": omega,
        "alpha": alpha,
        "tolerance": tolerance,
        "drive_speed": drive_speed,
        "drive_accel": drive_accel,
        "jerk": jerk,
        "torque_min": torque_min,
    }
    arguments = (
        _number(ts, "ts", PathError),
        robot,
        {k: None if v is None else _number(v, k, PathError) for k, v in limits.items()},
        origin,
        _number(scale, "scale", PathError),
        stop_at_curvature_jumps,
        None if max_condition is None else _number(max_condition, "max_condition", PathError),
        _count(max_samples, "max_samples", PathError),
        bool(dynamics),
    )
    try:
        out = _parakin._plan(text, origin_name, is_gcode, *arguments)
    except PathError as e:
        if not is_gcode and _looks_like_gcode(text):
            # as `parakin plan` says of a program in a file of another name
            hint = "this looks like G-code: name it *.ngc, *.nc, *.gcode or *.tap, or pass gcode=True"
            raise PathError(f"{e} ({hint})") from None
        raise
    for w in out["warnings"]:
        warnings.warn(f"{origin_name}: {w}", stacklevel=2)
    return _frame(out["columns"], as_frame)


def _frame(columns: Dict[str, Any], as_frame: Optional[bool]) -> Any:
    if as_frame is False:
        return columns
    try:
        import pandas
    except ImportError:
        if as_frame:
            raise
        return columns
    return pandas.DataFrame(columns)


def simulate(
    scenario: Union[str, os.PathLike],
    *,
    base: Optional[Union[str, os.PathLike]] = None,
    max_periods: int = SAMPLE_BUDGET,
) -> Dict[str, Any]:
    """Run a scenario: closed-loop path control of a (miscalibrated) plant with encoders, the
    estimators beside it (the command ``parakin simulate`` without its files and plots).

    ``scenario`` is a scenario file (TOML) or its text; its file names are resolved against
    the file's folder (or ``base``, default the current folder, for text).

    Returns a dict of NumPy arrays, one row per control period: ``t`` (N), ``desired``,
    ``plant`` and ``plant_velocity`` (N, 3; ``desired`` is NaN in open loop, where there is no
    path), ``q`` and ``dq`` (N, n: the measured drive angles and velocities), ``torque`` (N, n,
    the applied torques [N m]), ``estimates`` (a dict: estimator name -> (N, 3) poses),
    ``status`` (estimator name -> N status strings), ``names`` (the estimators in order) and
    ``summary`` (the run's figures, as ``summary.json`` of the command). A run of more than
    ``max_periods`` periods is refused before it starts (the command ``parakin simulate`` streams
    any length to files). The G-code reader's notes on the scenario's path arrive as Python
    warnings (``UserWarning``), as ``plan``'s do.
    """
    name = _name(scenario, "scenario")
    if "\n" not in name and os.path.exists(name):
        text = _read_text(name, "scenario")
        folder = os.path.dirname(os.path.abspath(name))
        origin_name = name
    else:
        # (one line that names no file: text where it has TOML's marks, whose errors then show)
        if _missing(name, any(c in name for c in '=[]{}"')):
            raise FileError(f"cannot read scenario {name}: no such file (nor is it a scenario's text)")
        text, origin_name = name, "scenario"
        folder = os.path.abspath(os.fspath(base) if base is not None else os.getcwd())
    out = _parakin._simulate(text, origin_name, folder, _count(max_periods, "max_periods", ScenarioError))
    for note in out.pop("notes"):
        warnings.warn(note, stacklevel=2)
    out["summary"] = json.loads(out.pop("summary_json"))
    return out
