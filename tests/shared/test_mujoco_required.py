"""``--plant mujoco`` refuses, in one line, a missing or too old mujoco
(fmcc.scheme.require_mujoco): before, a mujoco older than 3.6 failed deep
in a run on ``ten_J_rowadr`` (moved to mjModel in MuJoCo 3.6.0)."""

import importlib.metadata
import importlib.util

import pytest

from fmcc.errors import Refused
from fmcc.scheme import MUJOCO_MINIMUM, require_mujoco


def _installed(monkeypatch, version):
    def found(name):
        assert name == "mujoco"
        if version is None:
            raise importlib.metadata.PackageNotFoundError(name)
        return version
    monkeypatch.setattr(importlib.metadata, "version", found)
    if version is None:     # and not importable either
        real = importlib.util.find_spec
        monkeypatch.setattr(importlib.util, "find_spec",
                            lambda name, *args: None if name == "mujoco" else real(name, *args))


@pytest.mark.parametrize("version, refused", [(None, "needs the mujoco package"),
                                              ("3.1.6", "3.1.6 is installed"),
                                              ("3.5.0", "3.5.0 is installed"),
                                              ("3.6.0", None), ("4.2.0", None), ("10.0.1rc1", None)])
def test_the_oldest_mujoco_is_the_one_whose_api_is_used(monkeypatch, version, refused):
    _installed(monkeypatch, version)
    if refused is None:
        require_mujoco()
        return
    with pytest.raises(Refused) as error:
        require_mujoco()
    message = str(error.value)
    assert refused in message and "\n" not in message
    assert f"mujoco>={MUJOCO_MINIMUM[0]}.{MUJOCO_MINIMUM[1]}" in message


def test_a_mujoco_without_metadata_is_known_by_its_module(monkeypatch):
    def missing(name):
        raise importlib.metadata.PackageNotFoundError(name)
    monkeypatch.setattr(importlib.metadata, "version", missing)
    require_mujoco()      # the installed module's own __version__ (the test extra's, 3.6 or later)


def test_the_virtual_arm_plant_keeps_its_older_minimum(monkeypatch):
    _installed(monkeypatch, "3.2.0")
    require_mujoco(minimum=(3, 1))
    with pytest.raises(Refused):
        require_mujoco()


def test_the_pin_is_the_minimum():
    from pathlib import Path
    text = (Path(__file__).resolve().parents[2] / "pyproject.toml").read_text()
    assert f'"mujoco>={MUJOCO_MINIMUM[0]}.{MUJOCO_MINIMUM[1]}"' in text
