"""Exact inputs for the reference generators: the input doubles as Fractions (every f64
is a rational), turned into mpmath numbers only where a square root or transcendental
needs them, so that the geometry itself carries no rounding."""
from fractions import Fraction as Fr

from mpmath import mpf


def to_q(x):
    """Floats (also inside lists and dicts) as exact Fractions; anything else unchanged."""
    if isinstance(x, float):
        return Fr(x)
    if isinstance(x, list):
        return [to_q(y) for y in x]
    if isinstance(x, dict):
        return {k: to_q(v) for k, v in x.items()}
    return x


def M(q):
    """A Fraction as an mpf at the current precision (exact zero stays zero)."""
    return mpf(q.numerator) / q.denominator


def qdot(a, b):
    """The exact dot product of two 3-vectors of Fractions."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
