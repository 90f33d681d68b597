"""Reference values at 50 digits with mpmath for two functions tested against libraries:

- psi(x) = expm1(x)/x on the mist's lanes domain [-1/2, 1/2] (the polynomial in
  crates/aerial/src/depth/closed_form.rs): 2001 evenly spaced points, the domain's ends
  and their neighbours, and every binade of tiny |x| down to 2^-1000;
- erfcx(x) = e^(x^2)*erfc(x) for x >= 8 (the scalar radial Gaussian's erfcx, from
  puruspe, in crates/aerial/src/special.rs; [0, 8] is in lanes/erfcx_reference.txt):
  points spread log-evenly over [8, 1e300] and the ends.

Each line: x (repr of the double) and the value to 25 significant digits.

Run: python3 tools/reference/psi_erfcx_reference.py psi > crates/aerial/src/depth/psi_reference.txt
     python3 tools/reference/psi_erfcx_reference.py erfcx > crates/aerial/src/erfcx_large_reference.txt
"""
import math
import sys

import mpmath as mp

mp.mp.dps = 50


def psi_points():
    xs = {i / 4000 - 0.25 for i in range(2001)}
    xs = {2 * x for x in xs}  # [-1/2, 1/2], exact halvings of the grid
    for end in (-0.5, 0.5):
        xs.update({end, math.nextafter(end, 0.0)})
    for e in range(2, 1001, 3):
        xs.update({2.0**-e, -(2.0**-e), 1.5 * 2.0**-e, -1.5 * 2.0**-e})
    xs.discard(0.0)
    for x in sorted(xs):
        m = mp.mpf(x)
        print(repr(x), mp.nstr(mp.expm1(m) / m, 25))


def erfcx_points():
    xs = {8.0, math.nextafter(8.0, 9.0), 1e300}
    xs.update(float(10 ** (math.log10(8.0) + i * (300 - math.log10(8.0)) / 1500)) for i in range(1501))
    xs.update(8.0 + i / 50 for i in range(1, 600))
    for x in sorted(v for v in xs if 8.0 <= v <= 1e300):
        print(repr(x), mp.nstr(erfcx(mp.mpf(x)), 25))


def erfcx(x):
    """e^(x^2)*erfc(x): by mpmath's erfc up to 1e4; beyond (where mpmath's erfc fails),
    by the asymptotic series 1/(x*sqrt(pi)) * sum (-1)^n (2n-1)!!/(2x^2)^n, whose terms
    fall below 1e-60 of the sum within a few terms there (the error of a truncated
    alternating series is below its first term left out)."""
    if x <= 1e4:
        return mp.exp(x * x) * mp.erfc(x)
    total, term, n = mp.mpf(0), mp.mpf(1), 0
    while abs(term) > mp.mpf(10) ** -60:
        total += term
        n += 1
        term *= -(2 * n - 1) / (2 * x * x)
    return total / (x * mp.sqrt(mp.pi))


{"psi": psi_points, "erfcx": erfcx_points}[sys.argv[1]]()
