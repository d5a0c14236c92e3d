"""Fixtures shared by the test suite: the default configuration, robot, libraries and reference."""

import os

os.environ.setdefault("MUJOCO_GL", "osmesa")  # offscreen rendering; MuJoCo reads it when imported

import pytest  # noqa: E402
from helpers import GENERATED

from mpci_codegen.check.reference import Reference
from mpci_codegen.config import default_config
from mpci_codegen.model.robot import robot_for
from mpci_codegen.runtime.library import GeneratedLibrary


@pytest.fixture(scope="session")
def cfg():
    return default_config()


@pytest.fixture(scope="session")
def ur5(cfg):
    return robot_for(cfg)


@pytest.fixture(scope="session")
def cache(tmp_path_factory):
    """A private build cache, so tests never reuse a library built elsewhere."""
    return tmp_path_factory.mktemp("cache")


def _library(folder, cache) -> GeneratedLibrary:
    """Load a generated folder, compiled into the private build cache."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("MPCI_CACHE_DIR", str(cache))
        return GeneratedLibrary(folder)


@pytest.fixture(scope="session")
def lib(cache):
    return _library(GENERATED / "ur5", cache)


@pytest.fixture(scope="session")
def identify_cfg():
    """The default configuration with ``[limits] identify`` and ``braking`` true: the identification and the braking rows."""
    from mpci_codegen.config import default_config

    return default_config().replace(limits={"identify": True, "braking": True})


@pytest.fixture(scope="session")
def lib_identify(identify_cfg, tmp_path_factory, cache):
    """The default configuration's C with the identification and the braking rows, generated for the session."""
    from mpci_codegen.emit.generate import emit

    return _library(emit(identify_cfg, tmp_path_factory.mktemp("identify")).folder, cache)


@pytest.fixture(scope="session")
def lib_f32(cache):
    return _library(GENERATED / "ur5_f32", cache)


@pytest.fixture(scope="session")
def ref(ur5, cfg):
    return Reference(ur5, cfg)
