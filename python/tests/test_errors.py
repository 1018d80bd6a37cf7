"""Every exception type, with the command line's one-line message."""

import subprocess

import numpy as np
import pytest

import nullspace
from conftest import CASE2, LWR, ROOT


def cli_error(scene_bin, *args):
    """The CLI's message after `error: ` (its exit code must be 1)."""
    p = subprocess.run([scene_bin, *args], cwd=ROOT, capture_output=True, text=True)
    assert p.returncode == 1, p.stderr
    line = p.stderr.strip().splitlines()[-1]
    assert line.startswith("error: "), line
    return line[len("error: "):]


def test_hierarchy():
    assert issubclass(nullspace.SceneError, ValueError)
    assert issubclass(nullspace.ModelError, ValueError)
    assert issubclass(nullspace.ControlError, RuntimeError)
    assert issubclass(nullspace.RunError, RuntimeError)


def test_scene_error_is_the_cli_message(scene_bin):
    path = str(CASE2.relative_to(ROOT))
    with pytest.raises(nullspace.SceneError) as e:
        nullspace.Scene.load(str(CASE2), set={"tasks.0.kp": "abc"})
    cli = cli_error(scene_bin, "run", str(CASE2), "--no-record", "--set", "tasks.0.kp=abc")
    assert str(e.value) == cli
    assert "tasks[0].kp" in str(e.value) and path in str(e.value) or str(CASE2) in str(e.value)


def test_missing_scene_file(scene_bin, tmp_path):
    missing = str(tmp_path / "none.toml")
    with pytest.raises(nullspace.SceneError) as e:
        nullspace.Scene.load(missing)
    # The CLI's line (anyhow's `{:#}`) and ours (error_chain) say the I/O cause once.
    assert cli_error(scene_bin, "run", missing, "--no-record") == str(e.value)
    assert str(e.value).endswith("No such file or directory (os error 2)")


def test_model_error(scene_bin, tmp_path):
    with pytest.raises(nullspace.ModelError) as e:
        nullspace.RobotModel.from_urdf(str(LWR), "no_such_link")
    assert "no_such_link" in str(e.value)
    # A scene whose URDF lacks its tip: the CLI's line names the scene and the URDF.
    text = CASE2.read_text().replace('tip = "tool"', 'tip = "no_such_link"')
    text = text.replace('"../robots/lwr4.urdf"', f'"{LWR}"')
    bad = tmp_path / "bad_tip.toml"
    bad.write_text(text)
    with pytest.raises(nullspace.SceneError) as s:
        nullspace.Scene.load(str(bad))
    assert str(s.value) == cli_error(scene_bin, "run", str(bad), "--no-record")
    with pytest.raises(nullspace.ModelError):
        nullspace.RobotModel.from_urdf(str(tmp_path / "none.urdf"), "tool")
    m = nullspace.RobotModel.from_urdf(str(LWR), "tool")
    with pytest.raises(nullspace.ModelError, match="no frame"):
        m.frame_pose(np.zeros(7), "nowhere")


def test_control_error():
    m = nullspace.RobotModel.from_urdf(str(LWR), "tool")
    c = nullspace.Controller(
        m,
        {
            "controller": {"kind": "priority", "inverse": "pseudo"},
            "tasks": [{"kind": "position", "frame": "tool", "kp": 100.0, "kd": 20.0}],
        },
    )
    with pytest.raises(nullspace.ControlError) as e:
        c.set_reference(0, joints=np.zeros(7))
    assert "task 1" in str(e.value) or "position" in str(e.value)
    with pytest.raises(nullspace.ControlError):
        c.step(np.full(7, np.nan), np.zeros(7))
    with pytest.raises(ValueError, match="q: expected 7 values"):
        c.step(np.zeros(3), np.zeros(7))
    with pytest.raises(nullspace.ControlError):
        c.remove(5)


def test_controller_config_error_names_the_field():
    m = nullspace.RobotModel.from_urdf(str(LWR), "tool")
    config = {
        "controller": {"kind": "priority", "inverse": "pseudo"},
        "tasks": [{"kind": "position", "frame": "tool", "kp": -1.0, "kd": 20.0}],
    }
    with pytest.raises(nullspace.SceneError) as e:
        nullspace.Controller(m, config)
    assert str(e.value) == "config: tasks[0].kp: must not be negative, got -1"


def test_run_error_keeps_the_partial_run(scene_bin):
    # Joint 3 starting at 30 rad/s runs away at once: the CLI's line, and the (empty) run.
    qd0 = "[0.0, 0.0, 30.0, 0.0, 0.0, 0.0, 0.0]"
    p = subprocess.run(
        [scene_bin, "run", str(CASE2), "--no-record", "--set", f"robot.qd0={qd0}"],
        cwd=ROOT, capture_output=True, text=True,
    )
    scene = nullspace.Scene.load(str(CASE2), set={"robot.qd0": [0.0, 0.0, 30.0, 0.0, 0.0, 0.0, 0.0]})
    with pytest.raises(nullspace.RunError) as e:
        scene.run()
    assert p.returncode == 1
    cli = p.stderr.strip().splitlines()[-1]
    assert cli == f"error: {e.value}; what was recorded so far is written"
    assert "diverged" in str(e.value)
    assert e.value.run.stopped == str(e.value)
