"""The factory hands out gated backends by name and names the known kinds otherwise."""

from __future__ import annotations

import pytest

from app.backends import factory
from app.backends.factory import UnknownBackendError, known_backends, make_backend
from app.backends.fake_backend import FakeBackend
from app.backends.gated_backend import GatedBackend
from app.errors import TraceError
from app.robot.kinematics import YumiKinematics
from app.robot.robot_config import RobotConfig


def test_fake_kind_is_gated(kin: YumiKinematics, cfg: RobotConfig) -> None:
    backend = make_backend("fake", kin=kin, cfg=cfg, timed=True)
    assert isinstance(backend, GatedBackend)
    assert isinstance(backend.inner, FakeBackend)
    assert backend.joint_state()["left"].tolist() == kin.arm_joints("left").tolist()


def test_unknown_kind_lists_the_known_ones(kin: YumiKinematics, cfg: RobotConfig) -> None:
    with pytest.raises(UnknownBackendError, match=r"'hologram'.*known kinds: fake") as info:
        make_backend("hologram", kin=kin, cfg=cfg)
    assert isinstance(info.value, TraceError)
    assert "\n" not in str(info.value)


def test_registered_kind_needs_no_change_to_callers(
    kin: YumiKinematics, cfg: RobotConfig, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(factory, "_BUILDERS", dict(factory._BUILDERS))
    made: list[dict[str, object]] = []

    @factory.register_backend("recording")
    def build(*, kin: YumiKinematics, cfg: RobotConfig, label: str) -> FakeBackend:
        made.append({"label": label})
        return FakeBackend({arm: kin.arm_joints(arm) for arm in ("left", "right")})

    assert "recording" in known_backends()
    backend = make_backend("recording", kin=kin, cfg=cfg, label="x")
    assert isinstance(backend, GatedBackend) and made == [{"label": "x"}]
