"""High-precision optical depths for the `bounded` method's hard cases.

Writes crates/aerial/tests/data/bounded_reference.jsonl, one case a line in the format of
closed_form_reference.jsonl ({"name", "model", "origin", "direction", "t_end", "tau"}),
read by crates/aerial/tests/bounded.rs.  The families:

  long_mist/*   upward mist rays whose finite t_end (1e60..1e300) lies far beyond the air,
                so that sigma at the far end underflows to 0 (numcheck finding 4);
  large_s/*     exponent scales S = B*|x| of 1e8..1e9: a mist seen 9e3 units from the
                origin with B = 6.4e4 (numcheck finding 3, its random-run query) and radial
                exponentials with R/H = 1e8 on grazing rays (numcheck bigS.py);
  tilted/*      nearly level rays under a tilted `up` (1e-8 and 1e-12 from level).

The truth is that of the ray *as the library receives it*: `direction` and the mist's `up`
are written as the doubles the library holds after normalising its input (Ray::new,
ExponentialMist::with_plane; the Rust test asserts that they are kept as given), and
the reference takes them as exact, without normalising again: tau = integral over
t in [0, t_end] of sigma(o + t*d) with d the written double vector.  Dot products are
formed exactly with fractions.Fraction.

  exponential_mist  sigma = A*exp(-B*(up.x - base)); h0 = up.o - base, z = up.d:
                    tau = A*exp(-B*h0) * (-expm1(-B*z*T))/(B*z)   (T = inf: /(B*z)).
  exponential_radial (centre 0, d = [1, 0, 0]): rho(t) = sqrt((o_x + t)^2 + o_y^2 + o_z^2),
                    tau = integral of A*exp(-B*(rho - R)) where rho <= max_radius, by
                    mpmath.quad split at the closest approach and at 2^k/B from it.

Every value is computed at 50 and at 80 digits and the two must agree to 30 digits.
Densities marked "tau ~ 1" are set (as a double) to 1/tau(A = 1), so that the
transmittance is near 1/e where the rounding of tau matters most.

Run:  python3 tools/reference/bounded_reference.py   (a few seconds; deterministic)
"""
import os
import sys
from fractions import Fraction

import mpmath as mp

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from jsonl import Writer, fmt  # noqa: E402

OUT = os.path.join(os.path.dirname(os.path.abspath(__file__)),
                   "../../crates/aerial/tests/data/bounded_reference.jsonl")


def exact_dot(a, b):
    return sum(Fraction(x) * Fraction(y) for x, y in zip(a, b))


def mpf(q):
    return mp.mpf(q.numerator) / q.denominator


def tau_mist(m, o, d, t_end):
    up = m.get("up", [0.0, 0.0, 1.0])
    A, B, base = mp.mpf(m["density"]), mp.mpf(m["falloff"]), mp.mpf(m.get("base", 0.0))
    h0 = mpf(exact_dot(up, o)) - base
    z = mpf(exact_dot(up, d))
    s0 = A * mp.exp(-B * h0)
    if t_end is None:
        assert z > 0
        return s0 / (B * z)
    u = B * z * mp.mpf(t_end)
    return s0 * mp.mpf(t_end) * (-mp.expm1(-u) / u if u != 0 else 1)


def tau_radial(m, o, d, t_end):
    assert d == [1.0, 0.0, 0.0] and t_end is None
    A, B, R = mp.mpf(m["density"]), mp.mpf(m["falloff"]), mp.mpf(m["radius"])
    rmax = mp.mpf(m["max_radius"])
    rc2 = mp.mpf(o[1]) ** 2 + mp.mpf(o[2]) ** 2
    smax = mp.sqrt(rmax ** 2 - rc2)
    s_lo = mp.mpf(o[0])  # s = o_x + t, from o_x to +smax
    assert s_lo < -smax

    def f(s):
        return A * mp.exp(-B * (mp.sqrt(s * s + rc2) - R))

    # Both sides of the closest approach, split at 2^k/B from it.
    pts = [mp.mpf(0)]
    k = mp.mpf(1) / B / 64
    while k < smax:
        pts.append(k)
        k *= 2
    pts.append(smax)
    half = mp.quad(f, pts)
    return 2 * half


