"""High-precision reference optical depths for the radial density models without closed forms.

Writes crates/aerial/tests/data/planetary_reference.jsonl: one JSON object per line,

    {"name": "<family>/<index>", "model": {...}, "origin": [x, y, z],
     "direction": [x, y, z], "t_end": T or null, "tau": "<25 significant digits>"}

in the format of closed_form_reference.py: tau = integral_0^T sigma(o + t*dhat) dt with
dhat = d/|d| normalised exactly in mpmath from the written doubles, T = t_end (null = +inf),
"0" for an exact zero.  Every double is written with repr() and round-trips; the reference
treats the written doubles as exact rationals (fractions.Fraction).

Families (N_PER_MODEL rays each; the model is the same on every line unless noted):
  earth_rayleigh  exponential_radial, km: R = 6360, max_radius 6420, falloff 0.125,
                  density drawn per ray from [0.0058, 0.0331]
  earth_mie       exponential_radial, R = 6360, max_radius 6420, falloff 1/1.2 (the double
                  0.8333333333333334), density 0.0044
  earth_sum       sum of the two layers above (the Rayleigh density drawn per ray)
  chapter         exponential_radial R = 1, max_radius 1.05, falloff 200, density 3
  profile         radial_profile around [1, -2, 0.5], 6 samples from r = 1 to 1.3 with
                  non-increasing densities (one flat segment, a jump to 0 at r = 1.3)
  identity        2 lines, `identity/earth` and `identity/chapter`: tau per unit density
                  of the horizontal ray from the ground, origin [0, 0, R], direction
                  [1, 0, 0], t_end null, max_radius = R + 100 H, which is
                  H x e^x K1(x), x = R/H (the half Chapman grazing integral), for
                  (R = 6360, H = 8) and (R = 1, H = 1/200, x = 200 exactly).
Views, in equal shares per model (the "planet" is the sphere r = R; R = 1 for the profile):
  space_limb      origin at 1.5-4 R from the centre, impact parameter b in
                  (R, R + 0.9 (max_radius - R)), t_end null;
  space_hit       origin at 1.5-4 R, b < R, t_end = distance to the sphere r = R;
  ground_*        origin at altitude 1e-6 R .. 1e-3 R (log-uniform): `horizon` with
                  elevation -0.5 deg .. +2 deg, `zenith` (direction = the local vertical),
                  `up` random upward; t_end = planet hit if the ray hits, else null;
  inside          random altitude in the atmosphere, random direction; t_end = planet hit
                  or null.
A planet-hit t_end is computed at 60 digits from the exact input doubles and written as the
double nearest to it; the reference integral then uses that double exactly (it may end a
hair inside the sphere r = R, where the model's sigma formula still holds).

Integration (DPS digits): with s = t - t_c (t_c the closest approach to the centre) the
radius along the ray is r(s) = sqrt(r_c^2 + s^2) with r_c^2 an exact rational.  The range
is clipped to the support (sigma = 0 beyond max_radius / the last radius) and split at
s = 0, at the crossings s = +-sqrt(rho^2 - r_c^2) of every radius rho where sigma has a
kink or a jump (max_radius; every profile radius) and of the planet r = R, and
geometrically (ratio 2) around the maximum of sigma on the range; each piece is integrated
by mpmath tanh-sinh.  Cross-check: an independent evaluation in t, with sigma evaluated at
the 3-D point o + t*dhat, sphere crossings solved from the 3-D quadratic, a ratio-3
subdivision and Gauss-Legendre; both must agree to >= CHECK_DIGITS significant digits
(asserted for every line; the summary prints the worst agreement).  The identity values
are also checked against the quadrature of their model and ray (they differ from it only
by the e^-100 cut at max_radius, ~1e-44 relative).  The summary also reports the
conditioning kappa = sum_i |d ln tau / d ln x_i| over the input doubles (max kappa * 2^-53
per family and view: the relative error an f64 evaluation cannot avoid; ~5e-12 for Mie,
whose tau moves by B*R ~ 5300 times any relative change of the radius or the origin).

Run:  python3 tools/reference/planetary_reference.py [--out PATH] [--jobs N]
Deterministic: a fixed seed drives Python's Mersenne Twister through random() only and
every transcendental used to build inputs goes through mpmath (not the platform libm), so
the output does not depend on the platform or on --jobs.  About 3-4 CPU minutes (pure-Python
mpmath), most of it in the conditioning estimate; exits 1 if any check fails.
"""
import argparse
import math
import os
import random
import sys
import time
from fractions import Fraction as Fr

