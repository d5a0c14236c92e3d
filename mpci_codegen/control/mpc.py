"""Offline MPC matrices of the paper's Section III-A, in NumPy.

With constant acceleration over each step and the last acceleration held beyond the
control horizon (assumptions 2 and 3), the prediction (10)/(18) over ``p`` steps is

    Θ(k+1|k) = I_a θ(k) + I_b θ̇(k) + A W(k),

with ``n``-blocks ``I_a = 1_p ⊗ I``, ``I_b = [1, 2, …, p]ᵀ Δt ⊗ I`` and
``A = A_s Δt² ⊗ I``, where for prediction step ``i = 1…p`` and control step
``j = 0…m-1``

    A_s[i, j] = (2(i-j) - 1) / 2        for j < m-1 and j < i,
    A_s[i, m-1] = (i - m + 1)² / 2       for i ≥ m (the held acceleration),

and zero elsewhere. For ``p = m`` this is exactly the printed (15) times ``Δt²``; for
``p > m`` the printed (15) continues the Toeplitz pattern ``(2(i-m)+1)/2`` in the last
column, which ignores the held acceleration of assumption 3 (see :func:`a_matrix_printed`).

The gain of eq (34) is ``K_mpc = I_e H⁻¹ AᵀΓθᵀΓθ`` with
``H = AᵀΓθᵀΓθA + ΓwᵀΓw`` (26). Every matrix is a Kronecker product with ``I_n``, so
``K_mpc = k ⊗ I_n`` with a row ``k`` of ``p`` scalars: :func:`k_mpc_row` computes that
row in exact rational arithmetic (bit-identical on every machine, for deterministic C),
:func:`k_mpc` the full ``n × np`` matrix in NumPy.

Units: Δt in s; ``A`` in s², ``I_b`` in s, ``K_mpc`` in 1/s².
"""

from __future__ import annotations

from fractions import Fraction
from typing import Sequence

import numpy as np

from ..errors import ConfigError

__all__ = [
    "a_scalar",
    "a_matrix_printed",
    "prediction_matrices",
    "weight_matrices",
    "hessian",
    "k_mpc",
    "k_mpc_row",
    "check_hessian",
    "integral_coefficients",
]


def _check(p: int, m: int) -> None:
    if not (isinstance(p, int) and isinstance(m, int)) or m < 1 or p < m:
        raise ValueError(f"need integers p >= m >= 1, got p={p!r}, m={m!r}")


def a_scalar(p: int, m: int) -> np.ndarray:
    """The ``p × m`` scalar pattern ``A_s`` of ``A`` (without ``Δt²``), held acceleration."""
    _check(p, m)
    a = np.zeros((p, m))
    for i in range(1, p + 1):
        for j in range(m - 1):
            if j < i:
                a[i - 1, j] = (2 * (i - j) - 1) / 2
        if i >= m:
            a[i - 1, m - 1] = (i - m + 1) ** 2 / 2
    return a


def a_matrix_printed(p: int, m: int) -> np.ndarray:
    """The ``p × m`` pattern exactly as eq (15) prints it (Toeplitz, no held acceleration)."""
    _check(p, m)
    a = np.zeros((p, m))
    for i in range(1, p + 1):
        for j in range(m):
            if j < i:
                a[i - 1, j] = (2 * (i - j) - 1) / 2
    return a


