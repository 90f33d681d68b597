"""(Copied from the independent numerical check of `reference`, reports/numcheck/truth.py;
used by reference_integrator.py.)

High-precision optical depths for aerial's models (mpmath), from the exact query doubles.

Directions and `up` are normalised exactly (in mpmath), so the truth is the exact integral
of the model the query's doubles describe.
"""
import json, math
import mpmath as mp
from mpmath import mpf

mp.mp.dps = 60
INF = mp.inf


def vec(v):
    return [mpf(x) for x in v]


def dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def unit(v):
    v = vec(v)
    n = mp.sqrt(dot(v, v))
    return [x / n for x in v]


def sub(a, b):
    return [a[i] - b[i] for i in range(3)]


def tau_homogeneous(m, o, d, L):
    A = mpf(m["density"])
    if A == 0:
        return mpf(0)
    return A * L


def tau_mist(m, o, d, L):
    A = mpf(m["density"])
    if A == 0:
        return mpf(0)
    B = mpf(m["falloff"])
    up = unit(m.get("up", [0, 0, 1]))
    base = mpf(m.get("base", 0))
    dn = unit(d)
    z = dot(up, dn)
    h0 = dot(up, vec(o)) - base
    near = A * mp.exp(-B * h0)
    if L == INF:
        return near / (B * z) if z > 0 else INF
    if L == 0:
        return mpf(0)
    if z == 0:
        return near * L
    return near * (-mp.expm1(-B * z * L)) / (B * z)


def radial_geom(center, o, d):
    v = sub(vec(o), vec(center))
    dn = unit(d)
    beta = dot(dn, v)
    w = [v[i] - beta * dn[i] for i in range(3)]
    rc2 = dot(w, w)
    return beta, rc2


def _erfc(x):
    if x > 1e8:
        return mpf(0)
    if x < -1e8:
        return mpf(2)
    return mp.erfc(x)


def _erf(x):
    return 1 - _erfc(x) if abs(x) > 1e8 else mp.erf(x)


def tau_gaussian(m, o, d, L):
    A = mpf(m["density"])
    if A == 0:
        return mpf(0)
    B = mpf(m["falloff"])
    beta, rc2 = radial_geom(m.get("center", [0, 0, 0]), o, d)
    k = mp.sqrt(B)
    ps, pe = beta, beta + L  # pe may be inf
    xs, xe = k * ps, k * pe
    if L == 0:
        return mpf(0)
    old = mp.mp.dps
    mp.mp.dps = max(old, 120) + (old - 60 if old > 60 else 0)
    if ps >= 0:
        br = (_erfc(xs) - _erfc(xe)) if xs > 1 else (_erf(xe) - _erf(xs))
    elif pe <= 0:
        br = (_erfc(-xe) - _erfc(-xs)) if -xe > 1 else (_erf(-xs) - _erf(-xe))
    else:
        br = _erf(xe) + _erf(-xs)
    mp.mp.dps = old
    return A * mp.sqrt(mp.pi) / (2 * k) * mp.exp(-B * rc2) * br


def _fold_intervals(beta, L, smax):
    """|s| intervals (lo, hi, weight) covering s in [beta, beta+L] ∩ [-smax, smax]."""
    a = max(beta, -smax)
    b = min(beta + L, smax)
    if not a < b:
        return []
    out = []
    if a < 0 < b:
        out.append((mpf(0), -a, 1))
        out.append((mpf(0), b, 1))
    elif b <= 0:
        out.append((-b, -a, 1))
    else:
        out.append((a, b, 1))
    return out


def tau_exp_radial(m, o, d, L):
    A = mpf(m["density"])
    if A == 0:
        return mpf(0)
    B = mpf(m["falloff"])
    R = mpf(m["radius"])
    rmax = mpf(m["max_radius"]) if m.get("max_radius") is not None else R + 40 / B
    # the library's default is R + 40/B in f64
    if m.get("max_radius") is None:
        rmax = mpf(float(m["radius"]) + 40.0 / float(m["falloff"]))
    beta, rc2 = radial_geom(m.get("center", [0, 0, 0]), o, d)
    if rc2 >= rmax ** 2:
        return mpf(0)
    smax = mp.sqrt(rmax ** 2 - rc2)
    total = mpf(0)
    for lo, hi, w in _fold_intervals(beta, L, smax):
        rho = lambda s: mp.sqrt(s * s + rc2)
        f = lambda s: mp.exp(-B * (rho(s) - R))
        # subdivision points where B*(rho - rho(lo)) = 2^k/8
        pts = [lo]
        r0 = rho(lo)
        for j in range(-6, 12):
            target = r0 + mpf(2) ** j / B
            if target ** 2 <= rc2:
                continue
            s = mp.sqrt(target ** 2 - rc2)
            if pts[-1] < s < hi:
                pts.append(s)
        pts.append(hi)
        # also subdivide long pieces linearly in rho-scale near lo when rc2 tiny? fine
        part = mpf(0)
        for i in range(len(pts) - 1):
            part += mp.quad(f, [pts[i], pts[i + 1]])
        total += part
    return A * total


