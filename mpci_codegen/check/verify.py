"""Agreement of a generated library with the NumPy reference on random inputs.

The inputs of each law are drawn by the family its registry entry names
(``Law.samples``, :mod:`mpci_codegen.laws`), and picked by its argument names:

* ``joint``: ``q`` uniform in ±π rad, ``dq`` in ±2 rad/s, ``ddq`` in ±10 rad/s²,
  previews within 0.1 rad and ``qd_now`` within 0.05 rad of ``q``, ``z`` within ±0.01 rad·s;
* ``task``: reachable poses ``T_d(k+i) = fk(q + i·δ)`` on a smooth joint path
  (``δ ~ N(0, 5 mrad)``) from a ``q`` whose path keeps the body Jacobian's smallest
  singular value ≥ 0.05: near a singularity the conversion (69) amplifies rounding by
  1/σ², and two correct implementations differ by more than these bounds (singular
  inputs are tested for finite, bounded output instead).

The accepted differences are the registry's ``Arg.tol`` of each output (:func:`tolerances`),
over ``max(1, max |reference|)`` for an output marked ``relative`` (a solver's plan).

The constrained laws (:func:`compare_constrained`) draw the same states and, per
:data:`DRAWS`, limits around them that are active: positions a few hundredths of a
radian away, speeds and accelerations below what the unconstrained plan asks, torques a
fraction of the URDF's; ``all`` together; and every kind at once around a plan that holds
them all, with the state within them or past them (:func:`~.limit_draws.draw_limits`). Instances
whose limits cannot all hold are compared separately, by what defines their plan (:data:`RELAXED_TOLERANCE`): there the
reference is quadprog's solution of the penalised problem, whose plan is not well determined.
Its penalty (1e6 per unit) against the Hessian's smallest eigenvalue (1e-4 with the gains
rule's stiff gains on the UR10, 3.6e-6 with the z1's at 10 ms) leaves directions in which the
plan moves by 1e-5 rad/s² while its cost changes by 1e-8: two correct solvers disagree there,
and quadprog's dual method is not always the closer to the optimum (on the z1 at 10 ms it ends
up to 3.3e-9 beyond the C's violation, at a penalised objective above the C's). So a relaxed plan is checked by
the problem it solves:

* ``relaxed objective``: how far the penalised objective of the C's plan is above the
  reference's, over the penalty ``ρ`` [the limits' unit], or over the objective where it is larger
  than ``ρ`` (plans of 1e5 rad/s², TIAGo's arm with stiff gains: relative then); 0 where the C's
  is the lower;
* ``relaxed torque``: how far the C's plan is beyond its torque rows, which must hold [N·m];
* ``relaxed cost``: the paper's cost (26) of the plan, relative to ``1 + |cost|``;

and how far apart the two plans' violations (``relaxed violation``, per joint and kind of
limit) and the plans themselves (``relaxed plan``, ``max |ΔW|``) are is reported beside them
without a bound.
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass
from functools import partial

import numpy as np

from ..config import DEFAULT_MAX_ITER
from ..control.plan import ident_p0
from ..laws import LAWS, at_delay, flight_arg, ident_size, law_at, plan_rows, resolve
from ..status import CODES, STATUS, meaning
from .limit_draws import DRAWS, FEASIBLE, FEASIBLE_PAST, draw_limits

__all__ = [
    "RELAXED_TOLERANCE",
    "RELAXED_REPORTED",
    "RELAXED_OUTPUTS",
    "DRAWS",
    "Draw",
    "Worst",
    "budgets_of",
    "tolerances",
    "bound_text",
    "sample",
    "constrained_sample",
    "compare",
    "reference_law",
    "compare_constrained",
    "max_difference",
    "report",
    "markdown",
]

#: The relaxed plans' accepted measures (double, float): ``relaxed objective`` and ``relaxed
#: torque`` [the limits' unit], ``relaxed cost`` [relative]. The penalised problem's weights span 1e-6
#: to 1e6, so float's 6e-8 leaves about one digit of a relaxed plan (docs/constrained.md).
#: Float's relaxed torque is the torque's own bound: the C's plan holds its own torque rows, which the
#: rule's z+ in float (``joint_mpci_qp``'s ``z_next``: 7e-6 rad·s from the double on the UR5) moves by
#: kappa M dz, about 2e-3 N·m (measured: 1.8e-3).
#: Double's relaxed cost is what the objective's bound leaves it: a plan within 1e-9 ρ of the
#: optimum may trade 5e-9 of slack (ρ × 5e-9 = 5e-3) for as much cost. Measured on the UR5 ('all'
#: draw 106): the C's plan 5e-9 rad/s less beyond a speed limit, its cost 5.7e-3 higher (6.9e-5
#: relative), its objective 7e-4 above quadprog's (1.7e-9 of it, 7e-10 ρ).
RELAXED_TOLERANCE = {"relaxed objective": (1e-9, 1e-3), "relaxed torque": (1e-9, 5e-3), "relaxed cost": (1e-4, 1e-1)}
#: What a relaxed instance reports without a bound: how far apart the violations and the plans are.
RELAXED_REPORTED = ("relaxed violation", "relaxed plan")
#: What a relaxed instance reports: the bounded measures, then the reported ones.
RELAXED_OUTPUTS = (*RELAXED_TOLERANCE, *RELAXED_REPORTED)


def _measures(entry) -> tuple[str, ...]:
    """What verify reports of a law: its outputs, and for a constrained law the relaxed plans' measures."""
    return (*entry.names_out, *(RELAXED_OUTPUTS if entry.kind == "constrained" else ()))


