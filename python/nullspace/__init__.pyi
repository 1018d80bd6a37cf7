from ._native import (
    ControlError as ControlError,
    Controller as Controller,
    ModelError as ModelError,
    Recording as Recording,
    RobotModel as RobotModel,
    Run as Run,
    RunError as RunError,
    Scene as Scene,
    SceneError as SceneError,
    Simulation as Simulation,
    compare as compare,
    summary_table_of as summary_table_of,
    sweep as sweep,
)

__version__: str
