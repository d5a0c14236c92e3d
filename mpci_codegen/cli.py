"""Command line: ``mpci-codegen codegen``, ``verify``, ``simulate`` and ``gains``.

mpci-codegen codegen [--config FILE] [--out DIR]     emit the C into DIR/<robot>/
mpci-codegen verify  [--config FILE] [--out DIR] [--samples N] [--results DIR]
compile it, compare with the reference
mpci-codegen simulate [--config FILE] [--scenario joint|J|F] [--plant nominal|mismatch|FILE] ...
run the generated laws in MuJoCo (:mod:`mpci_codegen.sim.simulate`)
mpci-codegen gains   [--config FILE] [--settling-time S | --bandwidth HZ] [--alpha-min A --alpha-max B | --plant FILE]
analyse the configuration's gains of one joint and propose others (docs/gains.md)
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from .config import ControllerConfig, default_config, load_config
from .emit.generate import emit
from .errors import MpciError
from .reports import write_json

__all__ = ["main", "verify"]


def _config(path: str | None) -> ControllerConfig:
    return load_config(path) if path else default_config()


def verify(
    cfg: ControllerConfig, out: Path, samples: int = 200, seed: int = 0, log=None
) -> tuple[dict, dict[str, int]]:
    """Compile ``out/<robot>`` and compare every emitted function with the reference (:mod:`.verify`).

    Returns ``({law: {output: max |C − reference|}}, {constrained law: relaxed instances})``: the
    constrained laws are compared on states with each kind of limit active, and the relaxed
    instances among them counted. ``log(line)``, if given, hears the progress (a line per law
    and per kind of limit).
    """
    from .check.verify import verify_folder

    return verify_folder(cfg, out, samples, seed, log=log)


def _verify_lines(worst: dict, bounds: dict) -> tuple[list[str], list[str]]:
    """``(one line per law, the measures beyond their bound)`` of a verify run."""
    from .check.verify import bound_text
    from .laws import LAWS

    lines, failed = [], []
    for law, outputs in worst.items():
        parts = []
        for name, err in outputs.items():
            tol = bounds[law][name]
            count = name in LAWS[law].names_out and LAWS[law].arg(name).at_most is not None
            value = f"{err:.0f}" if count else f"{err:.2e}"  # a count (the iterations), else a difference
            parts.append(f"{name} {value} ({bound_text(tol, '<=')})")
            if err > tol:
                failed.append((law, name))
        lines.append(f"{law:13s} max |C - reference|: " + ", ".join(parts))
    return lines, failed


def _verify_notes(worst: dict, bounds: dict, failed: list[tuple[str, str]], budget: int) -> list[str]:
    """Where each failed measure's worst value came from, and the laws whose solver stopped at its budget."""
    from .check.verify import Worst

    notes = []
    for law, name in failed:
        draw = getattr(worst[law], "draws", {}).get(name)
        if draw is not None:
            notes.append(f"  {law}.{name} {worst[law][name]:.3g} (<= {bounds[law][name]:g}) at {draw.describe()}")
    for law, w in worst.items():
        if isinstance(w, Worst) and w.capped:
            notes.append(
                f"  {law}: {w.capped} of {w.draws_made} draws stopped at the solver's budget of {budget} "
                "iterations (MPCI_WARN_ITER_LIMIT): raise [limits] max_iter"
            )
    return notes


def _verify(cfg: ControllerConfig, out: Path, args: argparse.Namespace) -> int:
    """``mpci-codegen verify``: each law's worst difference beside its bound; 1 if one is beyond it."""
    from .check.verify import DRAWS, budgets_of, report, tolerances
    from .runtime.metadata import load_metadata

    worst, relaxed = verify(cfg, out, samples=args.samples, log=lambda line: print(line, flush=True))
    budgets = budgets_of(load_metadata(out / cfg.name))
    bounds = tolerances(cfg.output.precision, budgets)
    lines, failed = _verify_lines(worst, bounds)
    print("\n".join(lines))
    notes = _verify_notes(worst, bounds, failed, budgets.get("max_iter", 0))
    if args.results:  # the record of a failed run too: each measure beside its bound
        write_json(
            Path(args.results) / f"verify_{cfg.name}.json",
            report(cfg.name, cfg.output.precision, worst, args.samples, 0, budgets),
        )
    if failed:
        print(f"FAILED: {', '.join(f'{law}.{name}' for law, name in failed)} beyond tolerance", file=sys.stderr)
        for line in notes:
            print(line, file=sys.stderr)
        return 1
    count = f"{len(worst)} functions ({cfg.output.precision})"
    print(f"all {count} agree with the reference on {args.samples} random inputs each")
    if relaxed:
        counts = ", ".join(f"{law} {k}" for law, k in relaxed.items())
        print(f"constrained laws: {args.samples} inputs per kind of limit ({', '.join(DRAWS)}); relaxed: {counts}")
    for line in notes:
        print(line)
    return 0


