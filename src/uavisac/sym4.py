"""Symmetric 4 × 4 matrices as named tuples of their upper triangle (kernels).

The plane geometry's state s = [x, y, v_x, v_y] has 4 × 4 covariance and information
matrices. Inside compiled loops they are carried as :class:`Sym4`, the ten upper-triangle
entries in row order, so that no array is allocated per slot; every operation here is a
``jitable`` kernel (floats in, named tuples out) used alike by the filter, the bounds and the
design.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from uavisac._jit import jitable


class Sym4(NamedTuple):
    """Upper triangle of a symmetric 4 × 4 matrix (indices in state order x, y, v_x, v_y)."""

    m00: float
    m01: float
    m02: float
    m03: float
    m11: float
    m12: float
    m13: float
    m22: float
    m23: float
    m33: float


class Lower4(NamedTuple):
    """Lower triangle of a 4 × 4 matrix (row order), e.g. a Cholesky factor."""

    l00: float
    l10: float
    l11: float
    l20: float
    l21: float
    l22: float
    l30: float
    l31: float
    l32: float
    l33: float


@jitable(inline="always")
def sym4_add(a, b):
    """a + b."""
    return Sym4(a.m00 + b.m00, a.m01 + b.m01, a.m02 + b.m02, a.m03 + b.m03, a.m11 + b.m11,
                a.m12 + b.m12, a.m13 + b.m13, a.m22 + b.m22, a.m23 + b.m23, a.m33 + b.m33)


@jitable(inline="always")
def sym4_diag(d0, d1, d2, d3):
    """diag(d0, d1, d2, d3)."""
    return Sym4(d0, 0.0, 0.0, 0.0, d1, 0.0, 0.0, d2, 0.0, d3)


@jitable
def sym4_cholesky(a):
    """Cholesky factor L (a = L Lᵀ) of a symmetric positive definite matrix.

    NaN entries appear when ``a`` is not positive definite (square root of a negative).
    """
    l00 = np.sqrt(a.m00)
    l10 = a.m01 / l00
    l20 = a.m02 / l00
    l30 = a.m03 / l00
    l11 = np.sqrt(a.m11 - l10 * l10)
    l21 = (a.m12 - l20 * l10) / l11
    l31 = (a.m13 - l30 * l10) / l11
    l22 = np.sqrt(a.m22 - l20 * l20 - l21 * l21)
    l32 = (a.m23 - l30 * l20 - l31 * l21) / l22
    l33 = np.sqrt(a.m33 - l30 * l30 - l31 * l31 - l32 * l32)
    return Lower4(l00, l10, l11, l20, l21, l22, l30, l31, l32, l33)


@jitable
def lower4_inverse(c):
    """Inverse of a lower-triangular 4 × 4 matrix (forward substitution)."""
    i00 = 1.0 / c.l00
    i11 = 1.0 / c.l11
    i22 = 1.0 / c.l22
    i33 = 1.0 / c.l33
    i10 = -c.l10 * i00 * i11
    i21 = -c.l21 * i11 * i22
    i20 = -(c.l20 * i00 + c.l21 * i10) * i22
    i32 = -c.l32 * i22 * i33
    i31 = -(c.l31 * i11 + c.l32 * i21) * i33
    i30 = -(c.l30 * i00 + c.l31 * i10 + c.l32 * i20) * i33
    return Lower4(i00, i10, i11, i20, i21, i22, i30, i31, i32, i33)


@jitable
def sym4_inverse_factor(a):
    """L⁻¹ for the Cholesky factor L of a symmetric positive definite ``a`` (a = L Lᵀ).

    The same numbers as ``lower4_inverse(sym4_cholesky(a))`` up to rounding, fused: the
    reciprocal square roots of the pivots serve both the factorisation and the inverse, so
    it takes 4 square roots and 4 divisions instead of 4 and 10. NaN entries appear when
    ``a`` is not positive definite.
    """
    r0 = 1.0 / np.sqrt(a.m00)
    l10 = a.m01 * r0
    l20 = a.m02 * r0
    l30 = a.m03 * r0
    r1 = 1.0 / np.sqrt(a.m11 - l10 * l10)
    l21 = (a.m12 - l20 * l10) * r1
    l31 = (a.m13 - l30 * l10) * r1
    r2 = 1.0 / np.sqrt(a.m22 - l20 * l20 - l21 * l21)
    l32 = (a.m23 - l30 * l20 - l31 * l21) * r2
    r3 = 1.0 / np.sqrt(a.m33 - l30 * l30 - l31 * l31 - l32 * l32)
    i10 = -l10 * r0 * r1
    i21 = -l21 * r1 * r2
    i20 = -(l20 * r0 + l21 * i10) * r2
    i32 = -l32 * r2 * r3
    i31 = -(l31 * r1 + l32 * i21) * r3
    i30 = -(l30 * r0 + l31 * i10 + l32 * i20) * r3
    return Lower4(r0, i10, r1, i20, i21, r2, i30, i31, i32, r3)


@jitable
def lower4_gram(w):
    """wᵀ w for a lower-triangular w (a :class:`Sym4`; with w = L⁻¹ it is (L Lᵀ)⁻¹)."""
    return Sym4(
        w.l00 * w.l00 + w.l10 * w.l10 + w.l20 * w.l20 + w.l30 * w.l30,
        w.l11 * w.l10 + w.l21 * w.l20 + w.l31 * w.l30,
        w.l22 * w.l20 + w.l32 * w.l30,
        w.l33 * w.l30,
        w.l11 * w.l11 + w.l21 * w.l21 + w.l31 * w.l31,
        w.l22 * w.l21 + w.l32 * w.l31,
        w.l33 * w.l31,
        w.l22 * w.l22 + w.l32 * w.l32,
        w.l33 * w.l32,
        w.l33 * w.l33,
    )


@jitable
def lower4_gram_matvec(w, v0, v1, v2, v3):
    """wᵀ (w v) for a lower-triangular w: with w = L⁻¹ the solution of (L Lᵀ) x = v,
    without forming the inverse."""
    u0 = w.l00 * v0
    u1 = w.l10 * v0 + w.l11 * v1
    u2 = w.l20 * v0 + w.l21 * v1 + w.l22 * v2
    u3 = w.l30 * v0 + w.l31 * v1 + w.l32 * v2 + w.l33 * v3
    return (w.l00 * u0 + w.l10 * u1 + w.l20 * u2 + w.l30 * u3,
            w.l11 * u1 + w.l21 * u2 + w.l31 * u3,
            w.l22 * u2 + w.l32 * u3,
            w.l33 * u3)


@jitable
def sym4_inverse(a):
    """Inverse of a symmetric positive definite matrix via its Cholesky factor.

    a⁻¹ = L⁻ᵀ L⁻¹ with L⁻¹ from :func:`sym4_inverse_factor`; symmetric by construction and
    positive definite whenever the factorisation succeeds.
    """
    return lower4_gram(sym4_inverse_factor(a))


@jitable
def sym4_inverse_diag(a):
    """Diagonal of a⁻¹ (a symmetric positive definite) without forming the whole inverse."""
    w = sym4_inverse_factor(a)
    return (w.l00 * w.l00 + w.l10 * w.l10 + w.l20 * w.l20 + w.l30 * w.l30,
            w.l11 * w.l11 + w.l21 * w.l21 + w.l31 * w.l31,
            w.l22 * w.l22 + w.l32 * w.l32,
            w.l33 * w.l33)


@jitable
def sym4_matvec(a, v0, v1, v2, v3):
    """a · v for v = (v0, v1, v2, v3)."""
    return (a.m00 * v0 + a.m01 * v1 + a.m02 * v2 + a.m03 * v3,
            a.m01 * v0 + a.m11 * v1 + a.m12 * v2 + a.m13 * v3,
            a.m02 * v0 + a.m12 * v1 + a.m22 * v2 + a.m23 * v3,
            a.m03 * v0 + a.m13 * v1 + a.m23 * v2 + a.m33 * v3)


@jitable
def sym4_quadform(a, v0, v1, v2, v3):
    """vᵀ a v."""
    w0, w1, w2, w3 = sym4_matvec(a, v0, v1, v2, v3)
    return v0 * w0 + v1 * w1 + v2 * w2 + v3 * w3


def sym4_to_array(a) -> np.ndarray:
    """The full 4 × 4 array of a :class:`Sym4` (Python convenience)."""
    m = np.array([[a.m00, a.m01, a.m02, a.m03], [a.m01, a.m11, a.m12, a.m13],
                  [a.m02, a.m12, a.m22, a.m23], [a.m03, a.m13, a.m23, a.m33]], dtype=float)
    return m


def sym4_from_array(m) -> Sym4:
    """A :class:`Sym4` from the upper triangle of a 4 × 4 array (Python convenience)."""
    m = np.asarray(m, dtype=float)
    return Sym4(*(float(m[i, j]) for i in range(4) for j in range(i, 4)))


__all__ = ["Lower4", "Sym4", "lower4_gram", "lower4_gram_matvec", "lower4_inverse", "sym4_add",
           "sym4_cholesky", "sym4_diag", "sym4_from_array", "sym4_inverse", "sym4_inverse_diag",
           "sym4_inverse_factor", "sym4_matvec", "sym4_quadform", "sym4_to_array"]
