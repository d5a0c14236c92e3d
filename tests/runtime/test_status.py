"""Every documented status of every stateful C function, called through ctypes.

For each stateful law (its arguments enumerated from :mod:`mpci_codegen.laws`, so a new law
is covered without editing this file), ``<prefix>_<law>_init``, ``_set_torque_limit`` and
``_step`` are called with each NULL argument, NaN and ±Inf in each input, bad torque limits,
non-rigid poses, an overflowing law and inputs that raise each warning bit; the expected
codes are :data:`mpci_codegen.status.CODES`. The documented contract (``<prefix>_ctrl.h``):

* an error is negative; ``MPCI_ERR_NULL`` writes nothing (not the struct, not ``tau``); every
  other error sets ``tau`` to zero, clears the flags ``saturated`` and ``outside``, and
  leaves the state (the integral, the previous θd, the limits) unchanged;
* a success returns the sum of its warning bits, with the flags naming the joints;
* ``_init`` over any bytes leaves z = 0, has_qd_prev = 0 (or the given qd0), zero flags and
  the configuration's limits, so the first step is the first step of a zeroed struct.

A pointer argument of ``None`` is a NULL pointer.
"""

import ctypes

import numpy as np
import pytest

from mpci_codegen.check.verify import sample
from mpci_codegen.laws import LAWS, stateful_laws
from mpci_codegen.runtime.library import to_c
from mpci_codegen.runtime.stateful import _CState
from mpci_codegen.status import CODES

# the CasADi laws' stateful API (the constrained laws': tests/emit/test_qp.py, tests/sim/test_constrained_c.py)
STATEFUL_LAWS = [law for law in stateful_laws() if LAWS[law].kind == "casadi"]

#: The committed builds: the double one in the fast suite, the float one with the slow tests.
BUILDS = ["lib", pytest.param("lib_f32", marks=pytest.mark.slow)]
FLAGS = ("saturated", "outside")  # describe the last call; cleared by an error
SCRATCH = ("iw", "w")  # CasADi's work arrays, not state
SENTINEL = 7.25  # what tau holds before a call that must not write it

#: (law, argument) for every user input of every stateful law, from the registry.
INPUTS = [(law, a.name) for law in STATEFUL_LAWS for a in LAWS[law].user_inputs]
POSES = [(law, a.name) for law in STATEFUL_LAWS for a in LAWS[law].user_inputs if a.pose]
#: Every pointer of a step, in its C order: the struct, the inputs, the torque.
POINTERS = [(law, name) for law in STATEFUL_LAWS for name in ("c", *(a.name for a in LAWS[law].user_inputs), "tau")]
TASK_LAWS = [law for law in STATEFUL_LAWS if any(c.init for c in LAWS[law].carries)]


