"""Command line: ``mpci-codegen codegen`` and ``mpci-codegen verify``.

mpci-codegen codegen [--config FILE] [--out DIR]     emit the C into DIR/<robot>/
mpci-codegen verify  [--config FILE] [--out DIR] [--samples N]
compile it, compare with the reference
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from .config import ControllerConfig, default_config, load_config
from .emit import emit, robot_for
from .errors import MpciError

__all__ = ["main", "verify"]


def _config(path: str | None) -> ControllerConfig:
    return load_config(path) if path else default_config()


def verify(cfg: ControllerConfig, out: Path, samples: int = 200, seed: int = 0) -> dict[str, float]:
    """Max abs difference of each generated function against the reference on random inputs.

    Inputs: q uniform in ±π rad, dq in ±2 rad/s, ddq in ±10 rad/s², previews within
    0.1 rad of q, z within ±0.01 rad·s. Returns ``{law: max |C − reference|}``.
    """
    from .reference import Reference
    from .runtime import GeneratedLibrary

    lib = GeneratedLibrary(out / cfg.name)
    ref = Reference(robot_for(cfg), cfg)
    n, p = lib.n, lib.p
    rng = np.random.default_rng(seed)
    worst = {"rnea": 0.0, "fk": 0.0, "joint_mpc": 0.0, "joint_mpci": 0.0}
    for _ in range(samples):
        q, dq, ddq = rng.uniform(-np.pi, np.pi, n), rng.uniform(-2, 2, n), rng.uniform(-10, 10, n)
        preview = q[:, None] + rng.uniform(-0.1, 0.1, (n, p))
        qd_now, z = q + rng.uniform(-0.05, 0.05, n), rng.uniform(-0.01, 0.01, n)
        pairs = [
            ("rnea", lib.rnea(q, dq, ddq), ref.rnea(q, dq, ddq)),
            ("fk", lib.fk(q), ref.fk(q)),
            ("joint_mpc", lib.joint_mpc(q, dq, preview), ref.joint_mpc(q, dq, preview)),
            (
                "joint_mpci",
                np.concatenate(lib.joint_mpci(q, dq, qd_now, preview, z)),
                np.concatenate(ref.joint_mpci(q, dq, qd_now, preview, z)),
            ),
        ]
        for law, a, b in pairs:
            worst[law] = max(worst[law], float(np.max(np.abs(a - b))))
    return worst


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit status (2 for a user error)."""
    parser = argparse.ArgumentParser(prog="mpci-codegen", description="MPC-I controllers compiled to standalone C.")
    sub = parser.add_subparsers(dest="command", required=True)
    commands = (("codegen", "emit the C controller"), ("verify", "compile the C and compare it with the reference"))
    for name, text in commands:
        cmd = sub.add_parser(name, help=text)
        cmd.add_argument("--config", help="TOML configuration (default: the shipped UR5 file)")
        cmd.add_argument("--out", default="generated", help="output root folder (default: generated)")
        if name == "verify":
            cmd.add_argument("--samples", type=int, default=200, help="random inputs per function (default 200)")
            cmd.add_argument("--tol", type=float, default=1e-9, help="max abs difference allowed (default 1e-9)")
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
            worst = verify(cfg, out, samples=args.samples)
            for law, err in worst.items():
                print(f"{law:12s} max |C - reference| = {err:.3e}")
            if max(worst.values()) > args.tol:
                print(f"FAILED: a difference exceeds {args.tol:g}", file=sys.stderr)
                return 1
            print(f"all {len(worst)} functions agree within {args.tol:g} on {args.samples} random inputs")
    except MpciError as exc:
        print(f"mpci-codegen: error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
