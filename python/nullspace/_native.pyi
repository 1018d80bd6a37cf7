"""Type stubs of nullspace's compiled module (``nullspace._native``); every name is
re-exported by ``nullspace``. tests/test_stubs.py keeps them in step with the module."""

from os import PathLike
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

ArrayLike = Union[npt.NDArray[np.float64], Sequence[float]]
Path = Union[str, PathLike]
Vector = npt.NDArray[np.float64]
Matrix = npt.NDArray[np.float64]

class SceneError(ValueError):
    """A scene file (or a controller configuration in its vocabulary) cannot be used."""

class ModelError(ValueError):
    """A robot description cannot be used (URDF file, link, joint, frame)."""

class ControlError(RuntimeError):
    """The controller refused a configuration, a reference, a stack change or a step."""

class RunError(RuntimeError):
    """A run could not start, or stopped before its end; ``run`` holds the partial Run."""

    run: "Run"

class RobotModel:
    """A robot's model: the chain from the URDF's root to a tip link, with its dynamics."""

    @staticmethod
    def from_urdf(
        path: Path, tip: str, package_dirs: Optional[Sequence[Path]] = None
    ) -> "RobotModel":
        """Loads the chain from the URDF's root link to ``tip``."""
    @property
    def nv(self) -> int:
        """Number of joints."""
    @property
    def name(self) -> str:
        """The URDF robot name."""
    @property
    def joint_names(self) -> List[str]:
        """The moving joints' names, root to tip."""
    @property
    def frame_names(self) -> List[str]:
        """Every frame (URDF link) name."""
    @property
    def tip(self) -> str:
        """The tip link's name."""
    @property
    def lower_limits(self) -> Vector:
        """Lower position limits (nv)."""
    @property
    def upper_limits(self) -> Vector:
        """Upper position limits (nv)."""
    @property
    def velocity_limits(self) -> Vector:
        """Velocity limits (nv; inf where none)."""
    @property
    def effort_limits(self) -> Vector:
        """Effort limits (nv; inf where none)."""
    @property
    def gravity_vector(self) -> Vector:
        """Gravity in the root frame (3)."""
    def rnea(self, q: ArrayLike, v: ArrayLike, a: ArrayLike) -> Vector:
        """Inverse dynamics τ = M a + C v + g (nv)."""
    def crba(self, q: ArrayLike) -> Matrix:
        """The joint-space inertia matrix M(q) (nv × nv)."""
    def nonlinear_effects(self, q: ArrayLike, v: ArrayLike) -> Vector:
        """C(q, v) v + g(q) (nv)."""
    def gravity(self, q: ArrayLike) -> Vector:
        """g(q) (nv)."""
    def frame_pose(self, q: ArrayLike, frame: str) -> Matrix:
        """The frame's placement in the root frame (4 × 4 homogeneous)."""
    def frame_jacobian(self, q: ArrayLike, frame: str) -> Matrix:
        """The frame origin's Jacobian (6 × nv, linear rows first, root axes)."""
    def frame_bias_acceleration(self, q: ArrayLike, v: ArrayLike, frame: str) -> Vector:
        """J̇ q̇ of the frame origin (6, linear then angular)."""

class Controller:
    """Our prioritized controller, configured as a scene's [controller] + [[tasks]]."""

    def __init__(self, model: RobotModel, config: Union[str, Mapping[str, Any]]) -> None: ...
    @property
    def nv(self) -> int:
        """Number of joints."""
    @property
    def task_count(self) -> int:
        """Number of tasks."""
    @property
    def task_names(self) -> List[str]:
        """Each task's name, in priority order."""
    def set_reference(
        self,
        k: int,
        *,
        position: Optional[ArrayLike] = None,
        orientation: Optional[Any] = None,
        joints: Optional[ArrayLike] = None,
        velocity: Optional[ArrayLike] = None,
        acceleration: Optional[ArrayLike] = None,
        xi: Optional[ArrayLike] = None,
        xi_dot: Optional[ArrayLike] = None,
    ) -> None:
        """Sets the reference of task k (0 = highest priority)."""
    def step(self, q: ArrayLike, qd: ArrayLike, tau_msr: Optional[ArrayLike] = None) -> Vector:
        """One control step: τ (nv)."""
    @property
    def tau(self) -> Vector:
        """The last step's τ."""
    @property
    def qdd(self) -> Vector:
        """The last step's command acceleration."""
    @property
    def task_errors(self) -> Vector:
        """Each task's error norm at the last step."""
    @property
    def sigmas(self) -> Vector:
        """Each task's smallest singular value of its projected Jacobian."""
    @property
    def lambdas(self) -> Vector:
        """Each task's damping λ."""
    def reports(self) -> List[Dict[str, Any]]:
        """One dict per task: name, error, sigma, lambda."""
    @property
    def limit_report(self) -> Optional[Dict[str, Any]]:
        """What [controller.limits] did at the last step, or None."""
    def insert(self, task: int, level: int, duration: float = 0.0) -> None:
        """Inserts an inactive task at a level, fading in."""
    def remove(self, task: int, duration: float = 0.0) -> None:
        """Removes an active task, fading out."""
    def swap(self, a: int, b: int, duration: float = 0.0) -> None:
        """Exchanges the levels of two active tasks."""
    def move_to(self, task: int, level: int, duration: float = 0.0) -> None:
        """Moves an active task to a level."""
    def set_gains(
        self,
        task: int,
        kp: Union[float, ArrayLike],
        kd: Union[float, ArrayLike],
        duration: float = 0.0,
    ) -> None:
        """Changes a PD task's gains."""
    @property
    def order(self) -> List[int]:
        """The active tasks by level."""
    def level(self, task: int) -> Optional[int]:
        """The level of a task, None when inactive."""
    def activation(self, task: int) -> float:
        """The activation of a task (0 … 1)."""
    @property
    def in_transition(self) -> bool:
        """Whether a transition of the order is under way."""

