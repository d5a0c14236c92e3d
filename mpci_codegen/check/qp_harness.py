"""The constrained benchmark's harness: recorded steps (:class:`Sequence`), the C that replays them, their QPs.

A :class:`Sequence` is one closed loop's steps of a constrained law: its inputs and what the
stateful C controller held before and after. :func:`build_harness` compiles
``templates/bench/bench_qp.c.in`` with a generated folder, :func:`replay` times it over the
sequences; :func:`qps_of` rebuilds each step's QP in the reference for DAQP and quadprog, and
:func:`phases_of` says which phase of the plan each step reached. The figures are
:mod:`.qp_bench`'s.
"""

from __future__ import annotations

import subprocess
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import __version__
from ..emit.c_text import render
from ..errors import InputError
from ..runtime.build import compiler, flags
from ..runtime.metadata import load_metadata

__all__ = ["PASSES", "FUNCTIONS", "PHASES", "Sequence", "build_harness", "replay", "qps_of", "phases_of"]

#: Timed passes over every sequence (after one untimed pass).
PASSES = 51
#: What the harness times, in its order (``templates/bench/bench_qp.c.in``).
FUNCTIONS = ("stateful", "stateless", "unconstrained", "nik_preview", "dynamics", "rnea", "clock", "task_plan")
#: The phases of a step (see :mod:`.qp_bench`'s docstring).
PHASES = ("unconstrained", "per-joint", "coupled", "per-joint + coupled")
_VIOLATED = 1e-12  # the C's test of a violated row: beyond 1e-12 (1 + |bound|)


@dataclass
class Sequence:
    """The control steps of one closed loop, as the stateful C controller received them.

    Per step ``k`` (arrays of ``steps`` rows): ``q``, ``dq``; the joint law's ``qd_now`` and
    ``preview`` (n × p), or the task law's ``T_preview`` (4 × 4p) and ``qd_prev`` (θd(k) of its
    integral: the struct's ``qd_prev``, ``q`` at the first step); the struct's ``z`` before
    and after the step (``z_after`` is the step's ``z⁺``); its identification's state before the
    step (``ident_before``); ``tau``; the struct's ``active``, ``iterations``, ``limited`` and
    ``relaxed`` (bit masks) after it; ``status``.
    """

    law: str
    scenario: str
    plant: str
    limits: np.ndarray
    dt: float
    rows: dict = field(default_factory=dict)

    @property
    def task(self) -> bool:
        """Whether this is ``task_nik_qp``'s."""
        return self.law == "task_nik_qp"

    @property
    def steps(self) -> int:
        """Control steps."""
        return len(self.rows["q"])

    def __getattr__(self, name: str):
        rows = self.__dict__.get("rows", {})
        if name in rows:
            return rows[name]
        raise AttributeError(name)

    def z_in(self) -> np.ndarray:
        """The stateless law's ``z``: its ``z + (θd(k) − q) Δt`` is the stateful step's ``z⁺``."""
        now = self.qd_prev if self.task else self.qd_now
        return self.z_after - (now - self.q) * self.dt

    def harness_rows(self) -> np.ndarray:
        """One row per step, the harness's layout (see ``templates/bench_qp.c.in``), column-major blocks."""
        k = self.steps
        if self.task:
            parts = [self.q, self.dq, self.T_preview.transpose(0, 2, 1).reshape(k, -1), self.qd_prev, self.z_in()]
        else:
            parts = [self.q, self.dq, self.qd_now, self.preview.transpose(0, 2, 1).reshape(k, -1), self.z_in()]
        return np.hstack([*parts, self.ident_before])


# -- the C harness ----------------------------------------------------------------------------


def _cc(*args) -> None:
    cmd = [*compiler(), *flags("-std=c99", *map(str, args))]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed:\n{proc.stderr}")


def build_harness(folder: Path, build: Path, opt: str = "-O3", count: bool = False) -> Path:
    """The harness compiled with ``folder``'s ``<prefix>.c`` and ``<prefix>_qp.c`` at ``opt``.

    ``count``: the build that counts the calls of ``<prefix>_dynamics`` and ``<prefix>_rnea``
    (``-DMPCI_BENCH_COUNT``; the generated functions renamed so that the harness's counting
    ones are called).
    """
    folder, build = Path(folder), Path(build)
    build.mkdir(parents=True, exist_ok=True)
    prefix = load_metadata(folder)["config"]["output"]["prefix"]
    src = build / "bench_qp.c"
    src.write_text(render("bench/bench_qp.c.in", prefix=prefix, PREFIX=prefix.upper(), version=__version__))
    tag = f"{opt.lstrip('-')}{'_count' if count else ''}"
    core = build / f"{prefix}_{tag}.o"
    if not core.is_file():
        rename = [f"-D{prefix}_{f}={prefix}_{f}_impl" for f in ("dynamics", "rnea")] if count else []
        _cc(opt, *rename, f"-I{folder}", "-c", folder / f"{prefix}.c", "-o", core)
    exe = build / f"bench_qp_{tag}"
    defines = ["-DMPCI_BENCH_COUNT"] if count else []
    _cc(opt, *defines, f"-I{folder}", src, folder / f"{prefix}_qp.c", core, "-lm", "-o", exe)
    return exe


