"""Numba compilation for perception's per-frame arithmetic, and the small kernels shared by it.

Per frame, perception runs a few hundred scalar operations on 4-point quads and 6×6 matrices.  As
numpy calls each costs 2-3 µs of dispatch on this machine, which added up to more than a quarter of
marker detection itself; compiled, the same arithmetic costs a few microseconds.  Kernels take and
return plain arrays and scalars, hold no state and read no clock.  Why numba: docs/dependencies.md.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, TypeVar, cast

import numba
import numpy as np
from numpy.typing import NDArray

from lander import frames

_F = TypeVar("_F", bound=Callable[..., Any])


def compiled(fn: _F) -> _F:
    """``fn`` compiled without the GIL and cached on disk (all of perception's kernels: about
    12 s once per machine, then about 0.2 s to load)."""
    return cast(_F, numba.njit(cache=True, nogil=True)(fn))


def _rodrigues(rvec: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rotation matrix of a rotation vector (as ``cv2.Rodrigues``)."""
    theta = math.sqrt(rvec[0] ** 2 + rvec[1] ** 2 + rvec[2] ** 2)
    rot = np.eye(3)
    if theta < 1e-12:
        return rot
    kx, ky, kz = rvec[0] / theta, rvec[1] / theta, rvec[2] / theta
    c, s = math.cos(theta), math.sin(theta)
    v = 1.0 - c
    rot[0, 0] = c + kx * kx * v
    rot[0, 1] = kx * ky * v - kz * s
    rot[0, 2] = kx * kz * v + ky * s
    rot[1, 0] = ky * kx * v + kz * s
    rot[1, 1] = c + ky * ky * v
    rot[1, 2] = ky * kz * v - kx * s
    rot[2, 0] = kz * kx * v - ky * s
    rot[2, 1] = kz * ky * v + kx * s
    rot[2, 2] = c + kz * kz * v
    return rot


rodrigues = compiled(_rodrigues)
rot_from_rpy = compiled(frames.rot_from_rpy)  # the frames module's own formula, compiled


def _inverse_spd(a: NDArray[np.float64]) -> tuple[bool, NDArray[np.float64]]:
    """Inverse of a symmetric positive-definite matrix by Cholesky; (False, …) if it is not one."""
    n = a.shape[0]
    low = np.zeros((n, n))
    for j in range(n):
        s = a[j, j]
        for k in range(j):
            s -= low[j, k] * low[j, k]
        if not s > 1e-300:
            return False, np.zeros((n, n))
        low[j, j] = math.sqrt(s)
        for i in range(j + 1, n):
            s = a[i, j]
            for k in range(j):
                s -= low[i, k] * low[j, k]
            low[i, j] = s / low[j, j]
    inv_low = np.zeros((n, n))  # L⁻¹ by forward substitution, then A⁻¹ = L⁻ᵀ L⁻¹
    for j in range(n):
        inv_low[j, j] = 1.0 / low[j, j]
        for i in range(j + 1, n):
            s = 0.0
            for k in range(j, i):
                s -= low[i, k] * inv_low[k, j]
            inv_low[i, j] = s / low[i, i]
    # matmul is compiled below; numba resolves it at this kernel's first call
    return True, matmul(np.ascontiguousarray(inv_low.T), inv_low)


inverse_spd = compiled(_inverse_spd)


def _matmul(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """a @ b by loops: numba's ``@`` needs SciPy's BLAS, and these matrices are tiny."""
    n, m = a.shape
    p = b.shape[1]
    out = np.zeros((n, p))
    for i in range(n):
        for k in range(m):
            aik = a[i, k]
            for j in range(p):
                out[i, j] += aik * b[k, j]
    return out


matmul = compiled(_matmul)


def _matvec(a: NDArray[np.float64], v: NDArray[np.float64]) -> NDArray[np.float64]:
    """a @ v by loops (see :func:`matmul`)."""
    n, m = a.shape
    out = np.zeros(n)
    for i in range(n):
        s = 0.0
        for k in range(m):
            s += a[i, k] * v[k]
        out[i] = s
    return out


matvec = compiled(_matvec)
