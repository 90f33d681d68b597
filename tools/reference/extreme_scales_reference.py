"""High-precision densities and optical depths at extreme scales: A·e^(−X) where e^(−X)
alone over- or underflows in f64 while the product is an ordinary number.

Writes crates/aerial/tests/data/extreme_scales_reference.jsonl, one JSON object a line:

    {"name": ..., "check": "density", "model": {...}, "point": [x, y, z],
     "sigma": "<25 digits>", "kappa": K}
    {"name": ..., "check": "closed_form" | "bounded", "model": {...}, "origin": [...],
     "direction": [...], "t_end": T or null, "tau": "<25 digits>", "kappa": K}

sigma / tau are the exact values for the given doubles (directions and `up` normalised
exactly; at 80 digits the geometry's roundings are far below the 25 written), "inf" / "0" as in jsonl.fmt (values
beyond the f64 range are written as computed: parsed as f64 they become inf or 0).
kappa = sum_i |d ln f / d ln x_i| over the input doubles x_i, by finite differences at
80 digits (null where not computed: the radial exponential's tau, checked only by the
bounded method's certificate on T = e^(-tau)).

The cases: the reproducers of /work/reports/numcheck.md finding 2 (the mist, radial
exponential and Gaussian rows), and a sweep over densities A from 5e-324 to 1.7e308 with
points and rays placed so that sigma or tau lands near 1e-300, 1e-5, 1, 1e5 and 1e300.

Run:  python3 tools/reference/extreme_scales_reference.py [--out PATH]
Deterministic (no random numbers; inputs built with Python floats from fixed lists).
"""
import argparse
import math
import os
import sys

from mpmath import mp, mpf

import jsonl

DPS = 80
ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
DEFAULT_OUT = os.path.join(ROOT, "crates", "aerial", "tests", "data",
                           "extreme_scales_reference.jsonl")


def unit(v):
    q = [mpf(x) for x in v]
    n = mp.sqrt(mdot(q, q))
    return [x / n for x in q]


def mdot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


# ---------------------------------------------------------------------------------------
# Exact model values (inputs as a flat list of doubles so that kappa can perturb them).

def mist_params(m):
    return [m["density"], m["falloff"], *m.get("up", [0.0, 0.0, 1.0]), m.get("base", 0.0)]


def sigma(m, p):
    kind = m["kind"]
    P = [mpf(x) for x in p]
    A, B = mpf(m["density"]), mpf(m["falloff"])
    if kind == "exponential_mist":
        up = unit(m.get("up", [0.0, 0.0, 1.0]))
        h = mdot(up, P) - mpf(m.get("base", 0.0))
        return A * mp.exp(-B * h)
    c = [mpf(x) for x in m.get("center", [0.0, 0.0, 0.0])]
    r2 = sum((P[i] - c[i]) ** 2 for i in range(3))
    if kind == "gaussian_radial":
        return A * mp.exp(-B * r2)
    if kind == "exponential_radial":
        r = mp.sqrt(r2)
        if r > mpf(m["max_radius"]):
            return mpf(0)
        return A * mp.exp(-B * (r - mpf(m["radius"])))
    raise ValueError(kind)


def tau_mist(m, o, d, L):
    A, B = mpf(m["density"]), mpf(m["falloff"])
    up = unit(m.get("up", [0.0, 0.0, 1.0]))
    dn = unit(d)
    z = mdot(up, dn)
    h0 = mdot(up, [mpf(x) for x in o]) - mpf(m.get("base", 0.0))
    # In logarithms: A·e^(−B·h0) alone may be beyond even mpmath's comfort.
    if L is None:
        return A * mp.exp(-B * h0) / (B * z) if z > 0 else mp.inf
    L = mpf(L)
    if z == 0:
        return A * mp.exp(-B * h0) * L
    return A * mp.exp(-B * h0) * (-mp.expm1(-B * z * L)) / (B * z)


def radial_geom(m, o, d):
    c = [mpf(x) for x in m.get("center", [0.0, 0.0, 0.0])]
    v = [mpf(o[i]) - c[i] for i in range(3)]
    dn = unit(d)
    beta = mdot(v, dn)
    w = [v[i] - beta * dn[i] for i in range(3)]
    return beta, mdot(w, w)


