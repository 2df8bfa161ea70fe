"""robot_config/yumi.urdf: it loads in Pinocchio and in pybullet, holds the published joint
facts (../shared/robot/yumi_joints.csv, copied below), and both loaders agree on FK."""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterator

import numpy as np
import pinocchio as pin
import pybullet as p
import pytest

from app.robot.kinematics import CHAIN_ORDER
from app.robot.robot_config import CONFIG_DIR

URDF = CONFIG_DIR / "yumi.urdf"

# From yumi_joints.csv: controller axis -> (lower_rad, upper_rad, vmax_rad_s), both arms.
ARM_LIMITS = {
    1: (-2.94088, 2.94088, 3.14159),
    2: (-2.50455, 0.75922, 3.14159),
    7: (-2.94088, 2.94088, 3.14159),
    3: (-2.15548, 1.39626, 3.14159),
    4: (-5.06145, 5.06145, 6.98132),
    5: (-1.53589, 2.40855, 6.98132),
    6: (-3.99680, 3.99680, 6.98132),
}
# Joint origins (xyz, rpy) along the chain after joint 1, and joint 1 per arm.
HALF_PI = math.pi / 2
CHAIN_ORIGINS = {
    2: ((0.03, 0, 0.1), (HALF_PI, 0, 0)),
    7: ((-0.03, 0.17283, 0), (-HALF_PI, 0, 0)),
    3: ((-0.04188, 0, 0.07873), (HALF_PI, -HALF_PI, 0)),
    4: ((0.0405, 0.16461, 0), (-HALF_PI, 0, 0)),
    5: ((-0.027, 0, 0.10039), (HALF_PI, 0, 0)),
    6: ((0.027, 0.029, 0), (-HALF_PI, 0, 0)),
}
JOINT_1_ORIGINS = {
    "r": ((0.05355, -0.0725, 0.41492), (-0.9795, -0.5682, -2.3155)),
    "l": ((0.05355, 0.0725, 0.41492), (0.9781, -0.5716, 2.3180)),
}
TCP_FROM_GRIPPER_BASE_M = 0.1325


def _se3(xyz: tuple[float, ...], rpy: tuple[float, ...]) -> pin.SE3:
    return pin.SE3(pin.rpy.rpyToMatrix(*rpy), np.array(xyz, dtype=float))


@pytest.fixture(scope="module")
def model() -> pin.Model:
    return pin.buildModelFromUrdf(str(URDF))


@pytest.fixture(scope="module")
def bullet() -> Iterator[tuple[int, int]]:
    client = p.connect(p.DIRECT)
    robot = p.loadURDF(str(URDF), useFixedBase=True, physicsClientId=client)
    yield client, robot
    p.disconnect(client)


def _bullet_joints(client: int, robot: int) -> dict[str, tuple]:
    infos = (
        p.getJointInfo(robot, j, physicsClientId=client)
        for j in range(p.getNumJoints(robot, physicsClientId=client))
    )
    return {info[1].decode(): info for info in infos}


def test_pinocchio_loads_both_arms_and_grippers(model: pin.Model) -> None:
    names = set(model.names)
    arm = {f"yumi_joint_{k}_{s}" for k in range(1, 8) for s in "lr"}
    fingers = {f"gripper_{s}_joint{m}" for s in "lr" for m in ("", "_m")}
    assert arm | fingers | {"universe"} == names
    assert model.nq == 18  # 14 revolute + 4 prismatic (the mimic finger loads as a joint)
    for s in "lr":
        assert model.existFrame(f"gripper_{s}_tcp")


@pytest.mark.parametrize("side", ["l", "r"])
def test_pinocchio_joint_facts_match_the_csv(model: pin.Model, side: str) -> None:
    ids = [model.getJointId(f"yumi_joint_{k}_{side}") for k in CHAIN_ORDER]
    # chain order 1, 2, 7, 3, 4, 5, 6: each joint's parent is the previous one
    for parent, child in itertools.pairwise(ids):
        assert model.parents[child] == parent
    for k, jid in zip(CHAIN_ORDER, ids, strict=True):
        lo, hi, vmax = ARM_LIMITS[k]
        iq = model.idx_qs[jid]
        assert model.lowerPositionLimit[iq] == pytest.approx(lo, abs=1e-9)
        assert model.upperPositionLimit[iq] == pytest.approx(hi, abs=1e-9)
        assert model.velocityLimit[model.idx_vs[jid]] == pytest.approx(vmax, abs=1e-9)
        xyz, rpy = JOINT_1_ORIGINS[side] if k == 1 else CHAIN_ORIGINS[k]
        placement = model.jointPlacements[jid]
        expected = _se3(xyz, rpy)
        if k == 1:  # Pinocchio folds the fixed world -> base -> body joints into joint 1
            expected = _se3((0, 0, 0.1), (0, 0, 0)) * expected
        assert np.allclose(placement.translation, expected.translation, atol=1e-9)
        assert np.allclose(placement.rotation, expected.rotation, atol=1e-9)
    for finger in (f"gripper_{side}_joint", f"gripper_{side}_joint_m"):
        iq = model.idx_qs[model.getJointId(finger)]
        assert model.lowerPositionLimit[iq] == 0.0
        assert model.upperPositionLimit[iq] == pytest.approx(0.025)