def _profile_piece_integral(rc2, p, q, c0, c1):
    """∫_p^q (c0 + c1*rho(s)) ds, rho = sqrt(s^2+rc2), 0 <= p <= q."""
    def F(s):
        r = mp.sqrt(s * s + rc2)
        if rc2 == 0:
            G = s * s / 2
        else:
            G = (s * r + rc2 * mp.asinh(s / mp.sqrt(rc2))) / 2
        return c0 * s + c1 * G
    return F(q) - F(p)


def tau_profile(m, o, d, L):
    radii = [mpf(x) for x in m["radii"]]
    dens = [mpf(x) for x in m["densities"]]
    beta, rc2 = radial_geom(m.get("center", [0, 0, 0]), o, d)
    rmax = radii[-1]
    if rc2 > rmax ** 2:
        return mpf(0)
    smax = mp.sqrt(rmax ** 2 - rc2)
    total = mpf(0)
    for lo, hi, w in _fold_intervals(beta, L, smax):
        # breakpoints at s where rho = radii[i]
        bps = [lo]
        for r in radii:
            if r * r > rc2:
                s = mp.sqrt(r * r - rc2)
                if lo < s < hi:
                    bps.append(s)
        bps.append(hi)
        bps = sorted(bps)
        for i in range(len(bps) - 1):
            p, q = bps[i], bps[i + 1]
            if q <= p:
                continue
            mid = (p + q) / 2
            rm = mp.sqrt(mid * mid + rc2)
            if rm <= radii[0]:
                c0, c1 = dens[0], mpf(0)
            else:
                j = next((j for j in range(1, len(radii)) if radii[j] >= rm), None)
                if j is None:
                    continue
                sl = (dens[j] - dens[j - 1]) / (radii[j] - radii[j - 1])
                c0, c1 = dens[j - 1] - sl * radii[j - 1], sl
            total += _profile_piece_integral(rc2, p, q, c0, c1)
    return total


def tau_model(m, o, d, L):
    k = m["kind"]
    if k == "homogeneous":
        return tau_homogeneous(m, o, d, L)
    if k == "exponential_mist":
        return tau_mist(m, o, d, L)
    if k == "gaussian_radial":
        return tau_gaussian(m, o, d, L)
    if k == "exponential_radial":
        return tau_exp_radial(m, o, d, L)
    if k == "radial_profile":
        return tau_profile(m, o, d, L)
    if k == "sum":
        return mp.fsum([tau_model(l, o, d, L) for l in m["layers"]])
    raise ValueError(k)


def _centers(m):
    if m["kind"] == "sum":
        for l in m["layers"]:
            yield from _centers(l)
    elif "center" in m:
        yield m["center"]


def tau_query(q):
    L = q.get("t_end")
    L = INF if L is None else mpf(L)
    old = mp.mp.dps
    if L != INF and L > 0:
        scale = 1 + max(abs(float(x)) for x in q["origin"])
        for c in _centers(q["model"]):
            scale = max(scale, 1 + max(abs(float(x)) for x in c))
        extra = max(0, int(mp.ceil(mp.log10(mpf(scale) / L))))
        mp.mp.dps = old + min(extra, 700)
    try:
        return +tau_model(q["model"], q["origin"], q["direction"], L)
    finally:
        mp.mp.dps = old


def ret_tau(ans):
    t = ans["tau"]
    return INF if t is None else mpf(t)


def rel_err(got, true):
    if true == got:
        return mpf(0)
    if true == INF or got == INF:
        return INF
    if true == 0:
        return INF
    return abs(got - true) / true


def T(tau):
    return mpf(0) if (tau == INF or tau > 1e6) else mp.exp(-tau)


def T_err(got_tau, true_tau):
    return abs(T(got_tau) - T(true_tau))
