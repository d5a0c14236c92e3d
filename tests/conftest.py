import os

os.environ.setdefault("MUJOCO_GL", "osmesa")  # offscreen rendering; MuJoCo reads it when imported

import shutil  # noqa: E402
from pathlib import Path

import numpy as np
import pytest

from mpci_codegen.config import default_config
from mpci_codegen.model.robot import robot_for
from mpci_codegen.check.reference import Reference
from mpci_codegen.runtime.library import GeneratedLibrary

ROOT = Path(__file__).resolve().parent.parent
GENERATED = ROOT / "generated"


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
def lib_f32(cache):
    return _library(GENERATED / "ur5_f32", cache)


@pytest.fixture(scope="session")
def ref(ur5, cfg):
    return Reference(ur5, cfg)


def random_inputs(rng, n, p):
    """One random joint-space input set: q in ±π, dq in ±2 rad/s, previews near q."""
    q = rng.uniform(-np.pi, np.pi, n)
    return {
        "q": q,
        "dq": rng.uniform(-2, 2, n),
        "ddq": rng.uniform(-10, 10, n),
        "qd_now": q + rng.uniform(-0.05, 0.05, n),
        "qd_preview": q[:, None] + rng.uniform(-0.1, 0.1, (n, p)),
        "z": rng.uniform(-0.01, 0.01, n),
    }


def copy_generated(dst: Path, name: str = "ur5") -> Path:
    shutil.copytree(GENERATED / name, dst / name)
    return dst / name