def replay(exe: Path, sequences: list[Sequence], passes: int = PASSES, build: Path | None = None) -> dict:
    """Run the harness on ``sequences`` (one law's): times and what the C returned, per step.

    Returns ``ns`` (passes × steps × :data:`FUNCTIONS`) [ns] and, per step (all sequences in
    order): ``stateful`` (``tau``, ``z``, ``active``, ``iterations``, ``limited``, ``relaxed``,
    ``saturated``, ``status``), ``stateless`` (``tau``, ``z_next``, ``w_plan`` n × m,
    ``qd_next``, ``iterations``, ``status``), ``task_plan`` (``tau``: the joint law's step on
    the NIK chain's preview, the task law only; else zeros), and the stateful step's
    ``dynamics_calls`` and ``rnea_calls`` (-1 unless a count build).
    """
    if not sequences or len({s.law for s in sequences}) != 1:
        raise InputError("give the sequences of one law")
    first = sequences[0]
    n = first.q.shape[1]
    blocks = []
    width = None
    for s in sequences:
        rows = s.harness_rows()
        width = rows.shape[1]
        blocks.append(np.concatenate([[s.steps], np.asarray(s.limits, float).reshape(-1, order="F"), rows.ravel()]))
    data = np.concatenate([[1.0 if first.task else 0.0, len(sequences), width], *blocks])
    total = sum(s.steps for s in sequences)
    with tempfile.TemporaryDirectory(dir=build) as tmp:
        inp, out = Path(tmp) / "inputs.bin", Path(tmp) / "out.bin"
        data.tofile(inp)
        proc = subprocess.run([str(exe), str(inp), str(out), str(passes)], capture_output=True, text=True)
        if proc.returncode != 0:
            raise RuntimeError(f"{exe} exited with {proc.returncode}: {proc.stderr}")
        raw = np.fromfile(out)
    k_t = len(FUNCTIONS)
    ns = raw[: passes * total * k_t].reshape(passes, total, k_t)
    check = raw[passes * total * k_t :]
    width_check = check.size // total
    m = (width_check - 6 * n - 9) // n  # the folder's m, from the size of what the harness wrote
    if m * n + 6 * n + 9 != width_check:
        raise RuntimeError(f"the harness wrote {check.size} check values for {total} steps")
    check = check.reshape(total, width_check)
    calls = check[:, -1].astype(int)
    o = 2 * n + 6
    return {
        "ns": ns,
        "stateful": {
            "tau": check[:, :n],
            "z": check[:, n : 2 * n],
            "active": check[:, 2 * n].astype(int),
            "iterations": check[:, 2 * n + 1].astype(int),
            "limited": check[:, 2 * n + 2].astype(int),
            "relaxed": check[:, 2 * n + 3].astype(int),
            "saturated": check[:, 2 * n + 4].astype(int),
            "status": check[:, 2 * n + 5].astype(int),
        },
        "stateless": {
            "tau": check[:, o : o + n],
            "z_next": check[:, o + n : o + 2 * n],
            "w_plan": check[:, o + 2 * n : o + 2 * n + n * m].reshape(total, m, n).transpose(0, 2, 1),
            "qd_next": check[:, o + 2 * n + n * m : o + 3 * n + n * m],
            "iterations": check[:, o + 3 * n + n * m].astype(int),
            "status": check[:, o + 3 * n + n * m + 1].astype(int),
        },
        "task_plan": {"tau": check[:, o + 3 * n + n * m + 2 : o + 4 * n + n * m + 2]},
        "dynamics_calls": np.where(calls >= 0, calls % 1000, -1),
        "rnea_calls": np.where(calls >= 0, calls // 1000, -1),
    }


# -- the anchors' QPs and the phases ----------------------------------------------------------


def qps_of(lib, cref, seq: Sequence) -> list:
    """Each step's QP, as the C solved it: its inputs, the C's joint preview, the stateful step's ``z⁺``.

    ``lib``: the generated library (its ``nik_preview`` for the task law); ``cref``: the
    :class:`~mpci_codegen.check.plan_reference.ConstrainedReference` that builds the QPs.
    """
    out = []
    for k in range(seq.steps):
        preview = lib.nik_preview(seq.q[k], seq.T_preview[k]) if seq.task else seq.preview[k]
        out.append(cref.problem(seq.q[k], seq.dq[k], preview, seq.z_after[k], seq.limits))
    return out


def _violated_joints(qp) -> np.ndarray:
    """Per joint: its own rows violated at the unconstrained optimum (the C's test)."""
    x0 = np.linalg.solve(qp.H, -qp.f)
    soft = qp.kinds != "torque"
    v = qp.C[soft] @ x0
    lo, hi = qp.lower[soft], qp.upper[soft]
    with np.errstate(invalid="ignore"):
        bad = (v - lo < -_VIOLATED * (1 + np.abs(lo))) | (hi - v < -_VIOLATED * (1 + np.abs(hi)))
    n = int(qp.joints.max()) + 1
    out = np.zeros(n, bool)
    out[qp.joints[soft][bad]] = True
    return out


def phases_of(qps: list, dynamics_calls: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per step: the index in :data:`PHASES` and how many joints were solved alone."""
    alone = np.array([_violated_joints(qp).sum() for qp in qps])
    coupled = np.asarray(dynamics_calls) > 0
    return np.where(alone > 0, 1, 0) + np.where(coupled, 2, 0), alone