import mpmath
from mpmath import mp, mpf

import jsonl
from exact import M, qdot, to_q

SEED = 20250614
DPS = 50  # working precision of both integrations (decimal digits)
HIT_DPS = 60  # precision of the planet-hit distance before rounding to a double
CHECK_DIGITS = 20  # required agreement of the two integrations
N_PER_MODEL = 140
EFOLDS = 135  # the geometric subdivision stops where sigma has fallen by e^-EFOLDS
FAMILIES = ["earth_rayleigh", "earth_mie", "earth_sum", "chapter", "profile"]
VIEWS = ["space_limb", "space_hit", "ground_horizon", "ground_zenith", "ground_up", "inside"]
# Rays per view and model (sums to N_PER_MODEL): four equal shares, the ground share split.
VIEW_COUNTS = {"space_limb": 35, "space_hit": 35, "ground_horizon": 15, "ground_zenith": 8,
               "ground_up": 12, "inside": 35}
assert sum(VIEW_COUNTS.values()) == N_PER_MODEL

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
DEFAULT_OUT = os.path.join(ROOT, "crates", "aerial", "tests", "data", "planetary_reference.jsonl")

MIE_FALLOFF = 1.0 / 1.2
assert repr(MIE_FALLOFF) == "0.8333333333333334"
PROFILE_CENTER = [1.0, -2.0, 0.5]
PROFILE_RADII = [1.0, 1.04, 1.1, 1.16, 1.22, 1.3]
PROFILE_DENSITIES = [2.5, 1.5, 1.5, 0.6, 0.2, 0.05]

# ----------------------------------------------------------------------------------------
# Deterministic sampling helpers (random() only; transcendental functions via mpmath).

rng = random.Random(SEED)


def U(a, b):
    return a + (b - a) * rng.random()


def pow10(e):
    with mp.workdps(30):
        return float(mpmath.power(10, mpf(e)))


def short(x, sig):
    return float(f"{x:.{sig}g}")


