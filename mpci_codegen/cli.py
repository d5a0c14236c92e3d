"""Command line: ``mpci-codegen codegen``, ``verify`` and ``simulate``.

mpci-codegen codegen [--config FILE] [--out DIR]     emit the C into DIR/<robot>/
mpci-codegen verify  [--config FILE] [--out DIR] [--samples N] [--results DIR]
compile it, compare with the reference
mpci-codegen simulate --config FILE [--scenario joint|J|F] [--plant nominal|mismatch|FILE] ...
run the generated laws in MuJoCo (:mod:`mpci_codegen.sim.simulate`)
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from .config import ControllerConfig, default_config, load_config
from .emit.generate import emit
from .errors import CodegenError, MpciError
from .model.robot import robot_for

__all__ = ["main", "verify"]


def _config(path: str | None) -> ControllerConfig:
    return load_config(path) if path else default_config()


def verify(cfg: ControllerConfig, out: Path, samples: int = 200, seed: int = 0) -> dict[str, dict[str, float]]:
    """Compile ``out/<robot>`` and compare every emitted function with the reference (:mod:`.verify`).

    The constrained laws are compared on states with each kind of limit active; the relaxed
    instances among them are counted in ``verify.relaxed`` (law → count).
    """
    from .check.reference import Reference
    from .check.verify import compare, compare_constrained
    from .runtime.library import GeneratedLibrary

    lib = GeneratedLibrary(out / cfg.name)
    ref = Reference(robot_for(cfg), cfg)
    worst = compare(lib, ref, list(lib.functions), samples=samples, seed=seed)
    qp_laws = list(lib.metadata.get("constrained", {}).get("laws", {}))
    constrained, relaxed = compare_constrained(lib, ref, qp_laws, samples=samples, seed=seed)
    verify.relaxed = relaxed
    return {**worst, **constrained}


def _write_report(path: Path, data: dict) -> None:
    import json

    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(data, indent=2, sort_keys=True) + "\n", encoding="utf-8")
    except OSError as exc:
        raise CodegenError(f"cannot write {path}: {exc.strerror}") from exc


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
    args = parser.parse_args(argv)
    try:
        cfg = _config(args.config)
        out = Path(args.out)
        if args.command == "codegen":
            t0 = time.perf_counter()
            res = emit(cfg, out)
            ops = ", ".join(f"{k} {v['operations']}" for k, v in res.metadata["functions"].items())
            print(f"wrote {res.source}, {res.header}, {res.metadata_file} in {time.perf_counter() - t0:.2f} s")
            print(f"operations: {ops}")
        else:
            from .check.verify import tolerances

            bounds = tolerances(cfg.precision)
            worst = verify(cfg, out, samples=args.samples)
            failed = []
            for law, outputs in worst.items():
                parts = []
                for name, err in outputs.items():
                    tol = bounds[law][name]
                    parts.append(f"{name} {err:.2e} (<= {tol:g})")
                    if err > tol:
                        failed.append(f"{law}.{name}")
                print(f"{law:13s} max |C - reference|: " + ", ".join(parts))
            if failed:
                print(f"FAILED: {', '.join(failed)} beyond tolerance", file=sys.stderr)
                return 1
            count = f"{len(worst)} functions ({cfg.precision})"
            print(f"all {count} agree with the reference on {args.samples} random inputs each")
            if verify.relaxed:
                from .check.verify import LIMIT_KINDS

                kinds = ", ".join(LIMIT_KINDS)
                counts = ", ".join(f"{law} {k}" for law, k in verify.relaxed.items())
                print(f"constrained laws: {args.samples} inputs per kind of limit ({kinds}); relaxed: {counts}")
            if args.results:
                from .check.verify import report

                _write_report(
                    Path(args.results) / f"verify_{cfg.name}.json",
                    report(cfg.name, cfg.precision, worst, args.samples, 0),
                )
    except MpciError as exc:
        print(f"mpci-codegen: error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