def tolerances(precision: str, budgets: dict | None = None) -> dict[str, dict[str, float]]:
    """Largest accepted |C − reference| per (law, output) [the output's unit], for a build precision.

    From the registry (``Arg.tol``: double, or a float build against the double reference:
    float's 24-bit mantissa, relative 6e-8 per operation, through a few hundred to a few thousand
    operations on torques up to 150 N·m), and :data:`RELAXED_TOLERANCE` for the constrained laws.
    A count bounded ``at_most`` a folder's value (the solver's iterations) is bounded by
    ``budgets[value]`` (the folder's metadata's ``constrained`` section, :func:`budgets_of`; default
    the configuration's :data:`~mpci_codegen.config.DEFAULT_MAX_ITER`).
    """
    budgets = {"max_iter": DEFAULT_MAX_ITER} if budgets is None else budgets
    col = 1 if precision == "float" else 0
    out: dict[str, dict[str, float]] = {}
    for name, entry in LAWS.items():
        bounds = {}
        for a in at_delay(entry, 1).outputs:  # with a predicting law's w_flight_next
            if a.tol is not None:
                bounds[a.name] = a.tol[col]
            else:
                bounds[a.name] = float(budgets.get(a.at_most, np.inf))
        if entry.kind == "constrained":
            bounds.update({k: v[col] for k, v in RELAXED_TOLERANCE.items()})
            bounds.update(dict.fromkeys(RELAXED_REPORTED, np.inf))
        out[name] = bounds
    return out


def budgets_of(metadata: dict) -> dict[str, int]:
    """The values of a generated folder that bound a count (``at_most``): ``{"max_iter": N}``, or ``{}``."""
    return {"max_iter": int(metadata["constrained"]["max_iter"])} if metadata.get("constrained") else {}


@dataclass(frozen=True)
class Draw:
    """One draw of :func:`compare_constrained`: which limits and sample, what the C returned.

    Attributes:
        kind: the kind of limit drawn (:data:`DRAWS`).
        index: the sample's index among that kind's draws, from 0.
        status: the C's status (``MPCI_OK`` or warning bits, :mod:`mpci_codegen.status`).
        iterations: the solver's iterations of that plan.
        budget: the folder's ``max_iter`` [iterations].

    """

    kind: str
    index: int
    status: int
    iterations: int
    budget: int

    @property
    def capped(self) -> bool:
        """The solver stopped at its budget (``MPCI_WARN_ITER_LIMIT``)."""
        return bool(self.status & CODES["WARN_ITER_LIMIT"])

    def describe(self) -> str:
        """The draw, its status bits with their meanings, and what to do when it stopped at the budget."""
        bits = " + ".join(s.macro for s in STATUS if s.code > 0 and self.status & s.code) or "MPCI_OK"
        text = (
            f"draw {self.index} of the {self.kind!r} limits, status {self.status} ({bits}: {meaning(self.status)}), "
            f"{self.iterations} iterations"
        )
        if self.capped:
            text += f"; the solver stopped at its budget of {self.budget} iterations: raise [limits] max_iter"
        return text


