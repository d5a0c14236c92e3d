"""3-vector and 3×3 algebra on lists of scalars (floats or CasADi SX).

Written out entry by entry so that CasADi's SX simplification (``x*0 = 0``,
``x*1 = x``) removes every operation on a structural zero of the model's constants.
Vectors are lists of 3 scalars; matrices are lists of 3 rows.
"""

from __future__ import annotations

__all__ = ["mul", "mul_t", "matmul", "matmul_t", "cross", "add", "sub", "scale", "dot", "transpose", "IDENTITY"]

IDENTITY = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]


def mul(R, v):
    """Product R v."""
    return [R[r][0] * v[0] + R[r][1] * v[1] + R[r][2] * v[2] for r in range(3)]


def mul_t(R, v):
    """Product Rᵀ v."""
    return [R[0][c] * v[0] + R[1][c] * v[1] + R[2][c] * v[2] for c in range(3)]


def matmul(A, B):
    """Product A B."""
    return [[A[r][0] * B[0][c] + A[r][1] * B[1][c] + A[r][2] * B[2][c] for c in range(3)] for r in range(3)]


def matmul_t(A, B):
    """Product Aᵀ B."""
    return [[A[0][r] * B[0][c] + A[1][r] * B[1][c] + A[2][r] * B[2][c] for c in range(3)] for r in range(3)]


def transpose(A):
    """Transpose Aᵀ."""
    return [[A[c][r] for c in range(3)] for r in range(3)]


def cross(a, b):
    """Cross product a × b."""
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def add(a, b):
    """Sum a + b."""
    return [a[k] + b[k] for k in range(3)]


def sub(a, b):
    """Difference a − b."""
    return [a[k] - b[k] for k in range(3)]


def scale(s, a):
    """Scaled vector s a."""
    return [s * a[k] for k in range(3)]


def dot(a, b):
    """Dot product a · b."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
