"""Agreement of a generated library with the NumPy reference on random inputs.

Inputs, per function (``n`` joints, horizon ``p``):

* joint space: ``q`` uniform in ±π rad, ``dq`` in ±2 rad/s, ``ddq`` in ±10 rad/s²,
  previews and ``qd_now`` within 0.1 rad of ``q``, ``z`` within ±0.01 rad·s;
* task space: reachable poses ``T_d(k+i) = fk(q + i·δ)`` on a smooth joint path
  (``δ ~ N(0, 5 mrad)``) from a ``q`` whose path keeps the body Jacobian's smallest
  singular value ≥ 0.05: near a singularity the conversion (69) amplifies rounding by
  1/σ², and two correct implementations differ by more than these bounds (singular
  inputs are tested for finite, bounded output instead).

:data:`TOLERANCES` are the largest differences accepted, per output.
"""

from __future__ import annotations

import numpy as np

__all__ = ["TOLERANCES", "FLOAT_TOLERANCES", "tolerances", "sample", "compare"]

#: Largest accepted |C − reference| per (function, output) [the output's unit].
TOLERANCES: dict[str, dict[str, float]] = {
    "rnea": {"tau": 1e-9},
    "fk": {"T": 1e-12},
    "joint_mpc": {"tau": 1e-9},
    "joint_mpci": {"tau": 1e-9, "z_next": 1e-12},
    "task_nik": {"tau": 1e-8, "z_next": 1e-12, "qd_next": 1e-10},
    "task_ik": {"tau": 1e-8, "z_next": 1e-12, "qd_next": 1e-10, "unreachable": 0.0},
}


#: The same for a single-precision build (``precision = "float"``), against the double
#: reference of the same configuration: float's 24-bit mantissa (relative 6e-8 per
#: operation) through a few hundred to a few thousand operations, on torques up to 150 N·m.
FLOAT_TOLERANCES: dict[str, dict[str, float]] = {
    "rnea": {"tau": 1e-4},
    "fk": {"T": 1e-6},
    "joint_mpc": {"tau": 1e-3},
    "joint_mpci": {"tau": 1e-3, "z_next": 1e-7},
    "task_nik": {"tau": 1e-3, "z_next": 1e-7, "qd_next": 1e-5},
    "task_ik": {"tau": 1e-3, "z_next": 1e-7, "qd_next": 1e-5, "unreachable": 0.0},
}


def tolerances(precision: str) -> dict[str, dict[str, float]]:
    """:data:`TOLERANCES` or :data:`FLOAT_TOLERANCES` for a build precision."""
    return FLOAT_TOLERANCES if precision == "float" else TOLERANCES


def _generic_path(ref, rng, sigma_min: float = 0.05):
    n, p = ref.n, ref.p
    while True:
        q = rng.uniform(-np.pi, np.pi, n)
        step = rng.normal(scale=0.005, size=n)
        if min(np.linalg.svd(ref.body_jacobian(q + i * step), compute_uv=False)[-1] for i in range(p + 1)) >= sigma_min:
            return q, step


def sample(law: str, ref, rng) -> tuple:
    """One random input tuple for ``law``, in the order of its arguments."""
    n, p = ref.n, ref.p
    if law in ("rnea", "fk", "joint_mpc", "joint_mpci"):
        q = rng.uniform(-np.pi, np.pi, n)
        dq = rng.uniform(-2, 2, n)
        preview = q[:, None] + rng.uniform(-0.1, 0.1, (n, p))
        return {
            "rnea": (q, dq, rng.uniform(-10, 10, n)),
            "fk": (q,),
            "joint_mpc": (q, dq, preview),
            "joint_mpci": (q, dq, q + rng.uniform(-0.05, 0.05, n), preview, rng.uniform(-0.01, 0.01, n)),
        }[law]
    q, step = _generic_path(ref, rng)
    dq = rng.uniform(-1, 1, n)
    T_preview = np.hstack([ref.fk(q + (i + 1) * step) for i in range(p)])
    z = rng.uniform(-1e-3, 1e-3, n)
    qd_prev = q + rng.normal(scale=1e-3, size=n)
    if law == "task_nik":
        return q, dq, T_preview, qd_prev, z
    return q, dq, ref.fk(q + rng.normal(scale=1e-4, size=n)), T_preview, qd_prev, z


def compare(lib, ref, laws, samples: int = 200, seed: int = 0) -> dict[str, dict[str, float]]:
    """``{law: {output: max |C − reference|}}`` over ``samples`` random inputs per law."""
    worst: dict[str, dict[str, float]] = {}
    for law in laws:
        rng = np.random.default_rng(seed)
        names = list(TOLERANCES[law])
        worst[law] = dict.fromkeys(names, 0.0)
        for _ in range(samples):
            args = sample(law, ref, rng)
            got, want = getattr(lib, law)(*args), getattr(ref, law)(*args)
            got, want = (got, want) if isinstance(got, tuple) else ((got,), (want,))
            for name, a, b in zip(names, got, want, strict=True):
                worst[law][name] = max(worst[law][name], float(np.max(np.abs(np.asarray(a) - np.asarray(b)))))
    return worst