def _locked_lines(cfg: ControllerConfig) -> list[str]:
    """The joints of the robot's file fixed at zero in the emitted laws, and why (``RobotModel.locked``)."""
    from .model.robot import robot_for

    return [f"locked {joint}: {why}" for joint, why in robot_for(cfg).locked.items()]


def _friction_notes(cfg: ControllerConfig) -> list[str]:
    """What the one-joint analysis leaves out of the robot: Coulomb friction the laws do not model."""
    from .model.robot import robot_for

    terms = robot_for(cfg).terms
    if terms is None or terms.compensated or not any(terms.friction):
        return []
    lo, hi = min(f for f in terms.friction if f), max(terms.friction)
    size = f"{lo:g} N·m" if lo == hi else f"{lo:g}–{hi:g} N·m"
    return [
        f"the joints' Coulomb friction ({size}) is in the plant, not in the laws or this analysis: after "
        "a move it leaves a slow oscillation that k_i does not damp; a stiffer loop (a shorter dt) does "
        "(docs/arms.md, the z1's dry friction)"
    ]


def _alpha_range(cfg: ControllerConfig, args: argparse.Namespace) -> tuple[dict, list[str]]:
    """The α range and margin of ``gains`` (``GainSpec`` keywords) and the lines saying where they came from.

    ``--alpha-min``/``--alpha-max`` given: those (the rule's default for the other), nothing
    measured. Else the range is measured on the robot of ``cfg`` (:func:`mpci_codegen.sim.alpha.measured`)
    on ``--plant`` or the standard mismatch plant, with ``experiments.arms.MARGIN`` unless ``--margin``.
    """
    from .errors import GainsError

    given = {k: v for k, v in (("alpha_min", args.alpha_min), ("alpha_max", args.alpha_max)) if v is not None}
    margin = {} if args.margin is None else {"margin": args.margin}
    if given:
        if args.plant is not None:
            raise GainsError(
                "plant",
                "--plant measures the mass error factor range, --alpha-min/--alpha-max give it: give one or the other",
            )
        return {**given, **margin}, []
    from .experiments.arms import MARGIN
    from .model.robot import robot_for
    from .sim.alpha import measured

    (lo, hi), plant = measured(robot_for(cfg), args.plant)
    lines = [
        f"alpha measured on {plant} along the joint move: [{lo:.3g}, {hi:.3g}]"
        + ("" if margin else f", margin {MARGIN:g}")
        + " (--alpha-min A --alpha-max B to give your own)"
    ]
    return {"alpha_min": lo, "alpha_max": hi, "margin": MARGIN, **margin}, lines