def test_tcp_is_0_1325_m_along_the_gripper_base_z(model: pin.Model) -> None:
    data = model.createData()
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    for s in "lr":
        base = data.oMf[model.getFrameId(f"gripper_{s}_base")]
        tcp = data.oMf[model.getFrameId(f"gripper_{s}_tcp")]
        local = base.actInv(tcp)
        assert np.allclose(local.translation, [0, 0, TCP_FROM_GRIPPER_BASE_M], atol=1e-12)
        assert np.allclose(local.rotation, np.eye(3), atol=1e-12)


def test_base_sits_0_1_m_above_the_world(model: pin.Model) -> None:
    data = model.createData()
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    base = data.oMf[model.getFrameId("yumi_base_link")]
    assert np.allclose(base.translation, [0, 0, 0.1])


def test_pybullet_loads_the_same_joints_and_limits(bullet: tuple[int, int]) -> None:
    joints = _bullet_joints(*bullet)
    revolute = {n for n, info in joints.items() if info[2] == p.JOINT_REVOLUTE}
    prismatic = {n for n, info in joints.items() if info[2] == p.JOINT_PRISMATIC}
    assert revolute == {f"yumi_joint_{k}_{s}" for k in range(1, 8) for s in "lr"}
    assert prismatic == {f"gripper_{s}_joint{m}" for s in "lr" for m in ("", "_m")}
    for name in revolute:
        lo, hi, vmax = ARM_LIMITS[int(name.split("_")[2])]
        info = joints[name]
        assert (info[8], info[9], info[11]) == pytest.approx((lo, hi, vmax), abs=1e-9)
    for name in prismatic:
        assert (joints[name][8], joints[name][9]) == pytest.approx((0.0, 0.025))


def _pinocchio_tcps(model: pin.Model, values: dict[str, float]) -> dict[str, pin.SE3]:
    q = pin.neutral(model)
    for name, v in values.items():
        q[model.idx_qs[model.getJointId(name)]] = v
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    return {s: data.oMf[model.getFrameId(f"gripper_{s}_tcp")].copy() for s in "lr"}


def _bullet_tcps(client: int, robot: int, values: dict[str, float]) -> dict[str, pin.SE3]:
    joints = _bullet_joints(client, robot)
    for name, info in joints.items():
        p.resetJointState(robot, info[0], values.get(name, 0.0), physicsClientId=client)
    out = {}
    for s in "lr":
        index = joints[f"gripper_{s}_tcp_joint"][0]
        state = p.getLinkState(robot, index, computeForwardKinematics=True, physicsClientId=client)
        pos, quat = np.array(state[4]), state[5]
        rot = np.array(p.getMatrixFromQuaternion(quat)).reshape(3, 3)
        out[s] = pin.SE3(rot, pos)
    return out


def _random_configs(n: int, seed: int) -> list[dict[str, float]]:
    rng = np.random.default_rng(seed)
    configs: list[dict[str, float]] = [{}]
    for _ in range(n):
        cfg = {
            f"yumi_joint_{k}_{s}": float(rng.uniform(*ARM_LIMITS[k][:2]))
            for k in range(1, 8)
            for s in "lr"
        }
        opening = float(rng.uniform(0, 0.025))
        cfg |= {f"gripper_{s}_joint{m}": opening for s in "lr" for m in ("", "_m")}
        configs.append(cfg)
    return configs


@pytest.mark.parametrize("values", _random_configs(4, seed=3), ids=lambda v: f"{len(v)}-joints")
def test_pinocchio_and_pybullet_agree_on_the_tcp(
    model: pin.Model, bullet: tuple[int, int], values: dict[str, float]
) -> None:
    ours = _pinocchio_tcps(model, values)
    theirs = _bullet_tcps(*bullet, values)
    for s in "lr":
        assert np.linalg.norm(ours[s].translation - theirs[s].translation) < 1e-6
        assert np.allclose(ours[s].rotation, theirs[s].rotation, atol=1e-6)
