"""nullspace: dynamic multi-priority control of redundant robots (Sadeghian, Villani,
Keshmiri, Siciliano, Robotica 31(7), 2013) from Python.

The library, the scenes and the engine of the Rust crate ``nullspace``:

- :class:`RobotModel`: a URDF chain and its dynamics (RNEA, CRBA, frame pose, Jacobian,
  ``J̇ q̇``) on numpy arrays;
- :class:`Controller`: our prioritized controller, configured in the scene file's
  ``[controller]`` + ``[[tasks]]`` vocabulary;
- :class:`Scene`: a scene file run as ``scene run`` runs it (:meth:`Scene.run` → :class:`Run`),
  or stepped by your own controller (:meth:`Scene.simulation` → :class:`Simulation`);
- :func:`sweep`, :func:`compare`: many runs on every core;
- the exceptions :class:`SceneError`, :class:`ModelError` (``ValueError``),
  :class:`ControlError`, :class:`RunError` (``RuntimeError``) with the command line's
  one-line messages.

docs/python.md has the tour.
"""

from ._native import (
    ControlError,
    Controller,
    ModelError,
    Recording,
    RobotModel,
    Run,
    RunError,
    Scene,
    SceneError,
    Simulation,
    compare,
    summary_table_of,
    sweep,
)

__all__ = [
    "ControlError",
    "Controller",
    "ModelError",
    "Recording",
    "RobotModel",
    "Run",
    "RunError",
    "Scene",
    "SceneError",
    "Simulation",
    "compare",
    "summary_table_of",
    "sweep",
]
__version__ = "0.1.0"