def dotf(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def scalef(s, v):
    return [s * x for x in v]


def addf(a, b):
    return [x + y for x, y in zip(a, b)]


def normf(v):
    n = math.sqrt(dotf(v, v))  # IEEE correctly rounded
    return [x / n for x in v]


def rand_unit():
    while True:
        v = [U(-1, 1), U(-1, 1), U(-1, 1)]
        if 1e-4 < dotf(v, v) <= 1.0:
            return normf(v)


def perp_unit(e):
    while True:
        w = rand_unit()
        p = addf(w, scalef(-dotf(w, e), e))
        if dotf(p, p) > 1e-4:
            return normf(p)


def cos_sin_deg(deg):
    with mp.workdps(30):
        a = mpmath.radians(mpf(deg))
        return float(mpmath.cos(a)), float(mpmath.sin(a))


def sqrt30(x):
    with mp.workdps(30):
        return float(mpmath.sqrt(mpf(x)))


# ----------------------------------------------------------------------------------------
# Models.  planet(): (centre, R, outer radius) of the sphere the views are built around.


def exp_radial(A, B, R, Rmax):
    return {"kind": "exponential_radial", "density": A, "falloff": B, "radius": R,
            "max_radius": Rmax, "center": [0.0, 0.0, 0.0]}


def rayleigh_density():
    return short(U(0.0058, 0.0331), 6)


def make_model(fam):
    if fam == "earth_rayleigh":
        return exp_radial(rayleigh_density(), 0.125, 6360.0, 6420.0)
    if fam == "earth_mie":
        return exp_radial(0.0044, MIE_FALLOFF, 6360.0, 6420.0)
    if fam == "earth_sum":
        return {"kind": "sum", "layers": [exp_radial(rayleigh_density(), 0.125, 6360.0, 6420.0),
                                          exp_radial(0.0044, MIE_FALLOFF, 6360.0, 6420.0)]}
    if fam == "chapter":
        return exp_radial(3.0, 200.0, 1.0, 1.05)
    if fam == "profile":
        return {"kind": "radial_profile", "center": list(PROFILE_CENTER),
                "radii": list(PROFILE_RADII), "densities": list(PROFILE_DENSITIES)}
    raise ValueError(fam)


def layers_of(m):
    return m["layers"] if m["kind"] == "sum" else [m]


def planet(m):
    """(centre, planet radius R, outer radius) as doubles."""
    lay = layers_of(m)[0]
    if lay["kind"] == "exponential_radial":
        return lay["center"], lay["radius"], lay["max_radius"]
    return lay["center"], lay["radii"][0], lay["radii"][-1]


# ----------------------------------------------------------------------------------------
# Exact geometry.  Cases are converted to Fractions; dhat = d/|d| only appears in mpmath.


def exact_geometry(o, d, c):
    """|v|^2, v.d, d.d and r_c^2 = |v|^2 - (v.d)^2/(d.d) for v = o - c, all exact."""
    v = [o[i] - c[i] for i in range(3)]
    vv, vd, dd = qdot(v, v), qdot(v, d), qdot(d, d)
    return vv, vd, dd, vv - vd * vd / dd


def planet_hit(o, d, c, R):
    """The distance to the first crossing of the sphere |x - c| = R by the ray from an
    origin outside it, as the nearest double; None if the ray misses (or only touches)."""
    o, d, c, R = to_q(o), to_q(d), to_q(c), to_q(R)
    vv, vd, dd, rc2 = exact_geometry(o, d, c)
    assert vv > R * R, "origin inside the planet"
    if vd >= 0 or rc2 >= R * R:
        return None
    with mp.workdps(HIT_DPS):
        ts = -M(vd) / mpmath.sqrt(M(dd))
        # ts - sqrt(R^2 - rc^2) without cancellation: ts^2 - (R^2 - rc^2) = |v|^2 - R^2.
        t = M(vv - R * R) / (ts + mpmath.sqrt(M(R * R - rc2)))
        return nearest_double(t)


def nearest_double(x):
    with mp.workprec(53):
        f = float(+x)  # round to nearest at 53 bits
    cands = [math.nextafter(f, -math.inf), f, math.nextafter(f, math.inf)]
    return min(cands, key=lambda y: abs(mpf(y) - x))


# ----------------------------------------------------------------------------------------
# sigma as a function of the radius, and the radii where it has a kink or a jump.


def layer_params(lay):
    """mpf parameters of one layer at the current precision."""
    if lay["kind"] == "exponential_radial":
        return ("exp", M(lay["density"]), M(lay["falloff"]), M(lay["radius"]), M(lay["max_radius"]))
    return ("prof", [M(x) for x in lay["radii"]], [M(x) for x in lay["densities"]])


def sigma_r(p, r):
    if p[0] == "exp":
        _, A, B, R, Rmax = p
        return A * mpmath.exp(-B * (r - R)) if r <= Rmax else mpf(0)
    radii, dens = p[1], p[2]
    if r <= radii[0]:
        return dens[0]
    for i in range(1, len(radii)):
        if r <= radii[i]:
            f = (r - radii[i - 1]) / (radii[i] - radii[i - 1])
            return dens[i - 1] + f * (dens[i] - dens[i - 1])
    return mpf(0)


def kink_radii(p):
    return [p[4]] if p[0] == "exp" else list(p[1])


def outer_radius(p):
    return p[4] if p[0] == "exp" else p[1][-1]


def efold_length(p, rc2, s_m):
    """For an exponential layer: the distance from s_m (away from s = 0) over which
    B*r(s) grows by 1; None for a profile."""
    if p[0] != "exp":
        return None
    B = p[2]
    r_m = mpmath.sqrt(rc2 + s_m * s_m)
    return mpmath.sqrt((r_m + 1 / B) ** 2 - rc2) - abs(s_m)


def scaled_quad(f, pts, method):
    """integral of f over the sorted break points pts, with the variable mapped to [0, 1]
    and f scaled to max 1 (mpmath.quad stops on an absolute error estimate)."""
    a, L = pts[0], pts[-1] - pts[0]
    S = max(f(x) for x in pts)
    if S == 0:
        S = mpf(1)
    g = lambda x: f(a + L * x) / S
    xs = [(x - a) / L for x in pts]
    xs[0], xs[-1] = mpf(0), mpf(1)
    return mpmath.quad(g, xs, method=method) * S * L


def support_interval(ps, rc2, s_lo, s_hi, solve):
    """[s_lo, s_hi] clipped to the union of the layers' supports, or None if empty."""
    Rout = max(outer_radius(p) for p in ps)
    if rc2 >= Rout * Rout:
        return None
    lo, hi = solve(Rout)
    a, b = max(s_lo, lo), min(s_hi, hi)
    return (a, b) if a < b else None


def tau_primary(q, R_planet, dps=DPS):
    """Method 1: in s = t - t_c with r = sqrt(r_c^2 + s^2), tanh-sinh, ratio-2 subdivision."""
    with mp.workdps(dps):
        lays = layers_of(q["model"])
        ps = [layer_params(l) for l in lays]
        c = layers_of(q["model"])[0]["center"]
        vv, vd, dd, rc2q = exact_geometry(q["origin"], q["direction"], c)
        rc2 = M(rc2q)
        ts = -M(vd) / mpmath.sqrt(M(dd))
        s_lo = -ts
        s_hi = mpmath.inf if q["t_end"] is None else M(q["t_end"]) - ts

        def cross(rho):
            h = mpmath.sqrt(rho * rho - rc2)
            return -h, h

        iv = support_interval(ps, rc2, s_lo, s_hi, cross)
        if iv is None:
            return mpf(0)
        a, b = iv
        pts = {a, b, mpf(0)}
        radii = [M(R_planet)] + [rho for p in ps for rho in kink_radii(p)]
        for rho in radii:
            if rho * rho > rc2:
                pts.update(cross(rho))
        s_m = min(max(mpf(0), a), b)  # sigma is largest where r is smallest
        for p in ps:
            w = efold_length(p, rc2, s_m)
            if w is None:
                continue
            B = p[2]
            r_m = mpmath.sqrt(rc2 + s_m * s_m)
            w /= 8
            for _ in range(200):
                for x in (s_m - w, s_m + w):
                    pts.add(x)
                if B * (mpmath.sqrt(rc2 + (abs(s_m) + w) ** 2) - r_m) > EFOLDS:
                    break
                w *= 2
        pts = sorted(x for x in pts if a <= x <= b)
        f = lambda s: sum(sigma_r(p, mpmath.sqrt(rc2 + s * s)) for p in ps)
        return scaled_quad(f, pts, "tanh-sinh")


def tau_check(q, R_planet, dps=DPS):
    """Method 2: in t, sigma at the 3-D point o + t*dhat, crossings from the 3-D quadratic,
    ratio-3 subdivision, Gauss-Legendre."""
    with mp.workdps(dps):
        lays = layers_of(q["model"])
        ps = [layer_params(l) for l in lays]
        c = [M(x) for x in lays[0]["center"]]
        o = [M(x) for x in q["origin"]]
        d = [M(x) for x in q["direction"]]
        nd = mpmath.sqrt(sum(x * x for x in d))
        dh = [x / nd for x in d]
        v = [o[i] - c[i] for i in range(3)]
        beta = sum(v[i] * dh[i] for i in range(3))
        vv = sum(x * x for x in v)
        rc2 = vv - beta * beta
        t_hi = mpmath.inf if q["t_end"] is None else M(q["t_end"])

        def cross(rho):  # |v + t dhat| = rho
            h = mpmath.sqrt(beta * beta - (vv - rho * rho))
            return -beta - h, -beta + h

        iv = support_interval(ps, rc2, mpf(0), t_hi, cross)
        if iv is None:
            return mpf(0)
        a, b = iv
        tc = -beta
        pts = {a, b, tc}
        for rho in [M(R_planet)] + [rho for p in ps for rho in kink_radii(p)]:
            if beta * beta - (vv - rho * rho) > 0:
                pts.update(cross(rho))
        t_m = min(max(tc, a), b)
        for p in ps:
            if p[0] != "exp":
                continue
            B = p[2]
            r_m = mpmath.sqrt(rc2 + (t_m - tc) ** 2)
            w = 1 / (B * (abs(t_m - tc) / r_m) + mpmath.sqrt(B / r_m)) / 5
            for _ in range(200):
                for x in (t_m - w, t_m + w):
                    pts.add(x)
                if B * (mpmath.sqrt(rc2 + (abs(t_m - tc) + w) ** 2) - r_m) > EFOLDS:
                    break
                w *= 3
        pts = sorted(x for x in pts if a <= x <= b)

        def f(t):
            r = mpmath.sqrt(sum((o[i] + t * dh[i] - c[i]) ** 2 for i in range(3)))
            return sum(sigma_r(p, r) for p in ps)

        return scaled_quad(f, pts, "gauss-legendre")


# ----------------------------------------------------------------------------------------
# Conditioning: kappa = sum_i |d ln tau / d ln x_i| over the input doubles x_i (the error a
# backward-stable f64 evaluation cannot avoid is ~kappa * 2^-53), by perturbing each
# nonzero input double by a relative 1e-16 (method 2 at KAPPA_DPS digits).  Reported in
# the summary, not filtered: it bounds the tolerance a test against this file can demand.

KAPPA_DPS = 36
DELTA = Fr(1, 10**16)
EPS = 2.0**-53


def leaves(x, path=()):
    if isinstance(x, Fr):
        if x != 0:
            yield path
    elif isinstance(x, list):
        for i, y in enumerate(x):
            yield from leaves(y, path + (i,))
    elif isinstance(x, dict):
        for k, y in x.items():
            yield from leaves(y, path + (k,))


def perturbed(x, path):
    if not path:
        return x * (1 + DELTA)
    if isinstance(x, list):
        return [perturbed(y, path[1:]) if i == path[0] else y for i, y in enumerate(x)]
    return {k: perturbed(y, path[1:]) if k == path[0] else y for k, y in x.items()}


def kappa(q, R_planet):
    total = mpf(0)
    tau = tau_check(q, R_planet, KAPPA_DPS)
    for path in leaves(q):
        tp = tau_check(perturbed(q, path), R_planet, KAPPA_DPS)
        with mp.workdps(KAPPA_DPS):
            total += abs(tp / tau - 1) / M(DELTA)
    return float(total)


def agree_digits(x, y):
    with mp.workdps(DPS):
        if x == y:
            return math.inf
        return -float(mpmath.log10(abs(x - y) / max(abs(x), abs(y))))


# ----------------------------------------------------------------------------------------
# Views.  Each returns (origin, direction, t_end) as doubles.


def view_space(c, R, Rout, hit):
    D = U(1.5, 4.0) * R
    e = rand_unit()
    p = perp_unit(e)
    if hit:
        u = rng.random()
        if u < 0.3:  # near-grazing hits
            b = R * (1 - pow10(U(-7, -1)))
        else:  # uniform over the disc
            b = R * sqrt30(U(0, 1))
    else:
        f = pow10(U(-4, math.log10(0.9))) if rng.random() < 0.5 else U(0.0, 0.9)
        b = R + f * (Rout - R)
    o = addf(c, scalef(D, e))
    d = addf(scalef(-sqrt30(D * D - b * b) / D, e), scalef(b / D, p))
    return o, d


def view_ground(c, R, kind):
    h = R * pow10(U(-6, -3))
    e = rand_unit()
    o = addf(c, scalef(R + h, e))
    if kind == "ground_zenith":
        return o, list(e)
    p = perp_unit(e)
    if kind == "ground_horizon":
        cs, sn = cos_sin_deg(U(-0.5, 2.0))
    else:
        sn = U(0.02, 1.0)
        cs = sqrt30(1 - sn * sn)
    return o, addf(scalef(cs, p), scalef(sn, e))


def view_inside(c, R, Rout):
    h = U(0.002, 0.99) * (Rout - R)
    e = rand_unit()
    return addf(c, scalef(R + h, e)), rand_unit()


def make_case(fam, view):
    m = make_model(fam)
    c, R, Rout = planet(m)
    if view in ("space_limb", "space_hit"):
        o, d = view_space(c, R, Rout, view == "space_hit")
    elif view.startswith("ground"):
        o, d = view_ground(c, R, view)
    else:
        o, d = view_inside(c, R, Rout)
    t = planet_hit(o, d, c, R)
    if view == "space_hit":
        assert t is not None
    if view == "space_limb":
        assert t is None
    return {"model": m, "origin": o, "direction": d, "t_end": t}


def identity_case(R, B, x):
    """The horizontal ray from the ground with A = 1 and tau = H x e^x K1(x)."""
    H = 1 / mpf(B)
    m = exp_radial(1.0, B, R, R + 100.0 / B)
    with mp.workdps(DPS):
        tau = H * x * mpmath.exp(x) * mpmath.besselk(1, x)
    return {"model": m, "origin": [0.0, 0.0, R], "direction": [1.0, 0.0, 0.0], "t_end": None}, tau


# ----------------------------------------------------------------------------------------


def fmt_tau(x):
    return jsonl.fmt(x)


def evaluate(job):
    fam, idx, view, case, exact = job
    q = to_q(case)
    R = Fr(planet(case["model"])[1])
    t0 = time.time()
    v1 = tau_primary(q, R)
    v2 = tau_check(q, R)
    res = {"tau": v1, "digits": agree_digits(v1, v2)}
    res["kappa"] = kappa(q, R) if v1 != 0 else 0.0
    res["time"] = time.time() - t0
    if exact is not None:
        res["identity_digits"] = agree_digits(v1, exact)
        res["tau"] = exact
    return res


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default=DEFAULT_OUT)
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--per-view", type=int, default=0, help="rays per view (testing only)")
    args = ap.parse_args()
    t0 = time.time()

    jobs = []
    for fam in FAMILIES:
        i = 0
        for view in VIEWS:
            for _ in range(args.per_view or VIEW_COUNTS[view]):
                jobs.append((fam, i, view, make_case(fam, view), None))
                i += 1
    with mp.workdps(DPS):
        for name, (R, B, x) in (("earth", (6360.0, 0.125, mpf(6360) / 8)),
                                ("chapter", (1.0, 200.0, mpf(200)))):
            case, tau = identity_case(R, B, x)
            jobs.append(("identity", name, "ground_horizontal", case, tau))

    if args.jobs > 1:
        import multiprocessing

        with multiprocessing.Pool(args.jobs) as pool:
            results = pool.map(evaluate, jobs, chunksize=4)
    else:
        results = [evaluate(j) for j in jobs]

    stats = {}
    bad = []
    with jsonl.Writer(args.out) as fh:
        for (fam, idx, view, case, exact), res in zip(jobs, results):
            st = stats.setdefault(fam, {"n": 0, "views": {}, "unbounded": 0, "zero": 0,
                                        "min_digits": math.inf, "tau_min": math.inf, "kappa": 0.0,
                                        "tau_max": 0.0, "time": 0.0})
            st["n"] += 1
            st["views"][view] = st["views"].get(view, 0) + 1
            st["unbounded"] += case["t_end"] is None
            st["zero"] += res["tau"] == 0
            st["min_digits"] = min(st["min_digits"], res["digits"])
            st["time"] += res["time"]
            st["kappa"] = max(st["kappa"], res["kappa"])
            kv = st.setdefault("kappa_views", {})
            kv[view] = max(kv.get(view, 0.0), res["kappa"] * EPS)
            if res["tau"] != 0:
                st["tau_min"] = min(st["tau_min"], float(res["tau"]))
                st["tau_max"] = max(st["tau_max"], float(res["tau"]))
            if res["digits"] < CHECK_DIGITS or res.get("identity_digits", math.inf) < CHECK_DIGITS:
                bad.append((fam, idx, view, case, res))
            line = {"name": f"{fam}/{idx}", "model": case["model"], "origin": case["origin"],
                    "direction": case["direction"], "t_end": case["t_end"],
                    "tau": fmt_tau(res["tau"])}
            fh.write(line)

    print(f"wrote {args.out} ({len(jobs)} lines, {os.path.getsize(args.out) / 1e3:.0f} kB)")
    print("family          lines  unbounded  zero   tau_min    tau_max    min_agree_digits  max_kappa*eps  cpu_s")
    for fam, st in stats.items():
        print(f"{fam:15s} {st['n']:5d} {st['unbounded']:10d} {st['zero']:5d}  {st['tau_min']:9.3e}"
              f"  {st['tau_max']:9.3e}  {st['min_digits']:16.1f}  {st['kappa'] * EPS:13.2e}  {st['time']:6.1f}")
    for fam, st in stats.items():
        print(f"  {fam}: views {st['views']}")
        print(f"  {fam}: max kappa*eps per view "
              + ", ".join(f"{k} {v:.1e}" for k, v in st["kappa_views"].items()))
    for (fam, idx, _, _, exact), res in zip(jobs, results):
        if exact is not None:
            print(f"  identity/{idx}: tau = {fmt_tau(exact)}; quadrature of the model agrees to "
                  f"{res['identity_digits']:.1f} digits (methods agree to {res['digits']:.1f})")
    worst = min(res["digits"] for res in results)
    print(f"cross-check (tanh-sinh in s vs Gauss-Legendre in t, {DPS} digits): {len(results)} "
          f"lines, worst agreement {worst:.1f} digits (required {CHECK_DIGITS})")
    print(f"runtime {time.time() - t0:.1f} s")
    for b in bad:
        print("FAILED", b, file=sys.stderr)
    if bad:
        sys.exit(1)


if __name__ == "__main__":
    main()
