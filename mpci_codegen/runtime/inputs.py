"""Checks of run-time inputs, shared by the C runtime and the NumPy reference."""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..laws import units

__all__ = ["as_input"]


def as_input(name: str, value, shape: tuple[int, ...]) -> np.ndarray:
    """``value`` as a C-contiguous float64 array of exactly ``shape``, all finite.

    A length-``n`` vector must have shape ``(n,)``; an ``n × p`` matrix ``(n, p)``.

    Raises:
        InputError: wrong shape, not numeric, or NaN/Inf (naming the argument).

    """
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{name} must be an array of numbers of shape {shape}, got {type(value).__name__}") from exc
    if arr.shape != tuple(shape):
        raise InputError(f"{name} must have shape {tuple(shape)}, got {arr.shape}")
    bad = ~np.isfinite(arr)
    if bad.any():
        idx = tuple(int(i) for i in np.argwhere(bad)[0])
        where = idx[0] if len(idx) == 1 else idx
        unit = units().get(name)
        unit_s = f" [{unit}]" if unit else ""
        raise InputError(f"{name}{unit_s} contains {arr[idx]} at index {where}: every entry must be finite")
    return np.ascontiguousarray(arr)