class Api:
    """One stateful controller's three functions, called with raw pointers."""

    def __init__(self, lib, law):
        self.lib, self.law = lib, law
        self.c = _CState(lib, law)
        self.names = [a.name for a in LAWS[law].user_inputs]
        self.n = lib.n
        self._set = getattr(lib._lib, f"{lib.prefix}_{law}_set_torque_limit")
        self._set.restype = ctypes.c_int
        self.fields = [name for name, _ in type(self.c.struct)._fields_]

    @property
    def struct(self):
        return self.c.struct

    def _arr(self, value):
        return to_c(np.asarray(value, dtype=float), self.c.dtype)

    def init(self, qd0=None, null_struct=False) -> int:
        args = [None if null_struct else ctypes.byref(self.struct)]
        keep = [None if qd0 is None else self._arr(qd0) for _ in self.c.init_args]
        args += [None if k is None else k.ctypes.data_as(self.c.ptr) for k in keep]
        return self.c._init(*args)

    def set_torque_limit(self, tau_max, null=None) -> int:
        arr = None if tau_max is None else self._arr(tau_max)
        return self._set(
            None if null == "c" else ctypes.byref(self.struct),
            None if arr is None else arr.ctypes.data_as(self.c.ptr),
        )

    def step(self, inputs: dict, null=None) -> tuple[int, np.ndarray]:
        """``_step`` on ``inputs`` (by name); ``null`` names the one pointer passed as NULL."""
        keep = [self._arr(inputs[name]) for name in self.names]
        tau = np.full(self.n, SENTINEL, dtype=self.c.dtype)
        status = self.c._step(
            None if null == "c" else ctypes.byref(self.struct),
            *[None if null == name else a.ctypes.data_as(self.c.ptr) for name, a in zip(self.names, keep, strict=True)],
            None if null == "tau" else tau.ctypes.data_as(self.c.ptr),
        )
        return status, tau.astype(float)

    def raw(self) -> bytes:
        return ctypes.string_at(ctypes.addressof(self.struct), ctypes.sizeof(self.struct))

    def field_bytes(self, name) -> bytes:
        desc = getattr(type(self.struct), name)
        return ctypes.string_at(ctypes.addressof(self.struct) + desc.offset, desc.size)

    def state(self) -> dict[str, bytes]:
        """Every field but the flags and the work arrays, as bytes (NaN compares equal to itself)."""
        return {f: self.field_bytes(f) for f in self.fields if f not in FLAGS + SCRATCH}

    def value(self, name) -> np.ndarray:
        v = getattr(self.struct, name)
        return np.array(v[:] if isinstance(v, ctypes.Array) else [v], dtype=float)


def _inputs(law, ref, seed=0) -> dict:
    """Valid inputs of ``law``'s step by name (the verify sampler's)."""
    values = sample(law, ref, np.random.default_rng(seed))
    return {a.name: np.array(v, dtype=float) for a, v in zip(LAWS[law].inputs, values, strict=True)}


def _user(api, inputs):
    return {name: inputs[name] for name in api.names}


def _prepared(lib, law, ref) -> tuple[Api, dict]:
    """A controller with a nontrivial state: two steps (the second saturating), so z ≠ 0 and flags set."""
    api = Api(lib, law)
    inputs = _user(api, _inputs(law, ref))
    assert api.init() == CODES["OK"]
    assert api.step(inputs)[0] >= 0
    assert api.set_torque_limit(np.full(api.n, 1e-3)) == CODES["OK"]
    assert api.step(inputs)[0] & CODES["WARN_SATURATED"]
    assert api.struct.saturated != 0
    if "z" in api.fields:
        assert np.any(api.value("z") != 0)
    if "has_qd_prev" in api.fields:
        assert api.struct.has_qd_prev == 1
    return api, inputs


def _assert_refused(api, before, status, tau, code):
    """An error other than NULL: the code, tau zero, the state as before, the flags cleared."""
    assert status == CODES[code]
    assert np.all(tau == 0.0)
    assert api.state() == before
    assert api.struct.saturated == 0 and api.struct.outside == 0


# ----------------------------------------------------------------------------- NULL


@pytest.mark.parametrize("build", BUILDS)
@pytest.mark.parametrize(("law", "pointer"), POINTERS, ids=[f"{law}-{p}" for law, p in POINTERS])
def test_step_with_a_null_pointer_writes_nothing(request, build, ref, law, pointer):
    api, inputs = _prepared(request.getfixturevalue(build), law, ref)
    before = api.raw()
    status, tau = api.step(inputs, null=pointer)
    assert status == CODES["ERR_NULL"]
    assert api.raw() == before  # not the flags, not the work arrays: nothing
    if pointer != "tau":
        assert np.all(tau == SENTINEL)


@pytest.mark.parametrize("build", BUILDS)
@pytest.mark.parametrize("law", STATEFUL_LAWS)
def test_init_and_set_torque_limit_with_a_null_pointer(request, build, ref, law):
    api, _ = _prepared(request.getfixturevalue(build), law, ref)
    before = api.raw()
    assert api.init(null_struct=True) == CODES["ERR_NULL"]
    if api.c.init_args:
        assert api.init(qd0=np.zeros(api.n), null_struct=True) == CODES["ERR_NULL"]
    assert api.set_torque_limit(np.full(api.n, 10.0), null="c") == CODES["ERR_NULL"]
    assert api.set_torque_limit(None) == CODES["ERR_NULL"]
    assert api.raw() == before


