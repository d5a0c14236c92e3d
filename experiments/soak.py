"""Soak: Scenario F back and forth for a long time, on the mismatch plant with measurement noise.

The letter F (20 s) is drawn forwards, then backwards (its time reversal: every segment
is rest-to-rest, so the motion is smooth at the turns), again and again, by the stateful
C controller ``task_nik`` (what a firmware embeds) on :data:`SOAK_PLANT`: the mismatch
plant of ``docs/paper-notes.md`` (payload, ×1.1 masses, damping) plus Gaussian noise on
the measured q and dq.

:func:`soak` records per pass (20 s) the largest position and rotation errors, the
largest ``|z|`` and the saturated steps; the checks are that nothing is NaN, the integral
stays bounded, the error of the last passes stays within the first pass's bound (no
drift), and a rerun with the same seed, in a new process, gives the same bits.
``python -m mpci_codegen.experiments.soak`` (``make soak``) runs 30 minutes of simulated time and
writes ``results/soak.{json,md,png}``.

Units: s, rad, m, rad·s.
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from mpci_codegen.sim.closed_loop import run
from mpci_codegen.sim.metrics import task_errors
from mpci_codegen.sim.plant import MISMATCH, Plant

from mpci_codegen.runtime.stateful import StatefulTaskNIK

__all__ = ["BackAndForth", "SOAK_PLANT", "SoakResult", "soak", "soak_json", "summary_markdown", "main"]

#: The mismatch plant with measurement noise: 1e-4 rad on q, 1e-3 rad/s on dq (1σ), seed 7.
SOAK_PLANT = dataclasses.replace(MISMATCH, noise_q=1e-4, noise_dq=1e-3, seed=7)


@dataclass(frozen=True)
class BackAndForth:
    """A pose scenario played forwards, backwards, forwards, … for ``horizon`` [s]."""

    base: object
    horizon: float

    @property
    def start(self):
        """The joint vector the robot starts at (the base scenario's)."""
        return self.base.start

    def at(self, t: float) -> np.ndarray:
        """Desired pose at ``t`` [s]: even passes forwards, odd passes backwards."""
        period = self.base.duration
        k, r = divmod(t, period)
        return self.base.at(r if int(k) % 2 == 0 else period - r)

    def preview(self, t: float, dt: float, p: int) -> np.ndarray:
        """``T_d(t + iΔt)``, ``i = 1…p``, side by side (4 × 4p)."""
        return np.hstack([self.at(t + (i + 1) * dt) for i in range(p)])


@dataclass(frozen=True)
class SoakResult:
    """Per-pass figures of one soak run (one row per 20 s pass) and the run's digest.

    Attributes:
        passes: number of passes; ``duration``: simulated time [s]; ``wall``: wall time [s].
        position_max, rotation_max: largest ‖p_d − p‖ [m] and ‖log(R_dᵀR)‖ [rad] per pass.
        z_max: largest ``|z_j|`` per pass [rad·s]; ``saturated``: clamped steps per pass.
        finite: every recorded value finite; ``digest``: SHA-256 of q, τ and z (bitwise rerun check).
    """

    passes: int
    duration: float
    wall: float
    position_max: np.ndarray
    rotation_max: np.ndarray
    z_max: np.ndarray
    saturated: np.ndarray
    finite: bool
    digest: str

    def to_dict(self) -> dict:
        """JSON values."""
        out = dataclasses.asdict(self)
        for key in ("position_max", "rotation_max", "z_max", "saturated"):
            out[key] = np.asarray(out[key]).tolist()
        return out


def soak(setup, duration: float, plant=SOAK_PLANT) -> SoakResult:
    """Run the soak for ``duration`` [s] of simulated time (a whole number of 20 s passes)."""
    cfg = setup.cfg
    scenario = BackAndForth(setup.scenario_f, duration)
    controller = StatefulTaskNIK(setup.lib)
    t0 = time.perf_counter()
    trace = run(controller, Plant(setup.robot, plant), scenario, cfg.controller.dt, cfg.controller.p)
    wall = time.perf_counter() - t0
    rot, pos = (np.sqrt(e) for e in task_errors(trace))  # (79)-(80) are squared norms
    per = int(round(scenario.base.duration / cfg.controller.dt))
    passes = len(trace.tau) // per
    rows = [slice(i * per, (i + 1) * per) for i in range(passes)]
    sat = np.any(np.abs(trace.tau) >= setup.lib.safety.tau_max, axis=1)
    values = np.concatenate([trace.q.ravel(), trace.dq.ravel(), trace.tau.ravel(), trace.z.ravel()])
    digest = hashlib.sha256(trace.q.tobytes() + trace.tau.tobytes() + trace.z.tobytes()).hexdigest()
    return SoakResult(
        passes=passes,
        duration=float(duration),
        wall=wall,
        position_max=np.array([pos[r].max() for r in rows]),
        rotation_max=np.array([rot[r].max() for r in rows]),
        z_max=np.array([np.abs(trace.z[r]).max() for r in rows]),
        saturated=np.array([int(sat[r].sum()) for r in rows]),
        finite=bool(np.isfinite(values).all()),
        digest=digest,
    )


def soak_json(result: SoakResult, rerun: SoakResult | None = None) -> dict:
    """What ``soak.json`` holds: the run's per-pass figures and the rerun's digest."""
    return {"run": result.to_dict(), "rerun_digest": rerun.digest if rerun else None}


def soak_line(data: dict) -> str:
    """One sentence: simulated and wall time, finiteness and the bitwise rerun, from ``soak.json``."""
    run, rerun = data["run"], data.get("rerun_digest")
    return (
        f"{run['duration']:.0f} s simulated ({run['passes']} passes of the F, back and forth) in "
        f"{run['wall']:.0f} s: all values finite: {'yes' if run['finite'] else 'NO'}; "
        + (f"rerun in a new process identical: {'yes' if rerun == run['digest'] else 'NO'}." if rerun else "")
        + "\n"
    )


def soak_table(data: dict) -> str:
    """First pass against the worst later pass: errors, ``|z|`` and saturated steps, from ``soak.json``."""
    run = data["run"]

    def first_later(key):
        return run[key][0], max(run[key][1:])

    (p0, p1), (r0, r1), (z0, z1), (s0, s1) = (
        first_later(k) for k in ("position_max", "rotation_max", "z_max", "saturated")
    )
    lines = [
        "| | first pass | later passes (max) |",
        "|---|---|---|",
        f"| position error max [m] | {p0:.3g} | {p1:.3g} |",
        f"| rotation error max [rad] | {r0:.3g} | {r1:.3g} |",
        f"| max abs z [rad·s] | {z0:.3g} | {z1:.3g} |",
        f"| saturated steps | {s0} | {s1} |",
    ]
    return "\n".join(lines) + "\n"


def summary_markdown(data: dict) -> str:
    """``soak.md``: the sentence and the table, from ``soak.json`` (or :func:`soak_json`)."""
    return soak_line(data) + "\n" + soak_table(data)


def summary(result: SoakResult, rerun: SoakResult | None = None) -> str:
    """A Markdown paragraph and table of a soak run (:func:`summary_markdown` of its JSON)."""
    return summary_markdown(soak_json(result, rerun))


def figure(result: SoakResult, path) -> None:
    """Per-pass largest position and rotation errors and ``|z|``: a flat line is no drift."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    passes = np.arange(1, result.passes + 1)
    fig, axes = plt.subplots(3, 1, figsize=(7, 6), sharex=True)
    for ax, values, label in (
        (axes[0], np.asarray(result.position_max) * 1e3, "position error max [mm]"),
        (axes[1], result.rotation_max, "rotation error max [rad]"),
        (axes[2], result.z_max, "max |z| [rad·s]"),
    ):
        ax.plot(passes, values, ".-", lw=0.8)
        ax.set_ylabel(label)
        ax.set_ylim(0, 1.15 * float(np.max(values)))
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("pass of the F (20 s each; odd: forwards, even: backwards)")
    axes[0].set_title(f"Soak: {result.duration / 60:.0f} min, mismatch plant with measurement noise, task_nik (C)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def rerun_digest(duration: float, generated: str = "generated") -> str:
    """The digest of the same soak run in a fresh Python process (library loaded anew)."""
    cmd = [
        sys.executable,
        "-m",
        "mpci_codegen.experiments.soak",
        "--seconds",
        repr(duration),
        "--generated",
        str(generated),
        "--digest",
    ]
    out = subprocess.run(cmd, capture_output=True, text=True, check=True)
    return out.stdout.strip().splitlines()[-1]


def main(argv: list[str] | None = None) -> int:
    """``python -m mpci_codegen.experiments.soak [--minutes 30] [--out results]``: the long soak and its rerun."""
    from .paper import Setup

    parser = argparse.ArgumentParser(
        prog="python -m mpci_codegen.experiments.soak", description=__doc__.splitlines()[0]
    )
    parser.add_argument("--minutes", type=float, default=30.0, help="simulated time [min] (default 30)")
    parser.add_argument("--seconds", type=float, help="simulated time [s], instead of --minutes")
    parser.add_argument("--out", default="results")
    parser.add_argument("--generated", default="generated")
    parser.add_argument("--digest", action="store_true", help="only print the run's digest")
    args = parser.parse_args(argv)
    setup = Setup(generated=args.generated)
    seconds = args.seconds if args.seconds is not None else args.minutes * 60.0
    duration = round(seconds / setup.scenario_f.duration) * setup.scenario_f.duration
    first = soak(setup, duration)
    if args.digest:
        sys.stdout.write(first.digest + "\n")
        return 0
    second = SoakResult(**{**dataclasses.asdict(first), "digest": rerun_digest(duration, args.generated)})
    text = summary(first, second)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "soak.json").write_text(json.dumps(soak_json(first, second), indent=2) + "\n", encoding="utf-8")
    (out / "soak.md").write_text(text, encoding="utf-8")
    figure(first, out / "soak.png")
    sys.stdout.write(text)
    ok = first.finite and second.digest == first.digest
    return 0 if ok else 1


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