def prediction_matrices(n: int, p: int, m: int, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``I_a`` (np × n), ``I_b`` (np × n) [s] and ``A`` (np × nm) [s²] of eqs (13)-(15)."""
    eye = np.eye(n)
    i_a = np.kron(np.ones((p, 1)), eye)
    i_b = np.kron(np.arange(1, p + 1, dtype=float).reshape(p, 1) * dt, eye)
    a = np.kron(a_scalar(p, m) * dt**2, eye)
    return i_a, i_b, a


def weight_matrices(n: int, gamma_theta: Sequence[float], gamma_w: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
    """``Γθ = diag(γθ) ⊗ I_n`` (np × np) and ``Γw = diag(γw) ⊗ I_n`` (nm × nm), eqs (22)-(23)."""
    eye = np.eye(n)
    return np.kron(np.diag(np.asarray(gamma_theta, float)), eye), np.kron(np.diag(np.asarray(gamma_w, float)), eye)


def hessian(a: np.ndarray, g_theta: np.ndarray, g_w: np.ndarray) -> np.ndarray:
    """``H = AᵀΓθᵀΓθA + ΓwᵀΓw`` of eq (26)."""
    return a.T @ g_theta.T @ g_theta @ a + g_w.T @ g_w


def k_mpc(n: int, p: int, m: int, dt: float, gamma_theta: Sequence[float], gamma_w: Sequence[float]) -> np.ndarray:
    """The ``n × np`` gain ``K_mpc`` of eq (34) [1/s²], formed and solved in full in NumPy."""
    _, _, a = prediction_matrices(n, p, m, dt)
    g_theta, g_w = weight_matrices(n, gamma_theta, gamma_w)
    h = hessian(a, g_theta, g_w)
    full = np.linalg.solve(h, a.T @ g_theta.T @ g_theta)  # H⁻¹ AᵀΓθᵀΓθ, nm × np
    return full[:n, :]  # I_e picks the first block row


def _solve_exact(h: list[list[Fraction]], b: list[list[Fraction]]) -> list[list[Fraction]]:
    """Gauss-Jordan elimination in exact rationals; ``h`` must be nonsingular."""
    size = len(h)
    aug = [h[r][:] + b[r][:] for r in range(size)]
    for col in range(size):
        piv = next((r for r in range(col, size) if aug[r][col] != 0), None)
        if piv is None:
            raise ZeroDivisionError("singular H")
        aug[col], aug[piv] = aug[piv], aug[col]
        pv = aug[col][col]
        aug[col] = [x / pv for x in aug[col]]
        for r in range(size):
            if r != col and aug[r][col] != 0:
                f = aug[r][col]
                aug[r] = [x - f * y for x, y in zip(aug[r], aug[col], strict=True)]
    return [row[size:] for row in aug]


def check_hessian(p: int, m: int, dt: float, gamma_theta: Sequence[float], gamma_w: Sequence[float]) -> None:
    """Refuse a singular or nearly singular ``H`` (26) of the configuration's weights: its scalar m × m pattern decides.

    Raises:
        ConfigError: ``controller.gamma_theta, controller.gamma_w``, with the eigenvalues and the remedy.

    """
    a = a_scalar(p, m) * dt**2
    h = a.T @ np.diag(np.square(gamma_theta)) @ a + np.diag(np.square(gamma_w))
    eig = np.linalg.eigvalsh(h)
    if eig[0] <= 1e-12 * eig[-1]:
        raise ConfigError(
            "controller.gamma_theta, controller.gamma_w",
            f"H = AᵀΓθᵀΓθA + ΓwᵀΓw (eq 26) is singular (eigenvalues {eig[0]:.3g} to {eig[-1]:.3g}): "
            "give every gamma_w a positive weight, or gamma_theta positive weights on the last steps",
        )


def k_mpc_row(p: int, m: int, dt: float, gamma_theta: Sequence[float], gamma_w: Sequence[float]) -> np.ndarray:
    """The scalar row ``k`` (length p) with ``K_mpc = k ⊗ I_n`` [1/s²].

    Computed exactly from the binary values of the inputs and rounded once, so the
    constants in the generated C do not depend on the machine's linear algebra.

    Raises:
        ConfigError: ``H`` is singular (:func:`check_hessian`).

    """
    _check(p, m)
    check_hessian(p, m, dt, gamma_theta, gamma_w)
    a_s = a_scalar(p, m)
    d2 = Fraction(dt) ** 2
    a = [[Fraction(a_s[i, j]) * d2 for j in range(m)] for i in range(p)]
    gt2 = [Fraction(float(g)) ** 2 for g in gamma_theta]
    gw2 = [Fraction(float(g)) ** 2 for g in gamma_w]
    at_q = [[a[i][j] * gt2[i] for i in range(p)] for j in range(m)]  # AᵀΓθᵀΓθ, m × p
    h = [[sum(at_q[r][i] * a[i][c] for i in range(p)) + (gw2[r] if r == c else 0) for c in range(m)] for r in range(m)]
    sol = _solve_exact(h, at_q)
    return np.array([float(x) for x in sol[0]])


def integral_coefficients(p: int) -> np.ndarray:
    """``c = [3, 5, …, 2p+1]`` of eq (55): ``S_θe = (c ⊗ I_n) z``."""
    return 2.0 * np.arange(1, p + 1) + 1.0