def tau(case):
    kind = case["model"]["kind"]
    f = tau_mist if kind == "exponential_mist" else tau_radial
    values = []
    for dps in (50, 80):
        with mp.workdps(dps):
            values.append(f(case["model"], case["origin"], case["direction"], case["t_end"]))
    with mp.workdps(80):
        assert abs(values[0] - values[1]) <= abs(values[1]) * mp.mpf(10) ** -30, values
    return values[1]


def tau_one(case):
    """Sets the density (a double) so that tau ~ 1."""
    with mp.workdps(50):
        case["model"]["density"] = 1.0
        case["model"]["density"] = float(1 / tau(case))
    return case


def cases():
    out = []
    mist = {"kind": "exponential_mist", "density": 0.5, "falloff": 1.0}
    for t_end in (1e60, 1e100, 1e200, 1e300):
        out.append(("long_mist/vertical", dict(model=dict(mist), origin=[0.0, 0.0, 0.0],
                                               direction=[0.0, 0.8, 0.6], t_end=t_end)))
    for up, o, d, t_end in [
        ([0.0, 0.6, 0.8], [3.0, -2.0, 1.0], [0.0, 0.8, 0.6], 1e110),
        ([0.0, 0.6, 0.8], [0.0, 0.0, -40.0], [0.6, 0.0, 0.8], 1e276),
        ([0.0, 0.0, 1.0], [100.0, 50.0, -3.0], [0.6, 0.0, 0.8], 1e150),
    ]:
        m = {"kind": "exponential_mist", "density": 0.25, "falloff": 2.0, "up": up,
             "base": -1.5}
        out.append(("long_mist/tilted", dict(model=m, origin=o, direction=d, t_end=t_end)))
    # numcheck finding 3, random run (direction and up as the library holds them).
    out.append(("large_s/mist", dict(
        model={"kind": "exponential_mist", "density": 0.7362174563529054,
               "falloff": 64182.293769634955,
               "up": [-0.38267713788336205, -0.0181810267784422, 0.923703230700575],
               "base": 58.0318367195774},
        origin=[8467.283682687726, -31.227447827907916, 3570.0856012480094],
        direction=[0.3826771378833621, 0.018181026778442202, -0.9237032307005751],
        t_end=1.1478733665079657e-10)))
    # Radial exponentials, R/H = 1e8, grazing at 0.5..5 H above R (tau ~ 1).
    for R, H, hc in [(1e8, 1.0, 0.7), (1e8, 1.0, 2.5), (1e4, 1e-4, 3.3e-4)]:
        rmax = R + 40 * H
        m = {"kind": "exponential_radial", "density": 1.0, "falloff": 1 / H, "radius": R,
             "max_radius": rmax}
        out.append(("large_s/radial", tau_one(dict(
            model=m, origin=[-1.5 * rmax, R + hc, 0.0], direction=[1.0, 0.0, 0.0],
            t_end=None))))
    # Nearly level rays under a tilted up: [0.3, -0.8, 0.6 + dz] normalised by the library.
    for direction in ([0.2873478839846139, -0.7662610239589704, 0.5746957775474907],
                      [0.28734788556618723, -0.7662610281764993, 0.5746957711333323]):
        m = {"kind": "exponential_mist", "density": 1.0, "falloff": 1.0,
             "up": [0.0, 0.6, 0.8]}
        out.append(("tilted/level", tau_one(dict(model=m, origin=[0.0, 0.0, 0.0],
                                                  direction=direction, t_end=None))))
    return out


def main():
    with Writer(os.path.normpath(OUT)) as w:
        for i, (name, case) in enumerate(cases()):
            w.write({"name": f"{name}/{i}", "model": case["model"], "origin": case["origin"],
                     "direction": case["direction"], "t_end": case["t_end"],
                     "tau": fmt(tau(case))})
        print(f"wrote {w.count} cases to {os.path.normpath(OUT)}")


if __name__ == "__main__":
    main()