def _gains(cfg: ControllerConfig, args: argparse.Namespace, source: str) -> None:
    """``mpci-codegen gains``: the analysis of ``cfg``'s gains, the proposed ones and their TOML lines."""
    from .design import GainSpec, LoopGains, analyse, propose, settling_time
    from .errors import GainsError

    current = LoopGains.from_config(cfg)
    want = {"settling_time": args.settling_time} if args.bandwidth is None else {"bandwidth": args.bandwidth}
    if args.settling_time is None and args.bandwidth is None:
        want = {"settling_time": settling_time(current)}  # as fast as today's gains
        if want["settling_time"] == float("inf"):
            raise GainsError(
                "settling_time",
                f"the gains of {source} are unstable at alpha = 1, so there is no settling time to keep: "
                "give --settling-time S or --bandwidth HZ",
            )
    alpha, measured = _alpha_range(cfg, args)
    delay = cfg.controller.delay if args.delay is None else args.delay
    spec = GainSpec.for_config(cfg, **alpha, **want, delay=delay)
    r, c = cfg.robot, cfg.controller
    print(f"{source}: robot {r.name or r.urdf or r.mjcf}, dt = {c.dt:g} s, p = {c.p}, m = {c.m}")
    for line in measured:
        print(line)
    print(f"current gains: gamma_theta {list(c.gamma_theta)}, gamma_w {list(c.gamma_w)}, k_i {list(c.k_i)}")
    print("\n".join(analyse(current, (spec.alpha_min, spec.alpha_max)).lines()))
    print(f"asked: {spec.describe()}")
    proposal = propose(spec)
    print("proposed gains:")
    print("\n".join(proposal.analysis.lines()))
    for note in [*proposal.notes, *_friction_notes(cfg)]:
        print(f"  note: {note}")
    print("paste into [controller]:")
    print("\n".join(proposal.toml_lines()))


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit status (2 for a user error)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:1] == ["simulate"]:  # its own parser (mpci_codegen.sim.simulate)
        from .sim.simulate import main as simulate_main

        return simulate_main(argv[1:], prog="mpci-codegen simulate")
    parser = argparse.ArgumentParser(prog="mpci-codegen", description="MPC-I controllers compiled to standalone C.")
    sub = parser.add_subparsers(dest="command", required=True)
    commands = (("codegen", "emit the C controller"), ("verify", "compile the C and compare it with the reference"))
    for name, text in commands:
        cmd = sub.add_parser(name, help=text)
        cmd.add_argument("--config", help="TOML configuration (default: the shipped UR5 file)")
        cmd.add_argument("--out", default="generated", help="output root folder (default: generated)")
        if name == "verify":
            cmd.add_argument("--samples", type=int, default=200, help="random inputs per function (default 200)")
            cmd.add_argument("--results", help="also write the figures to RESULTS/verify_<robot>.json")
    sub.add_parser("simulate", help="run a configuration's generated laws in MuJoCo on a scenario (--help)")
    cmd = sub.add_parser("gains", help="analyse one joint's loop under the gains and propose others (docs/gains.md)")
    cmd.add_argument("--config", help="TOML configuration (default: the shipped UR5 file)")
    want = cmd.add_mutually_exclusive_group()
    want.add_argument("--settling-time", type=float, help="2 %% settling time at alpha = 1 [s] (default: today's)")
    want.add_argument("--bandwidth", type=float, help="set-point bandwidth at alpha = 1 [Hz], instead")
    measured = "default: measured on the robot on --plant (docs/gains.md)"
    cmd.add_argument("--alpha-min", type=float, help=f"smallest mass error factor ({measured}; 0.5 if only -max)")
    cmd.add_argument("--alpha-max", type=float, help=f"largest mass error factor ({measured}; 1.5 if only -min)")
    cmd.add_argument("--plant", help="measure alpha on this mismatch TOML, as simulate --plant (default: mismatch)")
    cmd.add_argument(
        "--margin", type=float, help="stable over [alpha_min/M, alpha_max*M] (default 1.25 measured, 2 given)"
    )
    cmd.add_argument(
        "--delay",
        type=int,
        help="periods of input delay, compensated as the laws do, to be stable with (default: [controller] delay)",
    )
    args = parser.parse_args(argv)
    try:
        cfg = _config(args.config)
        if args.command == "gains":
            _gains(cfg, args, args.config or "the shipped UR5 configuration")
            return 0
        out = Path(args.out)
        if args.command == "codegen":
            t0 = time.perf_counter()
            res = emit(cfg, out)
            ops = ", ".join(f"{k} {v['operations']}" for k, v in res.metadata["laws"].items() if "operations" in v)
            print(f"wrote {res.source}, {res.header}, {res.metadata_file} in {time.perf_counter() - t0:.2f} s")
            print(f"operations (CasADi laws): {ops}")
            for line in _locked_lines(cfg):
                print(line)
        else:
            return _verify(cfg, out, args)
    except MpciError as exc:
        print(f"mpci-codegen: error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