class Worst(dict):
    """``{measure: worst value}`` of one constrained law, with where each came from.

    Attributes:
        draws: ``{measure: Draw}``, the draw of each nonzero worst value.
        capped: how many draws stopped at the solver's budget (``MPCI_WARN_ITER_LIMIT``).
        draws_made: how many draws were compared.

    """

    def __init__(self, values: dict):
        super().__init__(values)
        self.draws: dict[str, Draw] = {}
        self.capped = 0
        self.draws_made = 0

    def keep(self, name: str, value: float, draw: Draw) -> None:
        """Keep ``value`` of ``name`` and its draw if it is the worst so far."""
        if value > self[name]:
            self[name] = value
            self.draws[name] = draw


def _generic_path(ref, rng, sigma_min: float = 0.05):
    n, p = ref.n, ref.p
    while True:
        q = rng.uniform(-np.pi, np.pi, n)
        step = rng.normal(scale=0.005, size=n)
        if min(np.linalg.svd(ref.body_jacobian(q + i * step), compute_uv=False)[-1] for i in range(p + 1)) >= sigma_min:
            return q, step


def _flight(ref, rng, size: float) -> np.ndarray:
    """Accelerations in flight within ``±size`` [rad/s²], shaped as a caller passes them (one period: a vector)."""
    return rng.uniform(-size, size, flight_arg(ref.delay).array_shape(ref.n, ref.p))


def _joint_pool(ref, rng) -> dict:
    n, p = ref.n, ref.p
    q = rng.uniform(-np.pi, np.pi, n)
    dq = rng.uniform(-2, 2, n)
    preview = q[:, None] + rng.uniform(-0.1, 0.1, (n, p))
    ddq = rng.uniform(-10, 10, n)
    qd_now = q + rng.uniform(-0.05, 0.05, n)
    z = rng.uniform(-0.01, 0.01, n)
    pool = {"q": q, "dq": dq, "ddq": ddq, "qd_preview": preview, "qd_now": qd_now, "z": z}
    pool["dqd_now"] = lambda: dq + rng.uniform(-0.5, 0.5, n)  # drawn only by the laws that take them
    pool["ddqd_now"] = lambda: rng.uniform(-10, 10, n)
    pool["w_flight"] = lambda: _flight(ref, rng, 5.0)  # drawn only with a delay
    return pool


def _task_pool(ref, rng) -> dict:
    n, p = ref.n, ref.p
    q, step = _generic_path(ref, rng)
    dq = rng.uniform(-1, 1, n)
    T_preview = np.hstack([ref.fk(q + (i + 1) * step) for i in range(p)])
    z = rng.uniform(-1e-3, 1e-3, n)
    qd_prev = q + rng.normal(scale=1e-3, size=n)
    pool = {"q": q, "dq": dq, "T_preview": T_preview, "qd_prev": qd_prev, "z": z}
    pool["T_now"] = lambda: ref.fk(q + rng.normal(scale=1e-4, size=n))  # drawn only by laws that take it
    pool["w_flight"] = lambda: _flight(ref, rng, 1.0)  # drawn only with a delay
    return pool


