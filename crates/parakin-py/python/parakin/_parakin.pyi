"""Type stubs of the native module parakin._parakin (re-exported by the package parakin)."""

from __future__ import annotations

from os import PathLike
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

ArrayLike = npt.ArrayLike
FloatArray = npt.NDArray[np.float64]
Gain = Union[float, Sequence[float]]

__version__: str
METHODS: List[str]
SAMPLE_BUDGET: int

class ParakinError(ValueError): ...
class RobotError(ParakinError): ...
class UnreachableError(ParakinError): ...
class EstimatorError(ParakinError): ...
class PathError(ParakinError): ...
class ScenarioError(ParakinError): ...
class CalibrationError(ParakinError): ...
class FileError(ParakinError): ...

class Robot:
    """A planar, redundantly actuated parallel robot (immutable)."""

    @staticmethod
    def builtin(name: str) -> Robot:
        """A built-in robot: paper, paper3, ring3 .. ring8."""
    @staticmethod
    def builtin_names() -> List[str]: ...
    @staticmethod
    def from_file(path: Union[str, PathLike[str]]) -> Robot:
        """A robot file (TOML), validated."""
    @staticmethod
    def from_toml(text: str) -> Robot:
        """A robot from a robot file's text, validated."""
    @property
    def name(self) -> str: ...
    @property
    def n_legs(self) -> int: ...
    @property
    def is_redundant(self) -> bool: ...
    @property
    def home(self) -> FloatArray:
        """The home pose (x, y, psi)."""
    @property
    def gravity(self) -> Tuple[float, float]: ...
    @property
    def characteristic_length(self) -> float: ...
    @property
    def platform(self) -> Dict[str, Any]: ...
    @property
    def legs(self) -> List[Dict[str, Any]]: ...
    def to_toml(self) -> str: ...
    def __eq__(self, other: object) -> bool: ...
    def to_mjcf(self) -> str:
        """The robot as a MuJoCo model (MJCF XML)."""
    def ik(self, poses: ArrayLike, unwrap: bool = False) -> FloatArray:
        """Inverse kinematics (eq. 22): (N, 3) poses -> (N, n) drive readings [rad]."""
    def passive(self, poses: ArrayLike) -> FloatArray:
        """The passive angles phi_i of eq. (16): (N, 3) poses -> (N, n) [rad]."""
    def jacobian(self, pose: ArrayLike) -> FloatArray:
        """J1 = dq1/dx (eq. 23) at one pose: (n, 3)."""
    def conditioning(self, pose: ArrayLike) -> Dict[str, Any]:
        """condition_number, sigma_min, sigma_max and leg_sine at one pose."""
    def condition_number(self, poses: ArrayLike) -> Union[float, FloatArray]:
        """The scaled J1's condition number at each pose."""
    def workspace(
        self, resolution: int = 100, psi: float = 0.0, psi_samples: int = 72, max_condition: float = 100.0
    ) -> Dict[str, np.ndarray]:
        """x, y, reachable, condition, orientation_range over the base joints' box."""
    def fk(
        self,
        q: ArrayLike,
        method: str = "newton",
        ts: Optional[float] = None,
        gain: Optional[Gain] = None,
        start: Optional[ArrayLike] = None,
        desired: Optional[ArrayLike] = None,
        dq: Optional[ArrayLike] = None,
        epsilon: Optional[float] = None,
        max_iterations: Optional[int] = None,
        compensate_lead: bool = False,
        max_drive_step: Optional[float] = None,
        ddq: Optional[ArrayLike] = None,
        rates: bool = False,
        counts: Optional[int] = None,
        calibration_tolerance: Optional[float] = None,
        max_condition: Optional[float] = None,
    ) -> Tuple[Any, ...]:
        """Direct kinematics over (N, n) drive readings: (poses (N, 3), status (N,)), and with
        rates=True also (velocities (N, 3), accelerations (N, 3)), NaN where a row has none.
        A long feedback run is split over the cores, with the bits of one core."""
    def forward_dynamics(self, pose: ArrayLike, velocity: ArrayLike, torques: ArrayLike) -> FloatArray:
        """The platform's acceleration (eq. 2) under drive torques."""
    def inverse_dynamics(
        self,
        pose: ArrayLike,
        velocity: ArrayLike,
        acceleration: ArrayLike,
        distribution: str = "minimum-norm",
        torque_min: float = 0.0,
        wrench: bool = False,
    ) -> FloatArray:
        """The drive torques (n) of a platform acceleration at a state (eq. 2), split as
        `distribution` says; with wrench=True the wrench J1^T u (3) they give."""
    def integrate(
        self,
        torques: ArrayLike,
        h: float,
        start: Optional[ArrayLike] = None,
        velocity: Optional[ArrayLike] = None,
        substeps: int = 1,
    ) -> Dict[str, FloatArray]:
        """The plant's open-loop motion (eq. 3, RK4) under (N, n) torques held for h each."""

class Estimator:
    """A direct-kinematics estimator stepped sample by sample."""

    def __init__(
        self,
        robot: Robot,
        method: str = "feedback",
        ts: Optional[float] = None,
        gain: Optional[Gain] = None,
        epsilon: Optional[float] = None,
        max_iterations: Optional[int] = None,
        compensate_lead: bool = False,
        max_drive_step: Optional[float] = None,
        counts: Optional[int] = None,
        calibration_tolerance: Optional[float] = None,
    ) -> None: ...
    @property
    def method(self) -> str: ...
    @property
    def pose(self) -> FloatArray: ...
    @property
    def velocity(self) -> Optional[FloatArray]: ...
    @property
    def acceleration(self) -> Optional[FloatArray]: ...
    def reset(self, pose: ArrayLike, q: ArrayLike) -> None: ...
    def start(
        self,
        pose: ArrayLike,
        q: ArrayLike,
        dq: Optional[ArrayLike] = None,
        desired: Optional[ArrayLike] = None,
        ddq: Optional[ArrayLike] = None,
    ) -> str: ...
    def step(
        self,
        q: ArrayLike,
        dq: Optional[ArrayLike] = None,
        desired: Optional[ArrayLike] = None,
        missed: int = 0,
        ddq: Optional[ArrayLike] = None,
    ) -> str: ...
    def __copy__(self) -> "Estimator": ...
    def __deepcopy__(self, memo: Any) -> "Estimator": ...

def _plan(
    source: str,
    origin_name: str,
    gcode: bool,
    ts: float,
    robot: Optional[Robot] = None,
    limits: Optional[Dict[str, Optional[float]]] = None,
    origin: Optional[Tuple[float, float]] = None,
    scale: float = 1.0,
    stop_at_curvature_jumps: bool = False,
    max_condition: Optional[float] = None,
    max_samples: int = 10_000_000,
    dynamics: bool = False,
) -> Dict[str, Any]: ...
def _simulate(
    text: str, origin_name: str, base: Union[str, PathLike[str]], max_periods: int = 10_000_000
) -> Dict[str, Any]: ...
def _time_rust_fk(
    robot: Robot, q: ArrayLike, method: str, ts: float, repeats: int = 5, threads: Optional[int] = None
) -> List[float]: ...
