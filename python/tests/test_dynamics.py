"""The dynamics of RobotModel equal Pinocchio's Python API to 1e-12 on the LWR and the
Panda (7 joints to panda_hand_tcp; the fingers locked for Pinocchio)."""

import numpy as np
import pinocchio as pin
import pytest

import nullspace
from conftest import LWR, PANDA

TOL = 1e-12


def pin_model(urdf, tip, ours):
    model = pin.buildModelFromUrdf(str(urdf))
    keep = set(ours.joint_names)
    lock = [model.getJointId(n) for n in model.names[1:] if n not in keep]
    if lock:
        model = pin.buildReducedModel(model, lock, pin.neutral(model))
    assert list(model.names[1:]) == ours.joint_names
    return model, model.getFrameId(tip)


@pytest.fixture(params=[(LWR, "tool"), (PANDA, "panda_hand_tcp")], ids=["lwr", "panda"])
def robots(request):
    urdf, tip = request.param
    ours = nullspace.RobotModel.from_urdf(str(urdf), tip)
    model, frame = pin_model(urdf, tip, ours)
    return ours, model, model.createData(), tip, frame


def states(ours, count=5, seed=7):
    rng = np.random.default_rng(seed)
    lo, hi = ours.lower_limits, ours.upper_limits
    for _ in range(count):
        q = rng.uniform(lo, hi)
        yield q, rng.uniform(-2.0, 2.0, ours.nv), rng.uniform(-5.0, 5.0, ours.nv)


def close(a, b):
    scale = max(1.0, float(np.max(np.abs(b))))
    assert np.max(np.abs(np.asarray(a) - np.asarray(b))) <= TOL * scale, (a, b)


def test_rnea_crba_nle_gravity(robots):
    ours, model, data, _, _ = robots
    assert np.allclose(ours.gravity_vector, model.gravity.linear)
    for q, v, a in states(ours):
        close(ours.rnea(q, v, a), pin.rnea(model, data, q, v, a))
        m = pin.crba(model, data, q)
        m = np.triu(m) + np.triu(m, 1).T
        close(ours.crba(q), m)
        close(ours.nonlinear_effects(q, v), pin.nonLinearEffects(model, data, q, v))
        close(ours.gravity(q), pin.computeGeneralizedGravity(model, data, q))


def test_frame_pose_jacobian_bias(robots):
    ours, model, data, tip, frame = robots
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    for q, v, _ in states(ours):
        pin.forwardKinematics(model, data, q, v, np.zeros(model.nv))
        pin.updateFramePlacements(model, data)
        close(ours.frame_pose(q, tip), data.oMf[frame].homogeneous)
        pin.computeJointJacobians(model, data, q)
        close(ours.frame_jacobian(q, tip), pin.getFrameJacobian(model, data, frame, lwa))
        pin.forwardKinematics(model, data, q, v, np.zeros(model.nv))
        acc = pin.getFrameClassicalAcceleration(model, data, frame, lwa).vector
        close(ours.frame_bias_acceleration(q, v, tip), acc)


def test_model_facts():
    m = nullspace.RobotModel.from_urdf(str(LWR), "tool")
    assert m.nv == 7 and m.tip == "tool"
    assert m.joint_names == [f"joint_{i}" for i in range(1, 8)]
    assert "tool" in m.frame_names
    assert m.crba(np.zeros(7)).shape == (7, 7)
    assert m.frame_jacobian(np.zeros(7), "tool").shape == (6, 7)
    # Sequences work as well as arrays.
    assert np.allclose(m.gravity([0.0] * 7), m.gravity(np.zeros(7)))