# ----------------------------------------------------------------------------- non-finite input


@pytest.mark.parametrize("build", BUILDS)
@pytest.mark.parametrize(("law", "name"), INPUTS, ids=[f"{law}-{name}" for law, name in INPUTS])
def test_nonfinite_input_is_refused(request, build, ref, law, name):
    """NaN, +Inf and −Inf in the first and in the last element of each input, from a fresh and a used state."""
    lib = request.getfixturevalue(build)
    for fresh in (True, False):
        api, inputs = _prepared(lib, law, ref)
        if fresh:
            assert api.init() == CODES["OK"]
        size = inputs[name].size
        for flat in (0, size - 1):
            index = np.unravel_index(flat, inputs[name].shape, order="F")  # C's element `flat`
            for bad in (np.nan, np.inf, -np.inf):
                x = {k: v.copy() for k, v in inputs.items()}
                x[name][index] = bad
                before = api.state()
                status, tau = api.step(x)
                _assert_refused(api, before, status, tau, "ERR_NONFINITE_INPUT")
        # the refusals changed nothing: the same step as before them still succeeds
        assert api.step(inputs)[0] >= 0


# ----------------------------------------------------------------------------- limits


@pytest.mark.parametrize("build", BUILDS)
@pytest.mark.parametrize("law", STATEFUL_LAWS)
def test_bad_torque_limit_is_refused_by_the_setter(request, build, ref, law):
    api, _ = _prepared(request.getfixturevalue(build), law, ref)
    before = api.raw()
    for joint in range(api.n):
        for bad in (0.0, -0.0, -1.0, -np.inf, np.nan):
            limits = np.full(api.n, 10.0)
            limits[joint] = bad
            assert api.set_torque_limit(limits) == CODES["ERR_BAD_LIMIT"]
            assert api.raw() == before  # no change, not even of the other joints
    limits = np.full(api.n, 10.0)
    limits[-1] = np.inf  # no limit on that joint
    assert api.set_torque_limit(limits) == CODES["OK"]
    assert np.array_equal(api.value("tau_max"), limits)


@pytest.mark.parametrize("build", BUILDS)
@pytest.mark.parametrize("law", STATEFUL_LAWS)
def test_bad_torque_limit_in_the_struct_is_refused_by_the_step(request, build, ref, law):
    """A limit written around the setter (firmware writing the struct): the step refuses it."""
    lib = request.getfixturevalue(build)
    for joint in (0, lib.n - 1):
        for bad in (0.0, -2.0, np.nan):
            api, inputs = _prepared(lib, law, ref)
            api.struct.tau_max[joint] = bad
            before = api.state()
            status, tau = api.step(inputs)
            _assert_refused(api, before, status, tau, "ERR_BAD_LIMIT")


# ----------------------------------------------------------------------------- poses


def _bend(T, pose, how):
    T = T.copy()
    block = T[:, 4 * pose : 4 * pose + 4]
    if how == "scaled":
        block[:3, :3] *= 1.001
    elif how == "reflected":
        block[:3, 0] *= -1.0
    else:  # bottom row
        block[3, 1] = 1e-3
    return T


