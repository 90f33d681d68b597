"""High-precision reference optical depths for the closed-form density models.

Writes crates/aerial/tests/data/closed_form_reference.jsonl: one JSON object per line,

    {"name": "<family>/<index>", "model": {...}, "origin": [x, y, z],
     "direction": [x, y, z], "t_end": T or null, "tau": "<25 significant digits>"}

where tau is the optical depth tau = integral_0^T sigma(o + t*dhat) dt ("inf" for an
infinite depth, "0" for an exact zero).  The families are the model kinds
homogeneous, exponential_mist, gaussian_radial and sum.  Every input double is written
with repr() and so round-trips exactly; the reference treats those doubles as exact
rationals (dot products are formed exactly with fractions.Fraction) and normalises the
direction d and the mist's `up` exactly in mpmath.  Values below 1e-300 (some far below
the f64 range) and above f64::MAX (long descending mist rays) are written as computed;
parsed as f64 they become 0 and inf.

Run:  python3 tools/reference/closed_form_reference.py [--out PATH] [--jobs N]
Deterministic: a fixed seed drives Python's Mersenne Twister through random() only,
and every transcendental used to build inputs goes through mpmath, so the file does not
depend on the platform's libm (--jobs does not change the output).  About 1-2 minutes on
one core.  Random input doubles are rounded to 7-9 significant decimals before use (they
are still exact doubles; this only keeps the file near 3 MB).

Formulas (dhat = d/|d|, T = t_end, all evaluated at >= 60 digits):
  homogeneous      sigma = A.  tau = A*T;  T = inf: inf if A > 0, 0 if A = 0.
  exponential_mist sigma = A*exp(-B*(uhat.x - b)), uhat = up/|up| (default up [0,0,1],
                   base b default 0).  h0 = uhat.o - b, z = uhat.dhat, u = B*z*T:
                   tau = A*exp(-B*h0) * T * (-expm1(-u))/u   (A*exp(-B*h0)*T if u = 0);
                   T = inf: A*exp(-B*h0)/(B*z) if z > 0, else inf (0 if A = 0).
  gaussian_radial  sigma = A*exp(-B*|x - c|^2).  v = o - c, beta = dhat.v,
                   rc^2 = (|v|^2 |d|^2 - (v.d)^2)/|d|^2 (an exact rational),
                   x0 = sqrt(B)*beta, x1 = sqrt(B)*(T + beta):
                   tau = A*sqrt(pi)/(2*sqrt(B)) * exp(-B*rc^2) * D,
                   D = erf(x1) - erf(x0), evaluated without cancellation as
                       erfc(x0) - erfc(x1)    if 0 <= x0 < x1   (outward, same side)
                       erfc(-x1) - erfc(-x0)  if x0 < x1 <= 0   (inward, same side)
                       erf(x1) + erf(-x0)     if x0 < 0 < x1    (crossing)
                       erfc(x0)               if T = inf,
                   with the working precision raised by the number of digits the
                   erfc difference cancels (tiny intervals far from the centre).
  sum              tau = sum of the layers' tau (inf if any is inf).

Checks (the script asserts them and prints a summary):
  * every value is computed twice, at 60 and at 100 digits (each with the adaptive
    precision above); they must agree to >= 40 significant digits, so the written
    25-digit value is correctly rounded;
  * >= 300 finite cases across the families are recomputed independently by
    mpmath.quad of sigma(o + t*dhat) (split around the maximum of the integrand at
    geometrically growing distances) and must agree to >= 20 digits;
  * conditioning: kappa = sum_i |d ln tau / d ln x_i| over the input doubles x_i (the
    error a backward-stable f64 evaluation cannot avoid is ~kappa * 2^-53).  Cases with
    kappa*2^-53 > KAPPA_EPS_MAX (ill-posed at 1e-12 in f64, e.g. near-horizontal rays
    against a tilted `up`) are not written, nor unbounded rays whose sign of up.d (inf
    or finite) is below f64 resolution (`level_sign_unresolved`); the summary counts them.
"""
import argparse
import copy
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

SEED = 20250613
P_LO, P_HI = 60, 100  # the two working precisions (decimal digits)
AGREE_DIGITS = 40  # required agreement between them
QUAD_DPS = 45
QUAD_DIGITS = 20  # required agreement of the quadrature cross-check
QUAD_PER_FAMILY = 100  # random finite cases per family checked by quadrature
N_RANDOM = {"homogeneous": 2500, "exponential_mist": 2560, "gaussian_radial": 2580, "sum": 2530}
SIG = 7  # significant digits kept in random input doubles (keeps the file small)
SIG_POS = 9  # ... in constructed origins, centres and bases
KAPPA_EPS_MAX = 3e-13  # drop cases whose f64 conditioning alone exceeds this
EPS = 2.0**-53
DBL_MAX = sys.float_info.max
FAMILIES = ["homogeneous", "exponential_mist", "gaussian_radial", "sum"]

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
DEFAULT_OUT = os.path.join(ROOT, "crates", "aerial", "tests", "data", "closed_form_reference.jsonl")

# ----------------------------------------------------------------------------------------
# Deterministic sampling helpers (random() only; transcendental functions via mpmath).

rng = random.Random(SEED)


def rnd():
    return rng.random()


def U(a, b):
    return a + (b - a) * rnd()