def tau_gaussian(m, o, d, L):
    A, B = mpf(m["density"]), mpf(m["falloff"])
    beta, rc2 = radial_geom(m, o, d)
    k = mp.sqrt(B)
    xs = k * beta
    xe = mp.inf if L is None else k * (beta + mpf(L))
    with mp.workdps(mp.dps + 60):
        if xs >= 0:
            br = mp.erfc(xs) - (0 if xe == mp.inf else mp.erfc(xe))
        elif xe <= 0:
            br = mp.erfc(-xe) - mp.erfc(-xs)
        else:
            br = mp.erf(xe) + mp.erf(-xs)
    return A * mp.sqrt(mp.pi) / (2 * k) * mp.exp(-B * rc2) * br


def tau_exp_radial(m, o, d, L):
    A, B, R = mpf(m["density"]), mpf(m["falloff"]), mpf(m["radius"])
    rmax = mpf(m["max_radius"])
    beta, rc2 = radial_geom(m, o, d)
    if rc2 >= rmax ** 2:
        return mpf(0)
    smax = mp.sqrt(rmax ** 2 - rc2)
    a = max(beta, -smax)
    b = smax if L is None else min(beta + mpf(L), smax)
    if not a < b:
        return mpf(0)
    f = lambda s: mp.exp(-B * (mp.sqrt(s * s + rc2) - R))
    pts = sorted(set([a, b] + ([mpf(0)] if a < 0 < b else [])))
    # split further at points 2^j/B apart in rho around the closest approach
    extra = []
    for j in range(-8, 14):
        s = mpf(2) ** j / B
        for t in (s, -s):
            if a < t < b:
                extra.append(t)
    pts = sorted(set(pts + extra))
    total = mpf(0)
    for i in range(len(pts) - 1):
        total += mp.quad(f, [pts[i], pts[i + 1]])
    return A * total


def tau(m, o, d, L):
    kind = m["kind"]
    if kind == "exponential_mist":
        return tau_mist(m, o, d, L)
    if kind == "gaussian_radial":
        return tau_gaussian(m, o, d, L)
    if kind == "exponential_radial":
        return tau_exp_radial(m, o, d, L)
    raise ValueError(kind)


# ---------------------------------------------------------------------------------------
# Condition numbers by finite differences over every input double.

def _slots(obj):
    """Paths to every float inside obj (lists and dicts)."""
    out = []
    if isinstance(obj, float):
        return [()]
    if isinstance(obj, list):
        for i, x in enumerate(obj):
            out += [(i,) + s for s in _slots(x)]
    if isinstance(obj, dict):
        for k, x in obj.items():
            if k != "kind":
                out += [(k,) + s for s in _slots(x)]
    return out


def _get(obj, path):
    for p in path:
        obj = obj[p]
    return obj


def _perturbed(obj, path, factor):
    """A deep copy of obj with the float at path multiplied by factor (as an mpf)."""
    if not path:
        return obj * factor
    if isinstance(obj, list):
        return [(_perturbed(x, path[1:], factor) if i == path[0] else x) for i, x in enumerate(obj)]
    return {k: (_perturbed(x, path[1:], factor) if k == path[0] else x) for k, x in obj.items()}


def kappa(f, args):
    """sum_i |d ln f / d ln x_i| for f(*args), args a list of JSON-like inputs."""
    base = f(*args)
    if base == 0 or mp.isinf(base):
        return None
    h = mpf(10) ** -30
    total = mpf(0)
    for ai, a in enumerate(args):
        for path in _slots(a):
            if _get(a, path) == 0.0:
                continue
            moved = list(args)
            moved[ai] = _perturbed(a, path, 1 + h)
            total += abs((mp.log(f(*moved)) - mp.log(base)) / h)
    return float(total)


# ---------------------------------------------------------------------------------------
# Cases.