def _rule(ref, rng, q, dq):
    """A random state of the integral's rule (``rule``, n × 7).

    A last velocity prediction near the measured one (a few rad/s² of disturbance), a
    disturbance estimate, torque sides, limited and started joints (mostly started), a last first
    acceleration and a last command near the torque that holds the arm (0 where the robot adds
    it: gravity excluded).
    """
    n, dt = ref.n, ref.cfg.controller.dt
    predicted = dq + rng.normal(scale=5.0 * dt, size=n)
    started = rng.random(n) < 0.8
    hold = ref.holding_command(q)
    effort = np.where(np.isfinite(ref.robot.effort_limit), ref.robot.effort_limit, 100.0)
    tau_last = hold + effort * rng.uniform(-0.1, 0.1, n)
    columns = (predicted, rng.uniform(-20, 20, n), rng.integers(-1, 2, n), rng.random(n) < 0.5, started)
    columns = (*columns, rng.uniform(-10, 10, n), tau_last)
    return np.column_stack(columns).astype(float)


def _ident(ref, rng, q, dq):
    """A random state of the identification (``ident``): an estimate, a ``P`` near its start, a last step.

    The first step (started 0) for a fifth of the draws; else a payload of up to 1.5 kg, a scale
    within ±0.1, dampings up to 2 N·m·s/rad, ``P`` its start's diagonal scaled by 0.1–1 and
    correlated, and a last step one period back along ``dq`` with a torque of up to 20 N·m.
    """
    n, dt = ref.n, ref.cfg.controller.dt
    k = 11 + n
    if rng.random() < 0.2:
        return np.zeros(ident_size(n))
    theta = np.concatenate(
        [[rng.uniform(0, 1.5)], rng.uniform(-0.05, 0.05, 3), rng.uniform(-1e-3, 1e-3, 6), [rng.uniform(-0.1, 0.1)]]
    )
    theta = np.concatenate([theta, rng.uniform(0, 2, n)])
    root = np.sqrt(ident_p0(n) * rng.uniform(0.1, 1.0, k))
    corr = np.eye(k) + 0.1 * rng.uniform(-1, 1, (k, k))
    P = (root[:, None] * corr) @ (corr.T * root[None, :]) / 2.0
    prev = (q - dt * dq + rng.normal(scale=1e-3, size=n), dq + rng.normal(scale=0.05, size=n))
    return np.concatenate([theta, P.ravel(order="F"), *prev, rng.uniform(-20, 20, n), [1.0]])


def _warm(ref, rng):
    """A random warm start of the solver (``warm``): none for half the draws, else a twentieth of the rows.

    Whatever it names, the C's optimum is the same: the draws check that it is the reference's.
    (A random one costs iterations a real one saves: cold for half the draws keeps the budget's
    check that of the laws' own use.)
    """
    rows = plan_rows(ref.n, ref.p, ref.cfg.controller.m)
    if rng.random() < 0.5:
        return np.zeros(rows)
    return rng.choice([-1.0, 0.0, 1.0], size=rows, p=[0.025, 0.95, 0.025])


def _no_onset(entry, args) -> tuple:
    """``args`` with the rule not started (its first step).

    The integral is then MPC-I's, so it (and the plan a feasible draw widens its limits around)
    does not depend on the limits drawn.
    """
    i = [a.name for a in entry.inputs].index("rule")
    rule = np.array(args[i], dtype=float)
    rule[:, 4] = 0.0
    return (*args[:i], rule, *args[i + 1 :])


def _with_rule(pool_fn):
    def pool(ref, rng):
        out = pool_fn(ref, rng)
        out["rule"] = lambda: _rule(ref, rng, out["q"], out["dq"])  # drawn only by the constrained laws
        out["warm"] = lambda: _warm(ref, rng)
        # its own stream, seeded by the draw's q: the other inputs are drawn as before it existed
        out["ident"] = lambda: _ident(ref, np.random.default_rng(zlib.crc32(out["q"].tobytes())), out["q"], out["dq"])
        return out

    return pool


_POOLS = {"joint": _with_rule(_joint_pool), "task": _with_rule(_task_pool)}


def _draw(pool: dict, args) -> tuple:
    """The values of ``args`` (registry arguments) from a pool, drawing those that are drawn per call."""
    return tuple(pool[a.name]() if callable(pool[a.name]) else pool[a.name] for a in args)


