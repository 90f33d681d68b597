"""Coefficients of the polynomials hard-coded in crates/aerial/src/lanes/mod.rs (e^r on
the reduced range), crates/aerial/src/lanes/erfcx_table.rs (erfcx on [0, 8), one per
interval of width 1/4) and crates/aerial/src/depth/closed_form.rs (psi(x) =
expm1(x)/x), by
interpolation at the Chebyshev nodes of the interval, at 50 digits with mpmath, each
coefficient rounded to the nearest double; with the truncation error of the rounded
polynomial, relative, in units of u = 2^-53, the largest over 20001 points of the
interval (exact arithmetic: the rounding of the evaluation comes on top).

Run: python3 tools/reference/polynomials.py
"""
import mpmath as mp

mp.mp.dps = 50


def chebyshev_interpolant(f, a, b, degree):
    """Monomial coefficients (in x) of the polynomial of `degree` that interpolates f
    at the Chebyshev nodes of [a, b]: within a small factor of the minimax error."""
    c, h, n = (a + b) / 2, (b - a) / 2, degree + 1
    nodes = [mp.cos(mp.pi * (k + mp.mpf(1) / 2) / n) for k in range(n)]
    values = [f(c + h * t) for t in nodes]
    cheb = [
        2 * sum(values[k] * mp.cos(mp.pi * j * (k + mp.mpf(1) / 2) / n) for k in range(n)) / n
        for j in range(n)
    ]
    cheb[0] /= 2
    # T_j as monomials in t, then t = (x - c)/h.
    t_powers = [[mp.mpf(1)], [mp.mpf(0), mp.mpf(1)]]
    for j in range(2, n):
        shifted = [mp.mpf(0)] + [2 * v for v in t_powers[j - 1]]
        prior = t_powers[j - 2] + [mp.mpf(0)] * (len(shifted) - len(t_powers[j - 2]))
        t_powers.append([p - q for p, q in zip(shifted, prior)])
    in_t = [mp.mpf(0)] * n
    for j in range(n):
        for i, v in enumerate(t_powers[j]):
            in_t[i] += cheb[j] * v
    assert c == 0, "the intervals here are symmetric"
    return [v / h**i for i, v in enumerate(in_t)]


def report(name, f, a, b, degree):
    rounded = [float(v) for v in chebyshev_interpolant(f, a, b, degree)]
    worst = max(
        abs(sum(mp.mpf(cv) * x**i for i, cv in enumerate(rounded)) - f(x)) / abs(f(x))
        for x in mp.linspace(a, b, 20001)
    )
    print(f"// {name}: degree {degree} on [{mp.nstr(a, 17)}, {mp.nstr(b, 17)}],")
    print(f"// truncation <= {mp.nstr(worst / mp.mpf(2) ** -53, 3)} u")
    print("[")
    for v in rounded:
        print(f"    {v!r},")
    print("]")


def psi(x):
    return mp.expm1(x) / x if x != 0 else mp.mpf(1)


# |r| <= ln 2/2 + 2^-40: the Cody-Waite reduction's bound.
R = mp.log(2) / 2 + mp.mpf(2) ** -40
report("exp", mp.exp, -R, R, 11)
report("psi", psi, mp.mpf(-0.5), mp.mpf(0.5), 12)


def erfcx(x):
    return mp.exp(x * x) * mp.erfc(x)


def report_erfcx_table(intervals, width, degree):
    """erfcx on [0, intervals*width) by one interpolant per interval [j*w, (j+1)*w), in
    t = x - (j + 1/2)*w (exact for j >= 1 by Sterbenz's lemma), coefficients rounded to
    doubles; the truncation error with their rounding over 201 points of each interval."""
    worst = mp.mpf(0)
    rows = []
    for j in range(intervals):
        a, b = j * width, (j + 1) * width
        centre = (a + b) / 2
        shifted = lambda t, centre=centre: erfcx(centre + t)
        rounded = [float(v) for v in chebyshev_interpolant(shifted, -width / 2, width / 2, degree)]
        for x in mp.linspace(a, b, 201):
            t = x - centre
            p = sum(mp.mpf(cv) * t**i for i, cv in enumerate(rounded))
            worst = max(worst, abs(p - erfcx(x)) / erfcx(x))
        rows.append(rounded)
    print(f"// erfcx: {intervals} intervals of width {mp.nstr(width, 5)}, degree {degree},")
    print(f"// truncation <= {mp.nstr(worst / mp.mpf(2) ** -53, 3)} u")
    print("[")
    for row in rows:
        print("    [")
        for v in row:
            print(f"        {v!r},")
        print("    ],")
    print("]")


report_erfcx_table(32, mp.mpf(1) / 4, 11)