def report_cases():
    """numcheck.md finding 2 (the profile's row is a construction error now: in the test)."""
    c = []
    c.append(("report/mist_tiny_below", "bounded",
              {"kind": "exponential_mist", "density": 1e-310, "falloff": 1.0},
              [0.0, 0.0, -714.0], [0.0, 1.0, 0.0], 1.0))
    c.append(("report/mist_huge_above", "bounded",
              {"kind": "exponential_mist", "density": 1e300, "falloff": 1.0},
              [0.0, 0.0, 800.0], [0.0, 1.0, 0.0], 1e47))
    c.append(("report/radial_tiny_deep", "bounded",
              {"kind": "exponential_radial", "density": 1e-310, "falloff": 1.0,
               "radius": 714.0, "max_radius": 800.0},
              [0.0, 0.0, 0.5], [1.0, 0.0, 0.0], 1.0))
    c.append(("report/mist_closed_long", "closed_form",
              {"kind": "exponential_mist", "density": 2.8962050394692837e-144,
               "falloff": 0.001942889263013903,
               "up": [-0.3737134601305066, 2.2911010806326026, -4.323573553344641],
               "base": 84.46675569467084},
              [974.2150487978956, -5998.820854017629, 9736.41793377275],
              [0.8374973461112116, -0.016001493673717976, 0.5462070554806918],
              651572.7744336459))
    c.append(("report/mist_closed_short", "closed_form",
              {"kind": "exponential_mist", "density": 0.9653168087636302,
               "falloff": 31.06714652123537,
               "up": [-0.09036116394493679, -0.1783763270230915, 1.5187470102521508],
               "base": 3.0393676193653913},
              [-53.74247672272144, -228.08382771343096, -50.43415955668752],
              [0.03551487540918194, 0.9922994717134023, 0.11866108065399072],
              1.1934298629144204e-11))
    c.append(("report/gaussian_unbounded", "closed_form",
              {"kind": "gaussian_radial", "density": 3.686748499303234e+264,
               "falloff": 0.025144615675816263,
               "center": [3.6158861225804646, 4.236592791254665, -2.011346559093022]},
              [-41.90865251755555, -13.534127111640611, -178.1713230856531],
              [0.7266795489769512, -0.03682411878162484, -0.6859889338572537], None))
    c.append(("report/gaussian_short", "closed_form",
              {"kind": "gaussian_radial", "density": 1.7619055246427603e+72,
               "falloff": 0.08612849265197785,
               "center": [4.049834264899337, 1.9712077747374233, 4.063227637823042]},
              [33.09086595961506, -71.1209943387114, 61.19913506795028],
              [-29.321459557002406, 61.684581044253605, -71.58678897771146],
              7.885728617378977e-09))
    c.append(("report/gaussian_subnormal_lead", "closed_form",
              {"kind": "gaussian_radial", "density": 1.2811704387816164e+200,
               "falloff": 0.00440139577359084,
               "center": [0.9977120518838394, -0.9765795156344996, 4.191124009740113]},
              [-331.39122298236873, 119.44862759198593, 200.00968643433043],
              [0.025160421916169837, -0.4806205276800465, 0.8765676594202835],
              85113.68340161866))
    c.append(("report/gaussian_huge_scale", "closed_form",
              {"kind": "gaussian_radial", "density": 1e308, "falloff": 1e-300,
               "center": [0.0, 0.0, 0.0]},
              [-1e160, 3.3e151, 0.0], [1.0, 0.0, 0.0], None))
    c.append(("report/gaussian_huge_scale_bounded", "bounded",
              {"kind": "gaussian_radial", "density": 1e308, "falloff": 1e-300,
               "center": [0.0, 0.0, 0.0]},
              [-1e160, 3.3e151, 0.0], [1.0, 0.0, 0.0], None))
    return c


DENSITIES = [5e-324, 1e-320, 1e-310, 1e-300, 1e-200, 1e200, 1e300, 1.7e308]
TARGETS = [1e-300, 1e-5, 1.0, 1e5, 1e300]


def sweep_density_cases():
    out = []
    for A in DENSITIES:
        for B in [1.0, 1e-3, 37.5]:
            for s in TARGETS:
                # mist: h with A·e^(−B·h) = s
                h = (math.log(A) - math.log(s)) / B
                if abs(h) < 700.0 / B:
                    continue  # e^(−B·h) in range: nothing extreme here
                out.append((f"mist/A{A:g}/B{B:g}/s{s:g}",
                            {"kind": "exponential_mist", "density": A, "falloff": B},
                            [0.25, -3.0, h]))
                # radial exponential about R: r = R + h, inside [0, max_radius]
                R = max(1.0, -h + 1.0) if h < 0 else 1.0
                r = R + h
                out.append((f"radial/A{A:g}/B{B:g}/s{s:g}",
                            {"kind": "exponential_radial", "density": A, "falloff": B,
                             "radius": R, "max_radius": max(R, r) + 10.0},
                            [0.0, r, 0.0]))
            # Gaussian: only a huge A falls off into e^(−B·r²) underflow with σ normal.
            for s in TARGETS:
                if A < 1e200:
                    continue
                r2 = (math.log(A) - math.log(s)) / B
                if r2 * B < 709.0:
                    continue
                out.append((f"gaussian/A{A:g}/B{B:g}/s{s:g}",
                            {"kind": "gaussian_radial", "density": A, "falloff": B},
                            [math.sqrt(r2) * 0.6, math.sqrt(r2) * 0.8, 0.0]))
    return out


