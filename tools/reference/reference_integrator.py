"""mpmath optical depths for the `reference` integrator's test
(crates/aerial/tests/reference_integrator.rs), written to
crates/aerial/tests/data/reference_integrator.jsonl.

    python3 tools/reference/reference_integrator.py

Each line: a query (model, origin, direction, t_end: null for unbounded), its τ from the
exact doubles (numcheck_truth.py: closed forms for the mist, Gaussian and profile, mp.quad
split at 2^k/B in ρ for the radial exponential) as a string, and kappa, the inputs'
condition number Σᵢ |∂ln τ/∂ln xᵢ| over every input double xᵢ (central differences at
high precision), which bounds what the inputs' own rounding moves τ by (κ·2⁻⁵³).

Families:
- `a/…`   all the air within a few scale lengths of one end (or small inside) of a long
          segment, which a rule on the whole missed (τ = 0 or only the background);
- `b/…`   the queries of the independent check on which `reference` ran to its
          evaluation budget, or converged falsely, at rel_tol 1e−12
          (reference_integrator_cases.json);
- `c/…`   short segments far from a radial centre (or from a mist's origin), whose
          fold coordinate t + β rounded the length away;
- `random/…` the check's random hard geometries (numcheck_queries.py), seed 7.
"""
import json
import math
import os
import random
import sys

import mpmath as mp
from mpmath import mpf

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from jsonl import Writer, fmt  # noqa: E402
import numcheck_queries as gen  # noqa: E402
from numcheck_truth import tau_query  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
OUT = os.path.join(HERE, "..", "..", "crates", "aerial", "tests", "data",
                   "reference_integrator.jsonl")


def truth(q):
    slow = "exponential_radial" in json.dumps(q["model"])
    mp.mp.dps = 40 if slow else 60
    return tau_query(q)


def paths(x, prefix=()):
    """Paths to every float inside a query's model and geometry."""
    if isinstance(x, float) or (isinstance(x, int) and not isinstance(x, bool)):
        yield prefix
    elif isinstance(x, list):
        for i, y in enumerate(x):
            yield from paths(y, prefix + (i,))
    elif isinstance(x, dict):
        for k, y in x.items():
            if k != "kind":
                yield from paths(y, prefix + (k,))


def get(x, path):
    for p in path:
        x = x[p]
    return x


def put(x, path, value):
    for p in path[:-1]:
        x = x[p]
    x[path[-1]] = value


def kappa(q, tau):
    if tau == 0 or tau == mp.inf:
        return 0.0
    slow = "exponential_radial" in json.dumps(q["model"])
    h = mpf(10) ** (-12 if slow else -20)
    total = mpf(0)
    base = {k: q[k] for k in ("model", "origin", "direction", "t_end")}
    for path in paths(base):
        x = get(base, path)
        if x == 0:
            continue
        vals = []
        for sgn in (1, -1):
            q2 = json.loads(json.dumps(base))
            put(q2, path, mpf(x) * (1 + sgn * h))
            mp.mp.dps = 40 if slow else 60
            vals.append(tau_query(q2))
        if mp.inf in vals:
            continue
        total += abs((vals[0] - vals[1]) / (2 * h * tau))
    # (τ beyond the f64 range: no f64 answer but +∞ is asked for.)
    return float(total) if math.isfinite(float(total)) else 0.0