def sample(law: str, ref, rng) -> tuple:
    """One random input tuple for ``law`` as emitted with ``ref``'s delay, in the order of its arguments."""
    entry = law_at(law, ref.delay)
    return _draw(_POOLS[entry.samples](ref, rng), entry.inputs)


def constrained_sample(law: str, ref, rng, kind: str | None = None) -> tuple[dict, tuple]:
    """One random state for constrained ``law``: ``(pool, its inputs but the limits)``; limits: :mod:`.limit_draws`.

    For the feasible kinds of draw the integral rule's state is a first step's (:func:`_no_onset`).
    """
    entry = law_at(law, ref.delay)
    pool = _POOLS[entry.samples](ref, rng)
    if kind not in (FEASIBLE, FEASIBLE_PAST):
        # a random warm start can take the relaxed (penalised) problem, whose weights span 1e-6 to
        # 1e6, to another point within its solver's tolerance, and a random identification's state
        # moves float's torque rows by its own rounding (its estimate from a P near its start: a
        # float relaxed cost of 0.15 against 1.6e-4 without): both random for the feasible kinds only,
        # where the estimate's torque is checked against the reference's
        pool["warm"] = np.zeros(plan_rows(ref.n, ref.p, ref.cfg.controller.m))
        pool["ident"] = np.zeros(ident_size(ref.n))
    args = _draw(pool, entry.inputs[:-1])
    return pool, (_no_onset(entry, args) if kind in (FEASIBLE, FEASIBLE_PAST) else args)


def reference_law(ref, law: str):
    """The NumPy reference of ``law`` over ``ref``: its entry's ``reference``, else ``ref``'s method of its name."""
    entry = LAWS[law]
    if entry.reference is None:
        return getattr(ref, law)
    return partial(resolve(entry.reference), ref)


def max_difference(got, want, relative=None) -> list[float]:
    """``max |got − want|`` per output of one call (a single output or a tuple of them).

    ``relative``: per output, whether it is divided by ``max(1, max |want|)`` (``Arg.relative``).
    """
    got, want = (got, want) if isinstance(got, tuple) else ((got,), (want,))
    relative = relative or (False,) * len(want)
    return [_difference(a, b, rel) for a, b, rel in zip(got, want, relative, strict=True)]


def _difference(got, want, relative: bool) -> float:
    """``max |got − want|``, over ``max(1, max |want|)`` when ``relative`` (``Arg.relative``)."""
    want = np.asarray(want)
    d = float(np.max(np.abs(np.asarray(got) - want)))
    return d / max(1.0, float(np.max(np.abs(want)))) if relative else d


def compare(lib, ref, laws, samples: int = 200, seed: int = 0, log=None) -> dict[str, dict[str, float]]:
    """``{law: {output: max |C − reference|}}`` over ``samples`` random inputs per law.

    ``log(line)``, if given, is called before each law (progress only: the results do not depend on it).
    """
    worst: dict[str, dict[str, float]] = {}
    for i, law in enumerate(laws):
        if log is not None:
            log(f"verify {law} ({i + 1} of {len(laws)}): {samples} inputs")
        rng = np.random.default_rng(seed)
        entry = law_at(law, ref.delay)
        names, relative = entry.names_out, tuple(a.relative for a in entry.outputs)
        worst[law] = dict.fromkeys(names, 0.0)
        for _ in range(samples):
            args = sample(law, ref, rng)
            diffs = max_difference(getattr(lib, law)(*args), reference_law(ref, law)(*args), relative)
            for name, d in zip(names, diffs, strict=True):
                worst[law][name] = max(worst[law][name], d)
    return worst


#: Draws of a state and feasible limits tried before verify gives up (the braking rows can
#: conflict with limits that hold ``W₀``; without them the first draw always holds).
FEASIBLE_TRIES = 50


