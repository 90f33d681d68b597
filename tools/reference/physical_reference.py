"""High-precision column densities of the physical sky's standard atmosphere (preset earth).

Writes crates/aerial/tests/data/physical_reference.jsonl: one JSON object per line,

    {"name": "<view>", "origin": [x, y, z], "direction": [x, y, z],
     "rayleigh": "<25 digits>", "mie": "<25 digits>", "ozone": "<25 digits>"}

in metres, the planet's centre at the origin, each value the integral from the origin
along dhat = d/|d| (normalised exactly in mpmath from the written doubles) to where the
ray leaves the top of the atmosphere of the species' dimensionless density:
  rayleigh  exp(-(r - R)/8000) for r <= T, 0 beyond,
  mie       exp(-(r - R)/1200) for r <= T, 0 beyond,
  ozone     the tent: 0 below R + 10 km, rising linearly to 1 at R + 25 km, falling
            linearly to 0 at R + 40 km,
with R = 6 360 000 m and T = 6 420 000 m (Bruneton's Earth, the library's preset).  The
optical depth of channel c is then beta_R,c * rayleigh + kappa_M * mie + kappa_O,c * ozone
with the preset's coefficients (m^-1); the test forms it from the library's own doubles.
The scale heights are the exact 8000 and 1200 m; the library's falloff 1/H is the double
nearest to it, which moves tau by ~1e-16 relative, far below every tolerance.  No written
ray meets the ground.  Every double is written with repr() and round-trips; the inputs are
treated as exact rationals.

Views (altitude h of the origin above R on the +z axis, zenith cosine mu, a direction in
the x-z plane; the `oblique` ones in a rotated frame so that every coordinate is nonzero):
vertical, horizontal and slanted rays from the ground (h = 0) and from 1, 12, 25, 45 and
59.9 km, downward rays above the horizon from altitude, and a ray grazing the ozone's
lower sphere.

Integration (DPS digits): with s = t + o.dhat the radius along the ray is
r(s) = sqrt(s^2 + r_c^2), r_c^2 = |o|^2 - (o.dhat)^2.  The range [o.dhat, s_top] is split
at s = 0 (the closest approach), at the crossings of the tent's three spheres (its kinks),
and at radii spaced H/2 apart (so that the exponent changes by at most 1/2 on a piece);
each piece by mpmath tanh-sinh.  Cross-check: an independent evaluation in t of the density
at the 3-D point o + t*dhat, Gauss-Legendre on pieces of at most H/3 in radius between the
crossings of the tent spheres found from the 3-D quadratic; both must agree to
>= CHECK_DIGITS significant digits (asserted; the summary prints the worst agreement).

Run:  python3 tools/reference/physical_reference.py [--out PATH] [--jobs N]
Deterministic (no random numbers; every transcendental through mpmath).  About a minute.
"""
import argparse
import math
import os
import sys
import time
from fractions import Fraction as Fr

import mpmath
from mpmath import mp, mpf

import jsonl

DPS = 40
CHECK_DIGITS = 28
R = 6_360_000
TOP = 6_420_000
SPECIES = {"rayleigh": 8000, "mie": 1200}
TENT = (R + 10_000, R + 25_000, R + 40_000)

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
DEFAULT_OUT = os.path.join(ROOT, "crates", "aerial", "tests", "data", "physical_reference.jsonl")


def tent(r):
    lo, peak, hi = TENT
    if r <= lo or r >= hi:
        return mpf(0)
    if r <= peak:
        return (r - lo) / (peak - lo)
    return (hi - r) / (hi - peak)


def density(species, r):
    if species == "ozone":
        return tent(r)
    if r > TOP:
        return mpf(0)
    return mpmath.exp(-(r - R) / mpf(SPECIES[species]))


def step(species):
    """The radial length a piece may span: H/2 (the tent: its pieces are linear in r)."""
    return mpf(SPECIES.get(species, 5000)) / 2


def cut_radii(h):
    """The tent's three radii and R + k*h (k = 1, 2, ...) below the top."""
    radii = [mpf(x) for x in TENT]
    k = 1
    while R + k * h < TOP:
        radii.append(mpf(R) + k * h)
        k += 1
    return radii


def exact(v):
    return [mpf(Fr(x).numerator) / Fr(x).denominator for x in v]


def unit(d):
    n = mpmath.sqrt(sum(x * x for x in d))
    return [x / n for x in d]


def dot(a, b):
    return sum(x * y for x, y in zip(a, b))


def column_s(species, o, d):
    """Primary: in s with r(s) = sqrt(s^2 + r_c^2), pieces at radius steps."""
    b = dot(o, d)
    rc2 = dot(o, o) - b * b
    if rc2 < 0:
        rc2 = mpf(0)
    s_top = mpmath.sqrt(TOP * TOP - rc2)
    cuts = {b, s_top}
    if b < 0:
        cuts.add(mpf(0))
    for rho in cut_radii(step(species)):
        if rho * rho > rc2:
            s = mpmath.sqrt(rho * rho - rc2)
            for c in (s, -s):
                if b < c < s_top:
                    cuts.add(c)
    pts = sorted(cuts)
    f = lambda s: density(species, mpmath.sqrt(s * s + rc2))
    return sum(mpmath.quad(f, [a, c]) for a, c in zip(pts, pts[1:]))


