"""Offline MPC matrices: the prediction of (10)-(15) and the gain of (34)."""

import numpy as np
import pytest

from mpci_codegen.control.mpc import (
    a_matrix_printed,
    a_scalar,
    integral_coefficients,
    k_mpc,
    k_mpc_row,
    prediction_matrices,
)

DT = 0.025


def simulate(theta, dtheta, accels, p, dt):
    """Constant acceleration over each step, the last one held (assumptions 2, 3)."""
    out = []
    for i in range(p):
        a = accels[min(i, len(accels) - 1)]
        theta = theta + dtheta * dt + 0.5 * a * dt**2
        dtheta = dtheta + a * dt
        out.append(theta)
    return np.concatenate(out)


@pytest.mark.parametrize("p, m", [(1, 1), (5, 5), (6, 2), (10, 3), (4, 1)])
def test_prediction_equals_stepwise_simulation(p, m):
    n = 3
    rng = np.random.default_rng(p * 10 + m)
    theta, dtheta = rng.normal(size=n), rng.normal(size=n)
    accels = [rng.normal(size=n) for _ in range(m)]
    i_a, i_b, a = prediction_matrices(n, p, m, DT)
    predicted = i_a @ theta + i_b @ dtheta + a @ np.concatenate(accels)
    assert np.allclose(predicted, simulate(theta, dtheta, accels, p, DT), atol=1e-14)


def test_a_for_p_equal_m_is_printed_15_times_dt2():
    for p in (1, 2, 5, 9):
        _, _, a = prediction_matrices(2, p, p, DT)
        assert np.array_equal(a, np.kron(a_matrix_printed(p, p) * DT**2, np.eye(2)))


def test_held_acceleration_last_column():
    a = a_scalar(7, 3)
    assert list(a[:, 2]) == [0, 0, 0.5, 2.0, 4.5, 8.0, 12.5]  # (i - m + 1)² / 2
    assert list(a_matrix_printed(7, 3)[:, 2]) == [0, 0, 0.5, 1.5, 2.5, 3.5, 4.5]  # (15)'s Toeplitz continuation


@pytest.mark.parametrize("p, m", [(1, 1), (5, 5), (8, 3), (20, 20), (12, 1)])
def test_k_mpc_a_is_identity_without_control_weight(p, m):
    """Eq (51): with Γw = 0, K_mpc A = I_e = [I 0 … 0]."""
    n = 6
    g_theta = np.linspace(150, 30, p)
    kmat = k_mpc(n, p, m, DT, g_theta, np.zeros(m))
    _, _, a = prediction_matrices(n, p, m, DT)
    i_e = np.hstack([np.eye(n), np.zeros((n, n * (m - 1)))])
    assert np.allclose(kmat @ a, i_e, atol=1e-9)
    assert not np.allclose(k_mpc(n, p, m, DT, g_theta, np.full(m, 0.5)) @ a, i_e, atol=1e-3)


def test_k_mpc_is_kronecker_of_the_exact_row():
    g_theta, g_w = [150, 120, 90, 60, 30], [0.5, 0.4, 0.3, 0.2, 0.1]
    row = k_mpc_row(5, 5, DT, g_theta, g_w)
    full = k_mpc(6, 5, 5, DT, g_theta, g_w)
    assert np.allclose(full, np.kron(row, np.eye(6)), rtol=0, atol=1e-10 * np.abs(row).max())
    for p, m in [(8, 3), (3, 1)]:
        gt, gw = np.linspace(1, 5, p), np.linspace(0.1, 0.3, m)
        assert np.allclose(k_mpc(2, p, m, DT, gt, gw), np.kron(k_mpc_row(p, m, DT, gt, gw), np.eye(2)), atol=1e-8)


def test_k_mpc_is_first_block_of_the_unconstrained_optimum():
    """w* = K_mpc E minimises (21): the gradient 2HW − F of (30) vanishes at W* = H⁻¹F/2."""
    n, p, m = 2, 6, 3
    rng = np.random.default_rng(0)
    gt, gw = rng.uniform(1, 100, p), rng.uniform(0.1, 1, m)
    _, _, a = prediction_matrices(n, p, m, DT)
    q_t = np.kron(np.diag(gt**2), np.eye(n))
    e = rng.normal(size=n * p)
    r_w = np.kron(np.diag(gw**2), np.eye(n))

    def cost(w):  # (21) with Θ − Θd = A W − E
        return (a @ w - e) @ q_t @ (a @ w - e) + w @ r_w @ w

    h = a.T @ q_t @ a + r_w
    w_star = np.linalg.solve(h, a.T @ q_t @ e)
    assert np.allclose(w_star[:n], k_mpc(n, p, m, DT, gt, gw) @ e)
    for _ in range(20):  # any perturbation costs more
        assert cost(w_star + 1e-3 * rng.normal(size=n * m)) > cost(w_star)


def test_integral_coefficients():
    assert list(integral_coefficients(5)) == [3, 5, 7, 9, 11]