class Scene:
    """A scene file, loaded and checked as `scene run` checks it."""

    @staticmethod
    def load(path: Path, set: Optional[Mapping[str, Any]] = None) -> "Scene":
        """Loads a scene file with --set overrides."""
    @property
    def name(self) -> str:
        """The scene's name."""
    @property
    def path(self) -> str:
        """The scene file."""
    @property
    def overrides(self) -> List[str]:
        """The overrides, as key=value."""
    @property
    def duration(self) -> float:
        """Simulated time of a run (s)."""
    @property
    def dt(self) -> float:
        """The control period (s)."""
    @property
    def q0(self) -> Vector:
        """The start configuration."""
    @property
    def task_names(self) -> List[str]:
        """Each task's label."""
    @property
    def model(self) -> RobotModel:
        """The robot the engine simulates."""
    @property
    def columns(self) -> List[str]:
        """The columns of the trace and CSV."""
    def run(
        self,
        csv: Optional[Path] = None,
        save: Optional[Path] = None,
        duration: Optional[float] = None,
        recording: Optional["Recording"] = None,
        prefix: str = "",
    ) -> "Run":
        """Runs the scene as `scene run` does (GIL released)."""
    def simulation(
        self,
        save: Optional[Path] = None,
        duration: Optional[float] = None,
        recording: Optional["Recording"] = None,
        prefix: str = "",
    ) -> "Simulation":
        """The scene's engine, stepped by you."""

class Run:
    """The result of a run."""

    @property
    def name(self) -> str:
        """The scene's name."""
    @property
    def label(self) -> str:
        """The run's column title in a summary table: its prefix, or the scene's name."""
    @label.setter
    def label(self, label: str) -> None: ...
    @property
    def trace(self) -> Dict[str, Vector]:
        """Every CSV column as a numpy array (read-only, made once on the first access)."""
    @property
    def summary(self) -> Dict[str, float]:
        """The summary's named figures."""
    @property
    def summary_table(self) -> str:
        """The summary table `scene run` prints."""
    @property
    def events(self) -> List[Tuple[float, str, str]]:
        """(t, kind, text) of every event."""
    @property
    def warnings(self) -> List[str]:
        """The run's warnings."""
    @property
    def stopped(self) -> Optional[str]:
        """Why the run ended early, or None."""
    def to_pandas(self) -> Any:
        """The trace as a pandas.DataFrame."""

class Recording:
    """One Rerun recording shared by several runs, each under its prefix."""

    def __init__(self, path: Path, app: str = "nullspace/python") -> None: ...
    @property
    def path(self) -> str:
        """The file."""
    def close(self) -> None:
        """Writes what was recorded."""

class Simulation:
    """A run of a scene that you step with your torque."""

    @property
    def t(self) -> float:
        """Simulated time of the next step (s)."""
    @property
    def dt(self) -> float:
        """The control period (s)."""
    @property
    def nv(self) -> int:
        """Number of joints."""
    @property
    def steps(self) -> int:
        """Steps taken."""
    @property
    def done(self) -> bool:
        """Whether the duration is reached (or the run stopped)."""
    @property
    def q(self) -> Vector:
        """The engine's joint positions now."""
    @property
    def qd(self) -> Vector:
        """The engine's joint velocities now."""
    def state(self) -> Dict[str, Any]:
        """t, q, qd, tau_ext, tau_msr, contacts."""
    def step(self, tau: Optional[ArrayLike] = None) -> None:
        """One control period with your τ (or ours without)."""
    def finish(self) -> Run:
        """Ends the run; its Run."""

def sweep(
    scene: Union[Path, Scene],
    vary: Mapping[str, Sequence[Any]],
    jobs: Optional[int] = None,
    set: Optional[Mapping[str, Any]] = None,
    duration: Optional[float] = None,
    combine: str = "grid",
) -> List[Dict[str, Any]]:
    """Runs the scene once per combination of the varied fields, on every core."""

def compare(
    scenes: Sequence[Union[Path, Scene]],
    save: Optional[Path] = None,
    csv: Optional[Path] = None,
    duration: Optional[float] = None,
    jobs: Optional[int] = None,
    set: Optional[Mapping[str, Any]] = None,
) -> List[Run]:
    """Runs several scenes into one recording, as `scene compare` does."""

def summary_table_of(runs: Sequence[Run]) -> str:
    """The summary table of runs side by side."""