def column_t(species, o, d):
    """Check: in t at 3-D points, Gauss-Legendre, pieces of at most H/3 in radius."""
    def hits(rho):
        b = dot(o, d)
        c = dot(o, o) - rho * rho
        disc = b * b - c
        if disc < 0:
            return []
        q = mpmath.sqrt(disc)
        return [t for t in (-b - q, -b + q) if t > 0]

    t_top = max(hits(mpf(TOP)))
    cuts = {mpf(0), t_top}
    tc = -dot(o, d)
    if 0 < tc < t_top:
        cuts.add(tc)
    for rho in cut_radii(step(species) * 2 / 3):
        for t in hits(mpf(rho)):
            if t < t_top:
                cuts.add(t)
    pts = sorted(cuts)

    def f(t):
        p = [x + t * y for x, y in zip(o, d)]
        return density(species, mpmath.sqrt(dot(p, p)))

    return sum(mpmath.quad(f, [a, c], method="gauss-legendre") for a, c in zip(pts, pts[1:]))


def agree(a, b):
    if a == b:
        return math.inf
    return -float(mpmath.log10(abs(a - b) / max(abs(a), abs(b))))


def cos_sin(mu):
    with mp.workdps(DPS):
        mu = mpf(mu)
        return float(mpmath.sqrt(1 - mu * mu)), float(mu)


def frame():
    """A rotated orthonormal frame (u up, v across) as doubles, for the oblique views."""
    with mp.workdps(DPS):
        u = unit([mpf(3), mpf(-2), mpf(6)])
        a = [mpf(1), mpf(4), mpf(-1)]
        v = [x - dot(a, u) * y for x, y in zip(a, u)]
        v = unit(v)
    return [float(x) for x in u], [float(x) for x in v]


def views():
    """(name, origin, direction) doubles."""
    out = []
    for km, mus in [
        (0, ["1", "0.5", "0.2", "0.1", "0.05", "0.01", "0"]),
        (1, ["1", "0.3", "0", "-0.01"]),
        (12, ["1", "0.3", "0", "-0.05"]),
        (25, ["1", "0", "-0.08"]),
        (45, ["1", "0", "-0.1"]),
        (59.9, ["1", "0", "-0.02"]),
    ]:
        z = float(R + int(round(km * 1000)))
        for mu in mus:
            s, c = cos_sin(mu)
            kind = {"1": "vertical", "0": "horizontal"}.get(mu, "down" if mu.startswith("-") else "slanted")
            out.append((f"{kind}/h{km}km/mu{mu}", [0.0, 0.0, z], [s, 0.0, c]))
    # Grazing the ozone's lower sphere (R + 10 km) from 30 km: mu = -sqrt(1 - (r10/r30)^2).
    with mp.workdps(DPS):
        r30 = mpf(R + 30_000)
        mu = -mpmath.sqrt(1 - (mpf(TENT[0]) / r30) ** 2)
        out.append(("down/h30km/grazing_10km", [0.0, 0.0, float(r30)],
                    [float(mpmath.sqrt(1 - mu * mu)), 0.0, float(mu)]))
    u, v = frame()
    # (The oblique ground rays start 2 m up: a rotated origin rounds to either side of R.)
    for km, mu in [(0.002, "0"), (0.002, "0.2"), (5, "-0.02"), (30, "0.01")]:
        with mp.workdps(DPS):
            r = mpf(R + int(round(km * 1000)))
            m = mpf(mu)
            sn = mpmath.sqrt(1 - m * m)
            o = [float(r * x) for x in exact(u)]
            d = [float(m * x + sn * y) for x, y in zip(exact(u), exact(v))]
        out.append((f"oblique/h{km}km/mu{mu}", o, d))
    return out


def evaluate(view):
    name, o, d = view
    with mp.workdps(DPS):
        oq, dq = exact(o), unit(exact(d))
        # No written ray may meet the ground.
        b = dot(oq, dq)
        assert not (b < 0 and b * b >= dot(oq, oq) - R * R), name
        res = {}
        worst = math.inf
        for species in ("rayleigh", "mie", "ozone"):
            a = column_s(species, oq, dq)
            c = column_t(species, oq, dq)
            worst = min(worst, agree(a, c))
            res[species] = a
    return name, o, d, res, worst


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default=DEFAULT_OUT)
    ap.add_argument("--jobs", type=int, default=1)
    args = ap.parse_args()
    t0 = time.time()
    jobs = views()
    if args.jobs > 1:
        import multiprocessing

        with multiprocessing.Pool(args.jobs) as pool:
            results = pool.map(evaluate, jobs, chunksize=1)
    else:
        results = [evaluate(j) for j in jobs]
    bad = []
    with jsonl.Writer(args.out) as w:
        for name, o, d, res, worst in results:
            w.write({"name": name, "origin": o, "direction": d,
                     **{k: jsonl.fmt(v) for k, v in res.items()}})
            print(f"{name:28s} rayleigh {mpmath.nstr(res['rayleigh'], 12):>18s} m  mie "
                  f"{mpmath.nstr(res['mie'], 12):>18s} m  ozone {mpmath.nstr(res['ozone'], 12):>18s} m"
                  f"  agree {worst:5.1f} digits")
            if worst < CHECK_DIGITS:
                bad.append(name)
    worst = min(r[4] for r in results)
    print(f"wrote {args.out} ({w.count} lines); the two integrations agree to >= {worst:.1f} "
          f"digits (required {CHECK_DIGITS}); runtime {time.time() - t0:.1f} s")
    if bad:
        print("FAILED", bad, file=sys.stderr)
        sys.exit(1)


if __name__ == "__main__":
    main()