def _drawn(kind: str, ref, cref, law: str, rng):
    """``(pool, args, limits, the reference's outputs, its plan)``: one draw of a state and limits of ``kind``.

    A feasible kind is drawn again, state and limits (at most :data:`FEASIBLE_TRIES` times),
    where the reference had to relax it: with ``[limits] braking`` the braking rows, which the
    limits are not read from, can make limits that ``W₀`` holds infeasible together.
    """
    for _ in range(FEASIBLE_TRIES if kind in (FEASIBLE, FEASIBLE_PAST) else 1):
        pool, args = constrained_sample(law, ref, rng, kind)
        probe = partial(getattr(cref, law), *args)
        lim = draw_limits(kind, ref, pool, rng, probe)
        *want, plan = probe(lim)
        if kind not in (FEASIBLE, FEASIBLE_PAST) or not plan.relaxed:
            return pool, args, lim, want, plan
    raise RuntimeError(
        f"verify drew {kind!r} limits that the reference had to relax, {FEASIBLE_TRIES} times: {lim.tolist()}"
    )


def compare_constrained(lib, ref, laws, samples: int = 200, seed: int = 0, log=None) -> tuple[dict, dict]:
    """``({law: Worst}, {law: relaxed instances})`` for the constrained laws.

    ``samples`` random states per kind of :data:`DRAWS`; the reference is
    :class:`~mpci_codegen.check.plan_reference.ConstrainedReference`'s stateless law. Each
    :class:`Worst` is ``{output: max |C − reference|}`` (over ``max(1, max |reference|)`` for an
    output marked ``relative``, the plan) and keeps the draw of each worst value
    (its kind, index and the C's status) and how many draws stopped at the solver's budget.
    ``log(line)``, if given, is called before each law's kind of limit (progress only).
    """
    from ..control.plan import PENALTY
    from ..runtime.constrained import ConstrainedLaw
    from .plan_reference import VIOLATION_KINDS, ConstrainedReference

    cref = ConstrainedReference(ref)
    budget = budgets_of(lib.metadata).get("max_iter", DEFAULT_MAX_ITER)
    worst: dict[str, Worst] = {}
    relaxed: dict[str, int] = {}
    for law in laws:
        entry, c_law = law_at(law, ref.delay), ConstrainedLaw(lib, law)
        names = [a.name for a in entry.outputs if a.tol is not None]
        counts = [a.name for a in entry.outputs if a.at_most is not None]
        relative = {a.name: a.relative for a in entry.outputs}
        worst[law] = Worst(dict.fromkeys([*names, *counts, *RELAXED_OUTPUTS], 0.0))
        relaxed[law] = 0
        rng = np.random.default_rng(seed)
        for kind in DRAWS:
            if log is not None:
                log(f"verify {law}: {samples} draws of {kind!r} limits")
            for index in range(samples):
                pool, args, lim, want, plan = _drawn(kind, ref, cref, law, rng)
                got = c_law(*args, lim)
                draw = Draw(kind, index, int(got.status), int(got.iterations), budget)
                worst[law].draws_made += 1
                worst[law].capped += draw.capped
                outs = {"tau": got.tau, "z_next": got.z_next, "w_plan": got.w_plan, "qd_next": got.qd_next}
                outs["rule_next"], outs["ident_next"] = got.rule_next, got.ident_next
                if "w_flight_next" in names:  # with a delay
                    outs["w_flight_next"] = got.w_flight_next
                for name in counts:  # the C's own count, bounded by the folder's budget (at_most)
                    worst[law].keep(name, float(getattr(got, name)), draw)
                if plan.relaxed:
                    relaxed[law] += 1
                    qp = plan.qp
                    x_c, x_ref = (
                        np.asarray(got.w_plan).ravel(),
                        np.asarray(want[names.index("w_plan")]).ravel(),
                    )  # joint-major
                    cost = qp.cost(x_ref)
                    v_c, v_ref = qp.violation(x_c, ref.n), qp.violation(x_ref, ref.n)
                    objective = qp.penalised(x_ref, ref.n)
                    gap = (qp.penalised(x_c, ref.n) - objective) / max(PENALTY, abs(objective))
                    diffs = {
                        "relaxed objective": max(gap, 0.0),
                        "relaxed torque": np.max(v_c[:, VIOLATION_KINDS.index("torque")]),
                        "relaxed cost": abs(qp.cost(x_c) - cost) / (1.0 + abs(cost)),
                        "relaxed violation": np.max(np.abs(v_c - v_ref)),
                        "relaxed plan": np.max(np.abs(x_c - x_ref)),
                    }
                    for name, d in diffs.items():
                        worst[law].keep(name, float(d), draw)
                    continue
                for name, w in zip(names, want, strict=True):
                    worst[law].keep(name, _difference(outs[name], w, relative[name]), draw)
    return worst, relaxed


