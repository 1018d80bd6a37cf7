"""Controller(model, config) in the scene schema's vocabulary: dict and TOML agree, the
step is the Rust step, the stack changes, memory stays flat."""

import numpy as np
import pytest

import nullspace
from conftest import LWR

CONFIG = {
    "controller": {"kind": "priority", "inverse": "pseudo"},
    "tasks": [
        {"name": "tool", "kind": "position", "frame": "tool", "kp": 100.0, "kd": 20.0},
        {"kind": "joints", "joints": [3], "kp": 81.0, "kd": 18.0, "active": False},
        {"kind": "configuration", "kp": 10.0, "kd": 5.0},
    ],
}
TOML = """
[controller]
kind = "priority"
inverse = "pseudo"

[[tasks]]
name = "tool"
kind = "position"
frame = "tool"
kp = 100.0
kd = 20.0

[[tasks]]
kind = "joints"
joints = [3]
kp = 81.0
kd = 18.0
active = false

[[tasks]]
kind = "configuration"
kp = 10.0
kd = 5.0
"""
Q = np.array([1.17, 0.1, 0.4, -1.57, 0.0, 1.57, 2.09])


@pytest.fixture
def model():
    return nullspace.RobotModel.from_urdf(str(LWR), "tool")


def test_dict_and_toml_are_one_vocabulary(model):
    a, b = nullspace.Controller(model, CONFIG), nullspace.Controller(model, TOML)
    assert a.task_names == b.task_names == ["tool", "task 2", "task 3"]
    for c in (a, b):
        c.set_reference(0, position=[0.0, -0.39, 0.61])
        c.set_reference(2, joints=Q)
    qd = np.linspace(-0.1, 0.1, 7)
    assert np.array_equal(a.step(Q, qd), b.step(Q, qd))


def test_step_is_the_pd_law(model):
    c = nullspace.Controller(model, CONFIG)
    p = model.frame_pose(Q, "tool")[:3, 3]
    c.set_reference(0, position=p)
    c.set_reference(2, joints=Q)
    tau = c.step(Q, np.zeros(7))
    # At rest on both references, τ is the gravity torque (q̈_c = 0).
    assert np.allclose(tau, model.gravity(Q), atol=1e-9)
    assert np.allclose(c.task_errors[[0, 2]], 0.0, atol=1e-12)
    assert len(c.reports()) == 3 and c.limit_report is None
    # τ_msr is added (Eq. 18).
    tau_msr = np.arange(7.0)
    assert np.allclose(c.step(Q, np.zeros(7), tau_msr), tau + tau_msr, atol=1e-9)


def test_stack_transitions(model):
    c = nullspace.Controller(model, dict(CONFIG, engine={"dt": 0.001}))
    c.set_reference(0, position=[0.0, -0.39, 0.61])
    c.set_reference(1, joints=[0.4])
    c.set_reference(2, joints=Q)
    assert c.order == [0, 2]
    c.insert(1, 1, 0.01)
    assert c.order == [0, 1, 2] and c.activation(1) == 0.0 and c.in_transition
    for _ in range(20):
        c.step(Q, np.zeros(7))
    assert c.activation(1) == 1.0 and not c.in_transition
    c.swap(0, 1)
    assert c.order == [1, 0, 2] and c.level(1) == 0
    c.set_gains(0, 50.0, [10.0, 10.0, 10.0])
    c.remove(1)
    assert c.order == [0, 2] and c.level(1) is None


def rss_kib():
    with open("/proc/self/statm") as f:
        import os
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") // 1024


def test_memory_flat_over_10k_steps(model):
    c = nullspace.Controller(model, CONFIG)
    c.set_reference(0, position=[0.0, -0.39, 0.61])
    c.set_reference(2, joints=Q)
    qd = np.zeros(7)
    for _ in range(1000):  # warm up: numpy's and the allocator's caches
        c.step(Q, qd)
        model.crba(Q)
    before = rss_kib()
    for _ in range(10_000):
        c.step(Q, qd)
        c.task_errors
        model.rnea(Q, qd, qd)
        model.frame_jacobian(Q, "tool")
    grown = rss_kib() - before
    assert grown < 256, f"resident memory grew by {grown} KiB over 10⁴ steps"
