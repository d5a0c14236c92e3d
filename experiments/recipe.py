"""The recipe of ``docs/new-arm.md`` on arms nobody on the project tuned: Baxter's left arm, TALOS's, TIAGo's.

``python -m mpci_codegen.experiments.recipe --out results`` (part of ``make arms``) follows, for
each shipped configuration of :data:`RECIPE_ARMS` (``mpci_codegen/configs/<name>.toml``), the
steps the page gives a user, with the same functions the commands call:

1. **gains**: the α range measured on the standard mismatch plant (``mpci-codegen gains``'s
   default, margin 1.25); a settling time of 0.1 s asked, refused with the fastest the rule
   reaches (:attr:`~mpci_codegen.errors.InfeasibleGainsError.reachable`), and that one asked.
   The file's ``[controller]`` must be that proposal as ``gains`` prints it (3 significant
   digits): recorded, and a test fails if it is not;
2. **codegen** and **verify** (200 draws per law, each kind of limit) into a scratch folder;
3. **simulate** the ``joint`` scenario from the file's ``[task] rest_posture`` (``--start rest``)
   on the nominal and the mismatch plant: MPC, MPC-I and constrained MPC-I
   (``joint_mpci_qp``, under the URDF's speed and torque limits), each law's final and largest
   error [deg], the periods the controller clamped a torque, the joint-limit warnings and the
   plant's clipping, and the notes said before running;
4. the same joint move with the paper's UR5 gains, the starting point of the recipe, on the
   mismatch plant: what the recipe bought;
5. MPC-I on the mismatch plant from the middle of the ranges (``simulate``'s default start),
   with the notes said before it: what the file's start avoids.

It writes ``results/recipe.json``; :func:`table` renders it in ``docs/arms.md``.
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np
from mpci_codegen.sim.alpha import alpha_range
from mpci_codegen.sim.simulate import simulate

from mpci_codegen.config import ControllerConfig, load_config
from mpci_codegen.errors import InfeasibleGainsError
from mpci_codegen.model.robot import robot_for

from .arms import MARGIN, TARGET_MPCI_DEG, TARGET_RATIO, run_arms, verify_record

__all__ = [
    "RECIPE_ARMS",
    "LAWS",
    "config_path",
    "recipe_gains",
    "run_arm",
    "run_all",
    "within_target",
    "table",
    "notes_list",
    "main",
]

#: The shipped configurations the recipe made (``mpci_codegen/configs/<name>.toml``).
RECIPE_ARMS = ("baxter_left", "talos_left", "tiago_arm")
#: The laws simulated, by the labels ``simulate`` gives them.
LAWS = ("joint_mpc", "joint_mpci", "joint_mpci_qp")
#: The settling time first asked [s]: faster than any of these arms allows, so the rule names its fastest.
FIRST_ASK = 0.1


def config_path(name: str) -> Path:
    """The shipped configuration file of arm ``name``."""
    return Path(__file__).resolve().parent.parent / "mpci_codegen" / "configs" / f"{name}.toml"


def recipe_gains(cfg: ControllerConfig) -> dict:
    """Step 1: the rule's proposal at the fastest settling time it reaches for the measured α range.

    Returns ``{"alpha": [lo, hi], "settling_time": s, "pasted": {gamma_theta, gamma_w, k_i}}``,
    ``pasted`` as ``mpci-codegen gains`` prints them (3 significant digits).
    """
    import tomllib

    from mpci_codegen.design import GainSpec, propose

    lo, hi = alpha_range(robot_for(cfg))

    def ask(ts):
        return propose(GainSpec.for_config(cfg, settling_time=ts, alpha_min=lo, alpha_max=hi, margin=MARGIN))

    try:
        ask(FIRST_ASK)
        raise AssertionError(f"{cfg.name}: {FIRST_ASK} s was reached; the recipe expects it refused")
    except InfeasibleGainsError as exc:
        fastest = float(f"{exc.reachable:.3g}")
    pasted = tomllib.loads("\n".join(ask(fastest).toml_lines()))
    return {"alpha": [lo, hi], "settling_time": fastest, "pasted": pasted}


def _law_figures(result) -> dict:
    out = {}
    for label, m in result.metrics.items():
        out[label] = {
            "final_deg": float(np.abs(m["final_error_deg"]).max()),
            "max_deg": float(m["max_error_deg"]),
            "clamped": int(m["clamped_periods"]),
            "limit_warnings": int(m["joint_limit_periods"]),
            "plant_clipped": int(m["plant_clipped_periods"]),
            "periods": int(m["periods"]),
        }
    return out


def _simulate(cfg, generated: Path, plant: str, laws=LAWS, start: str = "rest") -> dict:
    result = simulate(cfg, "joint", plant, generated=generated, out=None, laws=list(laws), start=start)
    skip = ("locked ", "integrator", "mesh")
    return {"laws": _law_figures(result), "notes": [n for n in result.notes if not n.startswith(skip)]}


def run_arm(name: str, generated: Path, samples: int = 200, log=print) -> dict:
    """Everything the recipe's table says of one arm (see the module docstring)."""
    from mpci_codegen.emit.generate import emit

    t0 = time.perf_counter()
    cfg = load_config(config_path(name))
    robot = robot_for(cfg)
    gains = recipe_gains(cfg)
    file_gains = {k: list(getattr(cfg.controller, k)) for k in ("gamma_theta", "gamma_w", "k_i")}
    out: dict = {
        "n": robot.n,
        "urdf": cfg.robot.urdf,
        "frame": cfg.robot.frame,
        "locked": {"configured": list(cfg.robot.locked_joints), "all": len(robot.locked)},
        "gains": {**gains, "file": file_gains, "file_is_the_proposal": file_gains == gains["pasted"]},
        "max_iter": cfg.limits.budget,
    }
    emit(cfg, generated)
    out["verify"] = verify_record(cfg, generated, samples)
    out["joint"] = {plant: _simulate(cfg, generated, plant) for plant in ("nominal", "mismatch")}
    paper = cfg.replace(
        controller=asdict(ControllerConfig().controller), output={"prefix": f"{cfg.output.prefix}_paper"}
    )
    emit(paper, generated)
    out["paper_gains"] = _simulate(paper, generated, "mismatch", ("joint_mpc", "joint_mpci"))
    out["middle"] = _simulate(cfg, generated, "mismatch", ("joint_mpci",), start="middle")
    out["wall_s"] = time.perf_counter() - t0
    log(f"{name}: {out['wall_s']:.1f} s")
    return out