def coin(p):
    return rnd() < p


def pick(seq):
    return seq[min(int(rnd() * len(seq)), len(seq) - 1)]


def pow10(e):
    with mp.workdps(30):
        return float(mpmath.power(10, mpf(e)))


def log10f(x):
    with mp.workdps(30):
        return float(mpmath.log10(mpf(x)))


def sqrtf(x):
    return math.sqrt(x)  # IEEE correctly rounded


def short(x, sig=SIG):
    """x rounded to `sig` significant decimal digits (still a double; shorter repr)."""
    if x == 0.0 or not math.isfinite(x):
        return x
    return float(f"{x:.{sig}g}")


def vshort(v, sig=SIG):
    return [short(x, sig) for x in v]


def dotf(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def crossf(a, b):
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def scalef(s, v):
    return [s * x for x in v]


def addf(a, b):
    return [x + y for x, y in zip(a, b)]


def normf(v):
    n = sqrtf(dotf(v, v))
    return [x / n for x in v]


def rand_unit():
    while True:
        v = [U(-1, 1), U(-1, 1), U(-1, 1)]
        r2 = dotf(v, v)
        if 1e-4 < r2 <= 1.0:
            return normf(v)


def perp_unit(e):
    while True:
        w = rand_unit()
        p = addf(w, scalef(-dotf(w, e), e))
        if dotf(p, p) > 1e-4:
            return normf(p)


def dir_scale():
    r = rnd()
    if r < 0.25:
        return 1.0
    if r < 0.92:
        return pow10(U(-2, 2))
    return pow10(U(-8, 8))


def sample_t(L):
    """t_end: 0, 1e-12 L, log-uniform in [1e-12 L, 1e6 L], or unbounded."""
    r = rnd()
    if r < 0.06:
        return 0.0
    if r < 0.12:
        return short(1e-12 * L)
    if r < 0.75:
        return short(L * pow10(U(-12, 6)))
    return None


def rand_density():
    return short(pow10(U(-3, 3)))


def rand_falloff():
    return short(pow10(U(-3, 5)))


# ----------------------------------------------------------------------------------------
# Exact evaluation.  Cases are converted to nested structures of Fractions.


Z_UP = [Fr(0), Fr(0), Fr(1)]


class Cancelled(Exception):
    """The erfc difference cancelled more digits than the working precision allows."""

    def __init__(self, need):
        self.need = need


def tau_homogeneous(m, o, d, t):
    A = m["density"]
    if t is None:
        return mpf(0) if A == 0 else mpmath.inf
    return M(A * t)


def tau_mist(m, o, d, t):
    A, B = m["density"], m["falloff"]
    up = m.get("up", Z_UP)
    base = m.get("base", Fr(0))
    if A == 0 or t == 0:
        return mpf(0)
    ud = qdot(up, d)
    nu = mpmath.sqrt(M(qdot(up, up)))
    h0 = M(qdot(up, o)) / nu - M(base)
    z = M(ud) / (nu * mpmath.sqrt(M(qdot(d, d))))  # exactly 0 iff up.d == 0
    Bm = M(B)
    pref = M(A) * mpmath.exp(-Bm * h0)
    if t is None:
        return pref / (Bm * z) if ud > 0 else mpmath.inf
    u = Bm * z * M(t)
    if u == 0:
        return pref * M(t)
    return pref * M(t) * (-mpmath.expm1(-u)) / u


def erf_diff(x0, x1):
    """erf(x1) - erf(x0) for x0 <= x1 (x1 may be +inf) without catastrophic cancellation.

    Raises Cancelled if more than (precision - 40) digits cancel."""
    if x1 == mpmath.inf:
        return mpmath.erfc(x0)
    if x0 < 0 < x1:
        return mpmath.erf(x1) + mpmath.erf(-x0)
    if x0 >= 0:
        big, small = mpmath.erfc(x0), mpmath.erfc(x1)
    else:
        big, small = mpmath.erfc(-x1), mpmath.erfc(-x0)
    diff = big - small
    if big == 0:
        return diff
    if diff <= 0:
        raise Cancelled(mp.dps)
    lost = float(mpmath.log10(big / diff))
    if lost > mp.dps - 40:
        raise Cancelled(int(lost) + 1)
    return diff


def tau_gauss(m, o, d, t):
    A, B = m["density"], m["falloff"]
    c = m.get("center", [Fr(0)] * 3)
    if A == 0 or t == 0:
        return mpf(0)
    v = [o[i] - c[i] for i in range(3)]
    vv, vd, dd = qdot(v, v), qdot(v, d), qdot(d, d)
    rc2 = M((vv * dd - vd * vd) / dd)
    beta = M(vd) / mpmath.sqrt(M(dd))
    sB = mpmath.sqrt(M(B))
    x0 = sB * beta
    x1 = mpmath.inf if t is None else sB * (M(t) + beta)
    D = erf_diff(x0, x1)
    return M(A) * mpmath.sqrt(mpmath.pi) / (2 * sB) * mpmath.exp(-M(B) * rc2) * D


def tau_model(m, o, d, t):
    k = m["kind"]
    if k == "homogeneous":
        return tau_homogeneous(m, o, d, t)
    if k == "exponential_mist":
        return tau_mist(m, o, d, t)
    if k == "gaussian_radial":
        return tau_gauss(m, o, d, t)
    if k == "sum":
        total = mpf(0)
        for layer in m["layers"]:
            total += tau_model(layer, o, d, t)
        return total
    raise ValueError(k)


RAISED = [0]  # how often tau_at had to raise the precision (per process)


def tau_at(q, dps):
    """tau of a rational case at `dps` digits, raising the precision when cancelling."""
    while True:
        try:
            with mp.workdps(dps):
                return +tau_model(q["model"], q["origin"], q["direction"], q["t_end"])
        except Cancelled as c:
            RAISED[0] += 1
            dps += c.need + 20


# ----------------------------------------------------------------------------------------
# Independent check by quadrature of sigma along the ray.


def sigma_and_points(m, o, dh, T):
    """sigma(t) for one layer and break points for the quadrature in (0, T)."""
    k = m["kind"]
    A, pts = M(m["density"]), []
    if k == "homogeneous":
        return (lambda t: A), pts
    B = M(m["falloff"])
    if k == "exponential_mist":
        up = [M(x) for x in m.get("up", Z_UP)]
        nu = mpmath.sqrt(sum(x * x for x in up))
        uh = [x / nu for x in up]
        b = M(m.get("base", Fr(0)))

        def s(t):
            x = [o[i] + t * dh[i] for i in range(3)]
            return A * mpmath.exp(-B * (uh[0] * x[0] + uh[1] * x[1] + uh[2] * x[2] - b))

        lam = B * sum(uh[i] * dh[i] for i in range(3))
        if lam != 0:
            tm, w = (mpf(0) if lam > 0 else T), 1 / abs(lam)  # the maximum is at an end
            for j in range(-3, 10):
                pts += [tm + w * 2**j, tm - w * 2**j]
        return s, pts
    c = [M(x) for x in m.get("center", [Fr(0)] * 3)]

    def s(t):
        r2 = sum((o[i] + t * dh[i] - c[i]) ** 2 for i in range(3))
        return A * mpmath.exp(-B * r2)

    ts = -sum(dh[i] * (o[i] - c[i]) for i in range(3))  # closest approach
    L = 1 / mpmath.sqrt(B)
    tm = min(max(ts, mpf(0)), T)
    off = abs(tm - ts)
    w = min(L, 1 / (2 * B * off)) / 4 if off > 0 else L / 4
    pts.append(tm)
    for j in range(0, 80):
        dt = w * 2**j
        pts += [tm + dt, tm - dt]
        if B * ((off + dt) ** 2 - off**2) > 400:
            break
    return s, pts


def tau_quad(q):
    with mp.workdps(QUAD_DPS):
        m, T = q["model"], M(q["t_end"])
        o = [M(x) for x in q["origin"]]
        d = [M(x) for x in q["direction"]]
        nd = mpmath.sqrt(sum(x * x for x in d))
        dh = [x / nd for x in d]
        layers = m["layers"] if m["kind"] == "sum" else [m]
        sig, pts = [], [mpf(0), T]
        for layer in layers:
            s, p = sigma_and_points(layer, o, dh, T)
            sig.append(s)
            pts += [x for x in p if 0 < x < T]
        pts = sorted(set(pts))
        # mpmath.quad stops on an *absolute* error estimate, so integrate on [0, 1] a
        # function scaled to max 1 (the maximum of each layer's sigma is at a break point).
        S = max(sum(s(t) for s in sig) for t in pts)
        f = lambda x: sum(s(T * x) for s in sig) / S
        xs = [p / T for p in pts]
        try:
            r = mpmath.quad(f, xs)
        except ZeroDivisionError:  # mpmath's error estimate divides by log10|difference|
            r = mpmath.quad(f, xs, method="gauss-legendre")
        return r * S * T


# ----------------------------------------------------------------------------------------
# Conditioning: kappa = sum_i |d ln tau / d ln x_i| over the input doubles.

DELTA = Fr(1, 10**22)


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


def kappa(q, tau):
    total = mpf(0)
    for path in leaves(q):
        p = copy.deepcopy(q)
        node = p
        for key in path[:-1]:
            node = node[key]
        node[path[-1]] *= 1 + DELTA
        with mp.workdps(P_LO):
            tp = tau_at(p, P_LO)
            if mpmath.isinf(tp):
                return math.inf
            total += abs(tp / tau - 1) / M(DELTA)
    return float(total)


# ----------------------------------------------------------------------------------------
# Case generators.  Each returns (category, model, origin, direction, t_end).


def up_vector(up):
    return up if up is not None else [0.0, 0.0, 1.0]


def gen_up():
    r = rnd()
    if r < 0.30:
        return None  # field omitted: default [0, 0, 1]
    if r < 0.40:
        return [0.0, 0.0, 1.0]
    if r < 0.55:
        v = [0.0, 0.0, 0.0]
        v[int(rnd() * 3)] = pick([1.0, -1.0]) * short(pow10(U(-1, 1)))
        return v
    return vshort(scalef(pow10(U(-1, 1)), rand_unit()))


def axis_of(up):
    """(index, sign) if `up` is along a coordinate axis, else None."""
    nz = [i for i in range(3) if up[i] != 0.0]
    if len(nz) == 1:
        return nz[0], (1.0 if up[nz[0]] > 0 else -1.0)
    return None


def gen_alt(L):
    r = rnd()
    if r < 0.10:
        return 0.0
    if r < 0.60:
        return U(-5, 50) * L
    if r < 0.80:
        return pow10(U(-6, log10f(50))) * L
    if r < 0.92:
        return -pow10(U(-6, log10f(5))) * L
    return pick([-5.0, 50.0, -4.999, 49.99]) * L


def mist_origin(up, base, h, L, spread=20.0):
    """A double origin at altitude ~h above the plane; exactly h = 0 for axis-aligned up."""
    u = up_vector(up)
    b = 0.0 if base is None else base
    ax = axis_of(u)
    if ax is not None:
        i, sg = ax
        o = [short(U(-spread, spread) * L) for _ in range(3)]
        o[i] = sg * b if h == 0.0 else sg * short(b + h)
        return o
    uh = normf(u)
    p1 = perp_unit(uh)
    p2 = crossf(uh, p1)
    o = scalef(b + h, uh)
    o = addf(o, scalef(U(-spread, spread) * L, p1))
    o = addf(o, scalef(U(-spread, spread) * L, p2))
    return vshort(o, SIG_POS)


def mist_direction(up, z, s, exact_sign=1.0):
    """A double direction with uhat.dhat ~ z (|z| <= 1); the tiny component is exact for
    axis-aligned up (it is its own coordinate)."""
    u = up_vector(up)
    ax = axis_of(u)
    if ax is not None:
        i, sg = ax
        phi = rnd()
        with mp.workdps(30):
            c, sn = float(mpmath.cospi(2 * phi)), float(mpmath.sinpi(2 * phi))
        hcomp = sqrtf(max(0.0, 1.0 - z * z))
        d = [0.0, 0.0, 0.0]
        others = [j for j in range(3) if j != i]
        d[others[0]] = short(s * hcomp * c)
        d[others[1]] = short(s * hcomp * sn)
        d[i] = sg * short(s * z) if z != 0.0 else exact_sign * 0.0
        return d
    uh = normf(u)
    p = perp_unit(uh)
    hcomp = sqrtf(max(0.0, 1.0 - z * z))
    return addf(scalef(s * hcomp, p), scalef(s * z, uh))  # full precision


def gen_mist():
    A, B = rand_density(), rand_falloff()
    L = 1.0 / B
    up = gen_up()
    r = rnd()
    base = None if r < 0.30 else (0.0 if r < 0.40 else short(U(-20, 20) * L))
    o = mist_origin(up, base, gen_alt(L), L)
    s = dir_scale()
    r = rnd()
    if r < 0.40:
        cat, d = "random_direction", vshort(scalef(s, rand_unit()))
    elif r < 0.62:
        k = 1 + int(rnd() * 16)
        cat, d = f"near_horizontal_1e-{k}", mist_direction(up, pick([1, -1]) * 10.0**-k, s)
    elif r < 0.68:
        cat, d = "horizontal", mist_direction(up, 0.0, s, pick([1.0, -1.0]))
    elif r < 0.78:
        k = int(U(-20, 20))
        cat, d = "vertical", scalef(pick([1.0, -1.0]) * 2.0**k, up_vector(up))
    else:
        z = pick([1, -1]) * pow10(U(-3, 0))
        cat, d = "oblique", mist_direction(up, z, s)
    m = {"kind": "exponential_mist", "density": A, "falloff": B}
    if up is not None:
        m["up"] = up
    if base is not None:
        m["base"] = base
    return cat, m, o, d, sample_t(L)


def gauss_model(A=None, B=None):
    A = rand_density() if A is None else A
    B = rand_falloff() if B is None else B
    L = 1.0 / sqrtf(B)
    r = rnd()
    if r < 0.25:
        c = [0.0, 0.0, 0.0]
    elif r < 0.75:
        c = vshort(scalef(U(0, 10) * L, rand_unit()))
    else:
        c = vshort(scalef(pow10(U(-3, 3)) * L, rand_unit()))
    m = {"kind": "gaussian_radial", "density": A, "falloff": B}
    if c != [0.0, 0.0, 0.0] or coin(0.5):
        m["center"] = c
    return m, c, L


def place(c, e, rc, beta):
    """Origin with v = o - c = rc*p + beta*e (p a random unit vector normal to e)."""
    p = perp_unit(e)
    return vshort(addf(c, addf(scalef(rc, p), scalef(beta, e))), SIG_POS)


def gen_gauss():
    m, c, L = gauss_model()
    s = dir_scale()
    e = rand_unit()
    r = rnd()
    t = None
    if r < 0.28:
        cat = "random"
        q = rnd()
        rr = 0.0 if q < 0.06 else (U(0, 40) * L if q < 0.55 else pow10(U(-3, log10f(40))) * L)
        o = list(c) if rr == 0.0 else vshort(addf(c, scalef(rr, rand_unit())), SIG_POS)
        t = sample_t(L)
    elif r < 0.38:
        cat = "through_centre"
        rr = U(0, 40) * L
        o = vshort(addf(c, scalef(rr, rand_unit())), SIG_POS)
        v = [o[i] - c[i] for i in range(3)]
        inward = coin(0.75)
        d = scalef(-s if inward else s, v)
        t = short(rr) if inward and coin(0.15) else sample_t(L)
        return cat, m, o, vshort(d, 17), t
    elif r < 0.48:
        cat = "grazing"
        o = place(c, e, U(0.3, 3) * L, -U(1, 40) * L)
    elif r < 0.60:
        cat = "outward_same_side"
        o = place(c, e, U(0, 5) * L * coin(0.8), U(3, 30) * L)
    elif r < 0.72:
        cat = "inward_same_side"
        a = U(3, 30)
        a_end = U(1, a * (1 - 1e-6))
        o = place(c, e, U(0, 5) * L * coin(0.8), -a * L)
        t = short((a - a_end) * L)
    elif r < 0.82:
        cat = "crossing"
        beta = U(0.1, 40) * L
        o = place(c, e, U(0, 5) * L * coin(0.8), -beta)
        t = None if coin(0.25) else short(beta + pow10(U(-3, 6)) * L)
    elif r < 0.90:
        cat = "tiny_interval_far"
        o = place(c, e, U(0, 3) * L * coin(0.8), pick([1, -1]) * U(3, 27) * L)
        t = short(pow10(U(-12, -3)) * L)
    else:
        cat = "large_rc"
        o = place(c, e, U(5, 30) * L, U(-40, 40) * L)
    if cat in ("grazing", "outward_same_side", "large_rc"):
        t = sample_t(L)
    return cat, m, o, vshort(scalef(s, e)), t


def gen_homogeneous():
    r = rnd()
    if r < 0.08:
        A = 0.0
    elif r < 0.18:
        A = short(pow10(U(-12, -3)))
    elif r < 0.28:
        A = short(U(0, 1000))
    else:
        A = rand_density()
    L = pow10(U(-3, 3))
    o = vshort(scalef(pow10(U(-3, 3)), rand_unit()))
    d = vshort(scalef(dir_scale(), rand_unit()))
    return "random", {"kind": "homogeneous", "density": A}, o, d, sample_t(L)


def gen_sum():
    n = 2 if coin(0.5) else 3
    kinds = ["homogeneous", "exponential_mist", "gaussian_radial"]
    while True:
        ks = [pick(kinds) for _ in range(n)]
        if len(set(ks)) > 1 or coin(0.15):
            break
    AB = [(rand_density(), rand_falloff()) for _ in ks]
    Ls = [1.0 / B if k == "exponential_mist" else 1.0 / sqrtf(B)
          for k, (A, B) in zip(ks, AB) if k != "homogeneous"]
    # origin on the scale of the narrowest layer (a far larger |o| would only make the
    # case ill-conditioned in f64, and it would be dropped)
    o_scale = min(Ls) * pow10(U(-1, 1.5)) if Ls and coin(0.8) else pow10(U(-3, 2))
    o = vshort(scalef(o_scale, rand_unit()))
    e = rand_unit()
    d = vshort(scalef(dir_scale(), e))
    e = normf(d)
    layers, scales = [], []
    for k, (A, B) in zip(ks, AB):
        if k == "homogeneous":
            layers.append({"kind": k, "density": 0.0 if coin(0.15) else A})
            continue
        if k == "exponential_mist":
            L = 1.0 / B
            up = gen_up()
            uh = normf(up_vector(up))
            base = short(dotf(uh, o) - gen_alt(L), SIG_POS)
            mm = {"kind": k, "density": A, "falloff": B}
            if up is not None:
                mm["up"] = up
            mm["base"] = base
        else:
            L = 1.0 / sqrtf(B)
            p = perp_unit(e)
            rc = pick([0.0, U(0, 3), U(0, 10), U(5, 30)]) * L
            beta = U(-40, 40) * L
            c = vshort(subf(o, addf(scalef(rc, p), scalef(beta, e))), SIG_POS)
            mm = {"kind": k, "density": A, "falloff": B, "center": c}
        layers.append(mm)
        scales.append(L)
    L = pick(scales) if scales else pow10(U(-3, 3))
    return "random", {"kind": "sum", "layers": layers}, o, d, sample_t(L)


def subf(a, b):
    return [x - y for x, y in zip(a, b)]


# ----------------------------------------------------------------------------------------
# Named edge cases.

T_GRID = lambda L: [0.0, short(1e-12 * L), short(L), short(1e6 * L), None]


def edges_homogeneous():
    out = []
    dirs = [[1.0, 0.0, 0.0], [0.3, -0.4, 1.2], [1e-30, 2e-30, -3e-30], [1e30, -2e30, 5e29]]
    ts = [0.0, 5e-324, 1e-300, 1e-12, 1.0, 1e6, 1e12, 1e300, None]
    for i, A in enumerate([0.0, 1e-3, 0.1, 1.0, 7.5, 1e3]):
        for j, t in enumerate(ts):
            d = dirs[(i + j) % len(dirs)]
            out.append(("edge", {"kind": "homogeneous", "density": A}, [0.0, 0.0, 0.0], d, t))
    return out


def edges_mist():
    out = []
    Bs = [1e-3, 1.0, 1e5]
    As = [1e-3, 1.0, 1e3]
    dirs = [[0.0, 0.0, 1.0], [0.0, 0.0, -2.5], [1.0, 0.0, 0.0], [0.6, 0.8, -0.0], [-3.0, 4.0, 0.0]]
    for bi, B in enumerate(Bs):
        L = 1.0 / B
        for hi, h in enumerate([0.0, -5.0, 50.0]):
            for di, d in enumerate(dirs):
                for t in T_GRID(L):
                    A = As[(bi + hi + di) % 3]
                    o = [short(0.3 * L), short(-0.7 * L), h * L]
                    m = {"kind": "exponential_mist", "density": A, "falloff": B}
                    out.append(("edge_axis", m, o, d, t))
    # near-horizontal, exact tiny z component, origin exactly on the base plane
    n = 0
    for k in range(1, 17):
        for sg in (1.0, -1.0):
            for t_mult in (1.0, 1e3, 1e6, None):
                B = Bs[n % 3]
                L = 1.0 / B
                n += 1
                d = [0.8, -0.6, sg * 10.0**-k]
                t = None if t_mult is None else short(t_mult * L)
                m = {"kind": "exponential_mist", "density": 1.0, "falloff": B}
                out.append((f"edge_near_horizontal_1e-{k}", m, [short(2.5 * L), 0.0, 0.0], d, t))
    # the same against a scaled / sideways up and a base plane
    for k in range(1, 17):
        for up, d in (([0.0, 0.0, 2.0], [0.28, 0.96, -(10.0**-k)]), ([0.0, -3.0, 0.0], [1.0, 10.0**-k, 0.5])):
            B = Bs[k % 3]
            L = 1.0 / B
            base = short(3.5 * L)
            o = [0.0, 0.0, base] if up[2] else [0.1 * L, -base, 7 * L]
            m = {"kind": "exponential_mist", "density": 2.0, "falloff": B, "up": up, "base": base}
            out.append((f"edge_near_horizontal_1e-{k}", m, o, d, None if k % 2 else short(1e4 * L)))
    # zero density: 0 everywhere, also for unbounded descending rays
    for d in ([0.0, 0.0, -1.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]):
        m = {"kind": "exponential_mist", "density": 0.0, "falloff": 1.0}
        out.append(("edge_zero_density", m, [0.0, 0.0, 0.0], d, None))
        out.append(("edge_zero_density", m, [0.0, 0.0, 0.0], d, 10.0))
    return out


def edges_gauss():
    out = []
    Bs = [1e-3, 1.0, 1e5]
    for bi, B in enumerate(Bs):
        L = 1.0 / sqrtf(B)
        for c in ([0.0, 0.0, 0.0], vshort([1.5 * L, -2.25 * L, 0.125 * L])):
            for d in ([1.0, 0.0, 0.0], [0.3, -0.4, 1.2]):
                for t in T_GRID(L):
                    m = {"kind": "gaussian_radial", "density": 1.0, "falloff": B, "center": c}
                    out.append(("edge_origin_at_centre", m, list(c), d, t))
        for r in (1.0, 10.0, 40.0):
            o = [short(r * L), 0.0, 0.0]
            for d in ([-1.0, 0.0, 0.0], [1.0, 0.0, 0.0]):
                ts = [short(1e-12 * L), short(0.5 * r * L), o[0], short(2 * r * L), short(1e6 * L), None]
                for t in ts:
                    m = {"kind": "gaussian_radial", "density": 3.0, "falloff": B}
                    out.append(("edge_through_centre", m, o, d, t))
    n = 0
    for a in (5.0, 10.0, 20.0, 26.0, 30.0):
        for sg in (1.0, -1.0):
            for rc in (0.0, 1.0):
                for tt in (1e-12, 1e-9, 1e-6):
                    B = Bs[n % 3]
                    n += 1
                    L = 1.0 / sqrtf(B)
                    o = [short(sg * a * L), short(rc * L), 0.0]
                    m = {"kind": "gaussian_radial", "density": 10.0, "falloff": B}
                    out.append(("edge_tiny_interval_far", m, o, [1.0, 0.0, 0.0], short(tt * L)))
    for rc in (10.0, 20.0, 26.0, 30.0, 40.0):
        for t_mult in (1.0, 1e6, None):
            B = Bs[int(rc) % 3]
            L = 1.0 / sqrtf(B)
            o = [short(-3.0 * L), short(rc * L), 0.0]
            t = None if t_mult is None else short(t_mult * L)
            m = {"kind": "gaussian_radial", "density": 1e3, "falloff": B}
            out.append(("edge_large_rc", m, o, [1.0, 0.0, 0.0], t))
    for t in (None, 1.0):
        for d in ([1.0, 0.0, 0.0], [0.0, 0.0, -1.0]):
            m = {"kind": "gaussian_radial", "density": 0.0, "falloff": 2.0}
            out.append(("edge_zero_density", m, [0.5, 0.0, 0.0], d, t))
    return out


def edges_sum():
    out = []
    H = lambda A: {"kind": "homogeneous", "density": A}
    Mi = lambda A, B, **kw: dict({"kind": "exponential_mist", "density": A, "falloff": B}, **kw)
    G = lambda A, B, c: {"kind": "gaussian_radial", "density": A, "falloff": B, "center": c}
    up, down, side = [0.0, 0.0, 1.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]
    cases = [
        ([H(0.0), Mi(1.0, 2.0)], up, None),  # finite: zero homogeneous + rising mist
        ([H(0.5), Mi(1.0, 2.0)], up, None),  # inf: homogeneous layer
        ([Mi(1.0, 2.0), G(1.0, 1.0, [0.0, 0.0, 0.0])], down, None),  # inf: descending mist
        ([Mi(1.0, 2.0), G(1.0, 1.0, [0.0, 0.0, 0.0])], side, None),  # inf: horizontal mist
        ([Mi(1.0, 2.0), G(1.0, 1.0, [0.0, 0.0, 0.0])], up, None),  # finite
        ([H(1.0), Mi(1.0, 2.0), G(1.0, 1.0, [0.0, 0.0, 0.0])], up, 0.0),  # 0
        ([H(1.0), Mi(1.0, 2.0), G(1.0, 1.0, [0.0, 0.0, 0.0])], side, 1e-12),
        ([G(2.0, 1e4, [1.0, 0.0, 0.0]), G(3.0, 1e-2, [5.0, 0.0, 0.0])], side, 10.0),
        ([G(2.0, 1e4, [1.0, 0.0, 0.0]), G(3.0, 1e4, [1.0, 1e-2, 0.0])], side, None),
        ([Mi(1.0, 1e3, up=[0.0, 0.0, 1.0], base=0.0), Mi(1.0, 1e-3, up=[0.0, 1.0, 0.0])], [1.0, 0.0, 1e-16], None),
        ([Mi(1.0, 1e3), Mi(1.0, 1e3)], [1.0, 0.0, 1e-16], None),
        ([Mi(5.0, 0.1), G(1e3, 1e5, [30.0, 0.0, 0.0]), H(1e-3)], [1.0, 0.0, -1e-3], 1e3),
        ([Mi(1e3, 1e5, base=-1e-4), G(1e-3, 1e-3, [0.0, 0.0, 0.0])], [0.0, 0.0, -1.0], 1e-3),
        ([G(1.0, 1.0, [0.0, 0.0, 0.0]), G(1.0, 1.0, [0.0, 0.0, 0.0])], side, None),
    ]
    for layers, d, t in cases:
        out.append(("edge", {"kind": "sum", "layers": layers}, [0.0, 0.0, 0.0], d, t))
    return out


EDGES = {
    "homogeneous": edges_homogeneous,
    "exponential_mist": edges_mist,
    "gaussian_radial": edges_gauss,
    "sum": edges_sum,
}
GENS = {
    "homogeneous": gen_homogeneous,
    "exponential_mist": gen_mist,
    "gaussian_radial": gen_gauss,
    "sum": gen_sum,
}


# ----------------------------------------------------------------------------------------
# Evaluation of one case (runs in worker processes with --jobs).


def fmt_tau(x):
    return jsonl.fmt(x)


def level_sign_unresolved(m, d, t):
    """An unbounded ray whose sign of up.d, which alone decides tau = inf (level or down)
    against a finite tau (up), is below what f64 resolves: normalising up and d and taking
    their dot product in f64 errs by up to ~8 ulp = 2^-50, so a cosine smaller than that
    may come out with either sign (kappa misses it: at the sign change tau jumps to inf).
    Axis-aligned `up` is exempt: then f64 computes the cosine's sign exactly."""
    if t is not None:
        return False
    dm = [mpf(x) for x in d]
    for layer in m["layers"] if m["kind"] == "sum" else [m]:
        if layer["kind"] != "exponential_mist":
            continue
        up = [mpf(x) for x in layer.get("up", [0.0, 0.0, 1.0])]
        if sum(1 for x in up if x != 0) == 1:
            continue
        dot = lambda a, b: sum(x * y for x, y in zip(a, b))
        cos = dot(up, dm) / mpmath.sqrt(dot(up, up) * dot(dm, dm))
        if abs(cos) < mpf(2) ** -50:
            return True
    return False


def evaluate(job):
    fam, idx, cat, model, o, d, t, do_quad = job
    q = to_q({"model": model, "origin": o, "direction": d, "t_end": t})
    RAISED[0] = 0
    lo = tau_at(q, P_LO)
    hi = tau_at(q, P_HI)
    res = {"family": fam, "idx": idx, "cat": cat, "raised": RAISED[0] > 0}
    if mpmath.isinf(hi) or hi == 0:
        assert lo == hi, (fam, idx, lo, hi)
        res.update(digits=math.inf, kappa=0.0)
    else:
        with mp.workdps(P_HI):
            rel = abs(lo / hi - 1)
            digits = math.inf if rel == 0 else -float(mpmath.log10(rel))
        res.update(digits=digits)
        res["kappa"] = kappa(q, hi) if 1e-300 < hi < DBL_MAX else 0.0
    res["tau"] = fmt_tau(hi)
    res["tau_float_range"] = "zero" if hi == 0 else "inf" if mpmath.isinf(hi) else (
        "below_1e-300" if hi < mpf("1e-300") else "above_f64_max" if hi > DBL_MAX else "normal")
    if do_quad and t is not None and t > 0 and not mpmath.isinf(hi) and hi != 0:
        qv = tau_quad(q)
        with mp.workdps(P_HI):
            rel = abs(qv / hi - 1)
            res["quad_digits"] = math.inf if rel == 0 else -float(mpmath.log10(rel))
    return res


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default=DEFAULT_OUT)
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--fraction", type=float, default=1.0, help="scale the random case counts (testing only)")
    args = ap.parse_args()
    t0 = time.time()

    jobs = []
    for fam in FAMILIES:
        cases = EDGES[fam]()
        cases += [GENS[fam]() for _ in range(int(N_RANDOM[fam] * args.fraction))]
        finite = [i for i, c in enumerate(cases) if c[4] is not None and c[4] > 0]
        qset = set(i for i, c in enumerate(cases) if c[0].startswith("edge") and i in finite and i % 3 == 0)
        rand_finite = [i for i in finite if not cases[i][0].startswith("edge")]
        step = max(1, len(rand_finite) // QUAD_PER_FAMILY)
        qset |= set(rand_finite[::step])
        for i, (cat, m, o, d, t) in enumerate(cases):
            jobs.append((fam, i, cat, m, o, d, t, i in qset))

    if args.jobs > 1:
        import multiprocessing

        with multiprocessing.Pool(args.jobs) as pool:
            results = pool.map(evaluate, jobs, chunksize=16)
    else:
        results = [evaluate(j) for j in jobs]

    # ---- write, dropping ill-conditioned cases
    stats = {f: {"written": 0, "dropped": 0, "inf": 0, "zero": 0, "below_1e-300": 0,
                 "above_f64_max": 0, "unbounded": 0, "min_digits": math.inf, "max_kappa": 0.0,
                 "quad_n": 0, "quad_min_digits": math.inf, "cats": {}, "dropped_cats": {},
                 "raised": 0, "t": {}, "kappa_hist": [0, 0, 0]}
             for f in FAMILIES}
    counters = {f: 0 for f in FAMILIES}
    bad = []
    with jsonl.Writer(args.out) as fh:
        for job, res in zip(jobs, results):
            fam, _, cat, m, o, d, t, _ = job
            st = stats[fam]
            if res["digits"] < AGREE_DIGITS:
                bad.append(("precision", job, res))
            if "quad_digits" in res:
                st["quad_n"] += 1
                st["quad_min_digits"] = min(st["quad_min_digits"], res["quad_digits"])
                if res["quad_digits"] < QUAD_DIGITS:
                    bad.append(("quad", job, res))
            ccat = cat.split("_1e-")[0]
            if res["kappa"] * EPS > KAPPA_EPS_MAX or level_sign_unresolved(m, d, t):
                st["dropped"] += 1
                st["dropped_cats"][ccat] = st["dropped_cats"].get(ccat, 0) + 1
                continue
            st["written"] += 1
            st["cats"][ccat] = st["cats"].get(ccat, 0) + 1
            st["min_digits"] = min(st["min_digits"], res["digits"])
            st["max_kappa"] = max(st["max_kappa"], res["kappa"])
            st["unbounded"] += t is None
            st["raised"] += res["raised"]
            tc = "null" if t is None else "0" if t == 0 else "other"
            st["t"][tc] = st["t"].get(tc, 0) + 1
            ke = res["kappa"] * EPS
            st["kappa_hist"][0 if ke <= 1e-14 else 1 if ke <= 1e-13 else 2] += 1
            rng_ = res["tau_float_range"]
            if rng_ != "normal":
                st[rng_] += 1
            line = {"name": f"{fam}/{counters[fam]}", "model": m, "origin": o,
                    "direction": d, "t_end": t, "tau": res["tau"]}
            counters[fam] += 1
            fh.write(line)

    # ---- summary
    print(f"wrote {args.out} ({os.path.getsize(args.out) / 1e6:.2f} MB)")
    hdr = "family             lines dropped  inf zero <1e-300 >f64max unbounded  min_digits  max_kappa*eps  quad_n  quad_min_digits"
    print(hdr)
    for f in FAMILIES:
        s = stats[f]
        print(f"{f:17s} {s['written']:6d} {s['dropped']:7d} {s['inf']:4d} {s['zero']:4d} {s['below_1e-300']:8d}"
              f" {s['above_f64_max']:7d} {s['unbounded']:9d} {s['min_digits']:11.1f} {s['max_kappa'] * EPS:14.2e}"
              f" {s['quad_n']:7d} {s['quad_min_digits']:16.1f}")
    for f in FAMILIES:
        print(f"  {f}: categories {dict(sorted(stats[f]['cats'].items()))}")
        if stats[f]["dropped_cats"]:
            print(f"  {f}: dropped (kappa*eps > {KAPPA_EPS_MAX:g}) {dict(sorted(stats[f]['dropped_cats'].items()))}")
    for f in FAMILIES:
        s = stats[f]
        print(f"  {f}: t_end {dict(sorted(s['t'].items()))}; kappa*eps <=1e-14 / <=1e-13 / <={KAPPA_EPS_MAX:g}:"
              f" {s['kappa_hist']}; precision raised for erfc cancellation in {s['raised']} cases")
    nq = sum(s["quad_n"] for s in stats.values())
    qmin = min(s["quad_min_digits"] for s in stats.values())
    print(f"quadrature cross-check: {nq} cases, worst agreement {qmin:.1f} digits "
          f"(max relative disagreement {10 ** -qmin:.1e})")
    print(f"runtime {time.time() - t0:.1f} s")
    for kind, job, res in bad:
        print("FAILED", kind, job, res, file=sys.stderr)
    if bad:
        sys.exit(1)
    assert nq >= 300


if __name__ == "__main__":
    main()