def report(
    name: str, precision: str, worst: dict[str, dict[str, float]], samples: int, seed: int, budgets: dict | None = None
) -> dict:
    """The JSON of one verify run (``results/verify_<name>.json``): each output's worst difference and bound.

    ``budgets``: the folder's bounds of its counts (:func:`budgets_of`), as for :func:`tolerances`.
    """
    bounds = tolerances(precision, budgets)
    return {
        "config": name,
        "precision": precision,
        "samples": samples,
        "seed": seed,
        "laws": {
            law: {out: {"max": err, "bound": _json_bound(bounds[law][out])} for out, err in outputs.items()}
            for law, outputs in worst.items()
        },
    }


def _json_bound(bound: float) -> float | None:
    return float(bound) if np.isfinite(bound) else None  # None: reported, not bounded


def bound_text(bound: float | None, at_most: str = "≤") -> str:
    """An output's bound as printed: ``≤ 1e-09``, or ``no bound`` for one that is only reported."""
    return "no bound" if bound is None or not np.isfinite(bound) else f"{at_most} {bound:g}"


def markdown(reports: list[dict]) -> str:
    """One table of verify reports (:func:`report`): per law and output, max |C − reference| beside its bound."""
    head = "| law | output | " + " | ".join(f"{r['config']} ({r['precision']})" for r in reports) + " |"
    lines = [head, "|---|---|" + "---:|" * len(reports)]
    for law, entry in LAWS.items():
        for out in _measures(entry):
            cells = []
            for r in reports:
                v = r["laws"].get(law, {}).get(out)
                count = out in entry.names_out and entry.arg(out).at_most is not None  # the iterations
                value = "" if v is None else (f"{v['max']:.0f}" if count else f"{v['max']:.2e}")
                cells.append("" if v is None else f"{value} ({bound_text(v['bound'])})")
            if any(cells):
                lines.append(f"| `{law}` | `{out}` | " + " | ".join(cells) + " |")
    samples = {r["samples"] for r in reports}
    return "\n".join(lines) + f"\n\nMax over {', '.join(map(str, sorted(samples)))} random inputs per law.\n"


def verify_folder(cfg, out, samples: int = 200, seed: int = 0, log=None) -> tuple[dict[str, dict[str, float]], dict]:
    """Compile ``out/<cfg.name>`` and compare every emitted function with the reference.

    The constrained laws are compared on states with each kind of limit active
    (:func:`compare_constrained`). Returns ``({law: {output: max |C − reference|}},
    {constrained law: relaxed instances})``. ``log(line)``, if given, hears the progress
    (:func:`compare`, :func:`compare_constrained`).

    Verify checks the folder that is there, so it does not generate one: a folder generated from
    another configuration, or by another generator, is refused before anything is compiled.

    Raises:
        StaleGeneratedError: the folder's configuration digest is not ``cfg``'s
            (:func:`~mpci_codegen.runtime.metadata.check_fresh`; the message names the keys).
    """
    from pathlib import Path

    from ..model.robot import robot_for
    from ..runtime.library import GeneratedLibrary
    from ..runtime.metadata import check_fresh
    from .reference import Reference

    check_fresh(Path(out) / cfg.name, cfg)
    lib = GeneratedLibrary(Path(out) / cfg.name)
    ref = Reference(robot_for(cfg), cfg)
    worst = compare(lib, ref, list(lib.functions), samples=samples, seed=seed, log=log)
    laws = [law for law, sig in lib.metadata["laws"].items() if sig["kind"] == "constrained"]
    constrained, relaxed = compare_constrained(lib, ref, laws, samples=samples, seed=seed, log=log)
    return {**worst, **constrained}, relaxed