def run_all(out: str | Path = "results", arms=RECIPE_ARMS, samples: int = 200, log=print) -> dict:
    """:func:`run_arm` for every arm; writes ``recipe.json`` into ``out``."""
    return run_arms(run_arm, arms, out, "recipe.json", samples, log)


def within_target(arm: dict) -> bool:
    """MPC-I ≤ 0.05° at the end on both plants, and ≥ 10× below MPC on the mismatch plant."""
    j = {p: arm["joint"][p]["laws"] for p in ("nominal", "mismatch")}
    mpci = max(j[p]["MPC-I"]["final_deg"] for p in j)
    return (
        mpci <= TARGET_MPCI_DEG
        and j["mismatch"]["MPC"]["final_deg"] >= TARGET_RATIO * j["mismatch"]["MPC-I"]["final_deg"]
    )


def table(data: dict) -> str:
    """The recipe's table of ``docs/arms.md``: per arm, plant and law, the summary's figures."""
    lines = [
        "| arm | n | gains | verify | plant | law | final [deg] | largest [deg] | clamped | limit warnings "
        "| plant clipped | within target |",
        "|---|---:|---|---|---|---|---:|---:|---:|---:|---:|---|",
    ]
    for name, a in data["arms"].items():
        g = a["gains"]
        gains = f"rule: {g['settling_time']:g} s, α {g['alpha'][0]:.2f}–{g['alpha'][1]:.2f}"
        v = a["verify"]
        verdict = ("pass" if v["passed"] else "**fail**: " + ", ".join(v["failed"])) + (
            f" ({v['iterations']:.0f} of {a['max_iter']} iterations)"
        )
        target = "yes" if within_target(a) else "**no**"
        first = True
        for plant in ("nominal", "mismatch"):
            for label, r in a["joint"][plant]["laws"].items():
                head = f"| {name} | {a['n']} | {gains} | {verdict} |" if first else "| | | | |"
                lines.append(
                    f"{head} {plant} | {label} | {r['final_deg']:.3g} | {r['max_deg']:.3g} | {r['clamped']} "
                    f"| {r['limit_warnings']} | {r['plant_clipped']} | {target if first else ''} |"
                )
                first = False
        extra = [("paper's", label, r) for label, r in a["paper_gains"]["laws"].items()]
        extra += [("from the middle", label, r) for label, r in a.get("middle", {}).get("laws", {}).items()]
        for what, label, r in extra:
            lines.append(
                f"| | | {what} | | mismatch | {label} | {r['final_deg']:.3g} | {r['max_deg']:.3g} | {r['clamped']} "
                f"| {r['limit_warnings']} | {r['plant_clipped']} | |"
            )
    return "\n".join(lines) + "\n"


def notes_list(data: dict) -> str:
    """What ``simulate`` said before running each arm's move on the mismatch plant, from the middle of its ranges."""
    lines = []
    for name, a in data["arms"].items():
        notes = a.get("middle", {}).get("notes", [])
        lines += [f"- **{name}**: {n}." for n in notes] or [f"- **{name}**: nothing."]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    """``python -m mpci_codegen.experiments.recipe [--out results] [--arms baxter_left] [--samples N]``."""
    parser = argparse.ArgumentParser(
        prog="python -m mpci_codegen.experiments.recipe", description=__doc__.split("\n")[0]
    )
    parser.add_argument("--out", default="results")
    parser.add_argument("--arms", default=",".join(RECIPE_ARMS), help="comma-separated names (default: all)")
    parser.add_argument("--samples", type=int, default=200, help="verify's random inputs per law")
    args = parser.parse_args(argv)
    data = run_all(args.out, tuple(a for a in args.arms.split(",") if a), args.samples)
    print(table(data))
    print(f"{Path(args.out) / 'recipe.json'} in {data['wall_s']:.0f} s")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