def family_a():
    out = []
    mist = {"kind": "exponential_mist", "density": 0.5, "falloff": 1.0}
    for t in (1e3, 1e6, 1e12, 1e100, 1e300):
        out.append({"model": mist, "origin": [0.0, 0.0, 0.0], "direction": [0.0, 0.8, 0.6],
                    "t_end": t})
        # Straight down to the base plane: the air at the far end.
        out.append({"model": mist, "origin": [0.0, 0.0, t], "direction": [0.0, 0.0, -1.0],
                    "t_end": t})
    out.append({"model": {"kind": "sum", "layers": [
        {"kind": "homogeneous", "density": 1e-3}, mist]},
        "origin": [0.0, 0.0, 0.0], "direction": [0.0, 0.8, 0.6], "t_end": 1e4})
    out.append({"model": {"kind": "exponential_mist", "density": 0.1389705460764684,
                          "falloff": 3.068365365477646,
                          "up": [0.10791898304138701, -0.5915899534181722, 0.16528457890747353],
                          "base": -22.474555781536623},
                "origin": [16.804557947620403, 23.112935177455867, -33.77024644916649],
                "direction": [0.03840981262745512, -4.9805516750815055, -0.9218723335956998],
                "t_end": 325906.4292835062})
    # A narrow Gaussian passed closely in the middle of a long segment, and far from it.
    for b, rc, t in ((1e4, 1e-3, 1e6), (1.0, 0.3, 1e9), (1e8, 0.0, 1e5), (1e2, 2.0, 1e300)):
        out.append({"model": {"kind": "gaussian_radial", "density": 1.0, "falloff": b},
                    "origin": [-t / 3, rc, 0.0], "direction": [1.0, 0.0, 0.0], "t_end": t})
    # A thin radial exponential shell (H = 1e-3 at R = 1, support to 1e6) from far out.
    for rc in (0.0, 0.5, 0.999, 1.0005):
        out.append({"model": {"kind": "exponential_radial", "density": 1.0, "falloff": 1e3,
                              "radius": 1.0, "max_radius": 1e6},
                    "origin": [-1e5, rc, 0.0], "direction": [1.0, 0.0, 0.0], "t_end": 3e5})
    # A small profile inside a long segment.
    out.append({"model": {"kind": "radial_profile", "radii": [1e-3, 2e-3], "densities": [5.0, 0.0]},
                "origin": [-1e6, 1e-4, 0.0], "direction": [1.0, 0.0, 0.0], "t_end": 2e6})
    return out


def family_c():
    out = []
    d = [1.0, 1.0, 0.3]
    for t in (1e-12, 1e-10, 1e-8, 1e-5):
        out.append({"model": {"kind": "exponential_radial", "density": 1.0, "falloff": 1.0,
                              "radius": 1000.0},
                    "origin": [1001.0, 0.0, 0.0], "direction": d, "t_end": t})
        out.append({"model": {"kind": "gaussian_radial", "density": 1.0, "falloff": 1e-4},
                    "origin": [100.0, 0.0, 0.0], "direction": d, "t_end": t})
        out.append({"model": {"kind": "radial_profile", "radii": [1000.0, 2000.0],
                              "densities": [1.0, 0.5]},
                    "origin": [1500.0, 0.0, 0.0], "direction": [0.0, 1.0, 0.3], "t_end": t})
        out.append({"model": {"kind": "exponential_mist", "density": 1.0, "falloff": 1e-2},
                    "origin": [3000.0, -2000.0, 50.0], "direction": d, "t_end": t})
        # Earth-like: 6360 km, H = 8 km, from 1 km up, grazing.
        out.append({"model": {"kind": "exponential_radial", "density": 1.0, "falloff": 0.125,
                              "radius": 6360.0, "max_radius": 6420.0},
                    "origin": [0.0, 6361.0, 0.0], "direction": [1.0, 1e-3, 0.0], "t_end": t})
    return out


def cases_of(families):
    cases = []
    if "a" in families:
        for i, q in enumerate(family_a()):
            cases.append(("a/%d" % i, q))
    for i, q in enumerate([] if "b" not in families else json.load(open(os.path.join(HERE, "reference_integrator_cases.json")))):
        cases.append(("b/%d" % i, q))
    for i, q in enumerate(family_c() if "c" in families else []):
        cases.append(("c/%d" % i, q))
    r = random.Random(7)
    kinds = sorted(gen.GENERATORS)
    for i in range(240 if "random" in families else 0):
        kind = kinds[i % len(kinds)]
        cases.append(("random/%s/%d" % (kind, i), gen.GENERATORS[kind](r)))
    return cases


def main(families=("a", "b", "c", "random"), out=OUT):
    """Writes the cases of `families` to `out`."""
    with Writer(out) as w:
        for name, q in cases_of(families):
            tau = truth(q)
            w.write({"name": name, "model": q["model"], "origin": q["origin"],
                     "direction": q["direction"], "t_end": q["t_end"], "tau": fmt(tau),
                     "kappa": kappa(q, tau)})
            print(name, mp.nstr(tau, 12), file=sys.stderr)
    print(w.count, "cases ->", out)


if __name__ == "__main__":
    main()