def sweep_tau_cases():
    out = []
    # Mist: level, upward, downward, short and unbounded rays from heights where σ is
    # ordinary but e^(−B·h) is not.
    for A in [5e-324, 1e-310, 1e-250, 1e250, 1e300, 1.7e308]:
        for B in [1.0, 0.01]:
            h = math.log(A) / B  # σ(h) = 1
            m = {"kind": "exponential_mist", "density": A, "falloff": B}
            o = [1.0, 2.0, h]
            for dname, d in [("level", [0.0, 1.0, 0.0]), ("up", [0.6, 0.0, 0.8]),
                             ("down", [0.6, 0.0, -0.8]), ("grazing", [1.0, 0.0, 1e-9])]:
                for L in [1e-11, 1.0, 30.0 / B, None]:
                    if L is None and dname in ("level", "down"):
                        continue
                    out.append((f"mist/A{A:g}/B{B:g}/{dname}/L{L}", "closed_form", m, o, d, L))
    # Unbounded upward with B·z_d below the range: tau = σ/(B·z_d) ordinary.
    out.append(("mist/unbounded_tiny_slope", "closed_form",
                {"kind": "exponential_mist", "density": 1e-300, "falloff": 1e-200},
                [0.0, 0.0, 0.0], [1.0, 0.0, 1e-200], None))
    out.append(("mist/unbounded_underflowing_sigma", "closed_form",
                {"kind": "exponential_mist", "density": 1.0, "falloff": 1e-10},
                [0.0, 0.0, 1e13], [1.0, 0.0, 1e-290], None))
    # Gaussian: huge A, rays whose closest approach is far out (e^(−B·r_c²) underflows),
    # crossing whole, ending before the closest approach, and short.
    for A, B in [(1e300, 1.0), (1.7e308, 1e-4), (1e250, 1e6), (1e308, 1e-300)]:
        k = math.sqrt(B)
        m = {"kind": "gaussian_radial", "density": A, "falloff": B}
        for target_ln in [-5.0, 0.0, 300.0]:
            # B·r_c² = ln(A/√B) − target: lead underflows, τ ≈ e^target
            x2 = math.log(A) - 0.5 * math.log(B) - target_ln
            if x2 < 709.0:
                continue
            rc = math.sqrt(x2 / B)
            w = 12.0 / k
            o = [-w, rc, 0.0]
            d = [1.0, 0.0, 0.0]
            tag = f"gaussian/A{A:g}/B{B:g}/t{target_ln:g}"
            out.append((tag + "/whole", "closed_form", m, o, d, None))
            out.append((tag + "/through", "closed_form", m, o, d, w + 0.3 / k))
            out.append((tag + "/before", "closed_form", m, o, d, w - 0.7 / k))
            out.append((tag + "/short", "closed_form", m, o, d, 1e-3 / k))
            out.append((tag + "/bounded", "bounded", m, o, d, None))
    # Radial exponential (bounded only): a tiny A deep inside, a huge A far out.
    for A, R, r0 in [(1e-310, 714.0, 0.5), (1e-300, 700.0, 3.0), (1e300, 1.0, 690.5)]:
        m = {"kind": "exponential_radial", "density": A, "falloff": 1.0, "radius": R,
             "max_radius": max(R, r0) + 200.0}
        out.append((f"radial/A{A:g}/R{R:g}/r{r0:g}", "bounded", m, [0.0, r0, 0.0],
                    [1.0, 0.0, 0.0], 2.0))
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default=DEFAULT_OUT)
    args = ap.parse_args()
    mp.dps = DPS
    n = 0
    with jsonl.Writer(args.out) as w:
        for name, m, p in sweep_density_cases():
            s = sigma(m, p)
            w.write({"name": name, "check": "density", "model": m, "point": p,
                     "sigma": jsonl.fmt(s), "kappa": kappa(sigma, [m, p])})
        for name, check, m, o, d, L in report_cases() + sweep_tau_cases():
            t = tau(m, o, d, L)
            if m["kind"] == "exponential_radial":
                k = None
            else:
                k = kappa(lambda m_, o_, d_: tau(m_, o_, d_, L), [m, o, d])
                if L is not None and k is not None:
                    # t_end is an input double too
                    t2 = tau(m, o, d, mpf(L) * (1 + mpf(10) ** -30))
                    k += float(abs((mp.log(t2) - mp.log(t)) * mpf(10) ** 30))
            w.write({"name": name, "check": check, "model": m, "origin": o, "direction": d,
                     "t_end": L, "tau": jsonl.fmt(t), "kappa": k})
        n = w.count
    print(f"{n} cases -> {args.out}", file=sys.stderr)


if __name__ == "__main__":
    main()