@pytest.mark.parametrize("build", BUILDS)
@pytest.mark.parametrize(("law", "name"), POSES, ids=[f"{law}-{name}" for law, name in POSES])
def test_non_rigid_pose_is_refused(request, build, ref, law, name):
    """Each pose of each pose input, scaled, reflected, or with a wrong bottom row."""
    api, inputs = _prepared(request.getfixturevalue(build), law, ref)
    for pose in range(inputs[name].shape[1] // 4):
        for how in ("scaled", "reflected", "bottom"):
            x = dict(inputs)
            x[name] = _bend(inputs[name], pose, how)
            before = api.state()
            status, tau = api.step(x)
            _assert_refused(api, before, status, tau, "ERR_BAD_POSE")
    assert api.step(inputs)[0] >= 0


# ----------------------------------------------------------------------------- non-finite output


@pytest.mark.parametrize("build", BUILDS)
@pytest.mark.parametrize("law", STATEFUL_LAWS)
def test_overflowing_law_is_refused(request, build, ref, law):
    """A finite dq whose square overflows the build's type: the law's torque is Inf or NaN."""
    api, inputs = _prepared(request.getfixturevalue(build), law, ref)
    huge = float(np.sqrt(np.finfo(api.c.dtype).max)) * 10.0
    x = dict(inputs)
    x["dq"] = np.full(api.n, huge)
    assert np.all(np.isfinite(api._arr(x["dq"])))  # the input itself is finite in the build's type
    before = api.state()
    status, tau = api.step(x)
    _assert_refused(api, before, status, tau, "ERR_NONFINITE_OUTPUT")


# ----------------------------------------------------------------------------- warnings


def _warning_inputs(law, ref, ur5, outside, unreachable, seed):
    inputs = _inputs(law, ref, seed)
    q = inputs["q"]
    if outside:
        q[2] = ur5.upper[2] + 0.1  # the elbow past its limit; the poses stay rigid and reachable
    if unreachable:
        far = inputs["T_preview"][:, -4:].copy()
        far[0, 3] += 3.0  # 3 m away
        inputs["T_preview"][:, -4:] = far
    return inputs


def _combinations(law):
    warns = {status for _, status in LAWS[law].warns}
    return [
        (sat, out, unr)
        for sat in (False, True)
        for out in (False, True)
        for unr in ((False, True) if "WARN_UNREACHABLE" in warns else (False,))
    ]


@pytest.mark.parametrize("build", BUILDS)
@pytest.mark.parametrize("law", STATEFUL_LAWS)
def test_warning_bits(request, build, ref, ur5, law):
    """Every combination of saturation, joint limit and (task_ik) unreachable pose: the status is the
    sum of the bits, the flags name the joints, and tau is the raw law's clamped to the limits."""
    lib = request.getfixturevalue(build)
    api = Api(lib, law)
    seen = set()
    for seed, (sat, out, unr) in enumerate(_combinations(law)):
        inputs = _warning_inputs(law, ref, ur5, out, unr, seed)
        assert api.init() == CODES["OK"]
        tau_max = np.full(api.n, 1e-3 if sat else np.inf)
        assert api.set_torque_limit(tau_max) == CODES["OK"]
        status, tau = api.step(_user(api, inputs))
        want = {name: inputs[name] for name in LAWS[law].names_in}
        for carry in LAWS[law].carries:  # a fresh struct: z = 0, θd starts at the measured q
            want[carry.name] = inputs["q"] if carry.init else np.zeros(api.n)
        raw = getattr(lib, law)(*[want[name] for name in LAWS[law].names_in])
        raw = raw if isinstance(raw, tuple) else (raw,)
        raw_tau, limit = raw[0], tau_max.astype(api.c.dtype).astype(float)  # the limit in the build's type
        saturated = [j for j in range(api.n) if abs(raw_tau[j]) > limit[j]]
        outside = [j for j in range(api.n) if not ur5.lower[j] <= inputs["q"][j] <= ur5.upper[j]]
        outs = LAWS[law].names_out
        missed = float(raw[outs.index("unreachable")][0]) if "unreachable" in outs else 0.0
        assert (bool(saturated), bool(outside), missed > 0) == (sat, out, unr)
        expected = (
            (CODES["WARN_UNREACHABLE"] if missed > 0 else 0)
            | (CODES["WARN_SATURATED"] if saturated else 0)
            | (CODES["WARN_JOINT_LIMIT"] if outside else 0)
        )
        assert status == expected
        assert api.c.bits("saturated") == saturated and api.c.bits("outside") == outside
        assert np.array_equal(tau, np.clip(raw_tau, -limit, limit))
        if "unreachable" in api.fields:
            assert api.struct.unreachable == int(missed)
        seen.add(status)
    assert len(seen) == len(_combinations(law))  # each combination gave its own status


# ----------------------------------------------------------------------------- init


def _fill(api, how):
    size = ctypes.sizeof(api.struct)
    if how == "0xFF":
        ctypes.memset(ctypes.addressof(api.struct), 0xFF, size)
    elif how == "random":
        garbage = np.random.default_rng(123).integers(0, 256, size, dtype=np.uint8).tobytes()
        ctypes.memmove(ctypes.addressof(api.struct), garbage, size)


def _after_first_step(api):
    return {f: api.field_bytes(f) for f in api.fields if f not in SCRATCH}


@pytest.mark.parametrize("build", BUILDS)
@pytest.mark.parametrize("law", STATEFUL_LAWS)
@pytest.mark.parametrize("garbage", ["0xFF", "random"])
def test_init_over_garbage_is_the_documented_initial_state(request, build, ref, ur5, cfg, law, garbage):
    lib = request.getfixturevalue(build)
    inputs = _user(Api(lib, law), _inputs(law, ref, 5))
    for qd0 in [None] + ([inputs["q"] + 0.01] if law in TASK_LAWS else []):
        clean = Api(lib, law)  # ctypes zero-fills a new struct
        assert clean.init(qd0) == CODES["OK"]
        dirty = Api(lib, law)
        _fill(dirty, garbage)
        assert dirty.init(qd0) == CODES["OK"]
        if "z" in dirty.fields:
            assert np.array_equal(dirty.value("z"), np.zeros(lib.n))
        if "has_qd_prev" in dirty.fields:
            assert dirty.struct.has_qd_prev == (0 if qd0 is None else 1)
            if qd0 is not None:
                assert np.array_equal(dirty.value("qd_prev"), qd0.astype(dirty.c.dtype))
        if "unreachable" in dirty.fields:
            assert dirty.struct.unreachable == 0
        assert dirty.struct.saturated == 0 and dirty.struct.outside == 0
        assert np.array_equal(dirty.value("tau_max"), ur5.effort_limit)  # [safety] torque_limit = "urdf"
        assert dirty.struct.anti_windup == int(cfg.safety.anti_windup)
        a, b = clean.step(inputs), dirty.step(inputs)
        assert a[0] == b[0] and np.array_equal(a[1], b[1])
        assert _after_first_step(dirty) == _after_first_step(clean)


@pytest.mark.parametrize("law", ["task_nik", "task_ik"])
def test_init_refuses_a_non_finite_start_and_changes_nothing(lib, law):
    c = _CState(lib, law)
    qd0 = np.zeros(lib.n)
    assert c.init(qd0) == CODES["OK"]
    before = bytes(c.struct)
    bad = qd0.copy()
    bad[2] = np.nan  # straight to C: the Python binding refuses it before
    status = c._init(ctypes.byref(c.struct), bad.ctypes.data_as(ctypes.POINTER(ctypes.c_double)))
    assert status == CODES["ERR_NONFINITE_INPUT"]
    assert bytes(c.struct) == before


def test_constrained_init_refuses_a_non_finite_start_and_changes_nothing(lib):
    from mpci_codegen.runtime.constrained import ConstrainedController

    ctrl = ConstrainedController(lib, "task_nik_qp")
    before = bytes(ctrl.struct)
    bad = np.zeros(lib.n)
    bad[0] = np.inf
    fn = lib._lib.mpci_ur5_task_nik_qp_init
    assert (
        fn(ctypes.byref(ctrl.struct), bad.ctypes.data_as(ctypes.POINTER(ctypes.c_double)))
        == CODES["ERR_NONFINITE_INPUT"]
    )
    assert bytes(ctrl.struct) == before
