"""(Copied from the independent numerical check of `reference`, reports/numcheck/gen.py;
used by reference_integrator.py.)

Random query geometries for each model kind, hard regimes included."""
import math, random


def logu(r, a, b):
    return 10 ** r.uniform(math.log10(a), math.log10(b))


def norm(v):
    n = math.sqrt(sum(x * x for x in v))
    return [x / n for x in v]


def rand_unit(r):
    while True:
        v = [r.gauss(0, 1) for _ in range(3)]
        n = math.sqrt(sum(x * x for x in v))
        if n > 1e-3:
            return [x / n for x in v]


def perp(r, u):
    """A unit vector perpendicular to unit u."""
    w = rand_unit(r)
    c = sum(w[i] * u[i] for i in range(3))
    w = [w[i] - c * u[i] for i in range(3)]
    return norm(w)


def density(r):
    x = r.random()
    if x < 0.03:
        return 0.0
    if x < 0.18:
        return logu(r, 1e-300, 1e300)
    return logu(r, 1e-3, 10)


def t_end_scaled(r, scale):
    x = r.random()
    if x < 0.12:
        return None
    if x < 0.15:
        return 0.0
    if x < 0.18:
        return logu(r, 1e-300, 1e-100)
    if x < 0.21:
        return logu(r, 1e100, 1e300)
    return scale * logu(r, 1e-12, 1e6)


def mist(r):
    A = density(r)
    x = r.random()
    B = logu(r, 1e-3, 1e5) if x < 0.85 else (logu(r, 1e-8, 1e8) if x < 0.97 else logu(r, 1e-300, 1e300))
    m = {"kind": "exponential_mist", "density": A, "falloff": B}
    tilted = r.random() < 0.5
    if tilted:
        up = [x * logu(r, 0.1, 10) for x in rand_unit(r)]
        m["up"] = up
        upn = norm(up)
    else:
        upn = [0.0, 0.0, 1.0]
    if r.random() < 0.5:
        m["base"] = r.uniform(-100, 100) * r.choice([1, 1 / B if B > 1e-200 else 1])
    base = m.get("base", 0.0)
    # origin altitude in falloff lengths
    x = r.random()
    bh = r.uniform(-30, 30) if x < 0.85 else r.uniform(-800, 800)
    h0 = bh / B
    p = [r.uniform(-1, 1) * r.choice([1, 100, 1e4]) / max(B, 1e-300) ** 0 for _ in range(3)]
    if not all(math.isfinite(v) for v in p):
        p = [0.0, 0.0, 0.0]
    cur = sum(upn[i] * p[i] for i in range(3)) - base
    o = [p[i] + (h0 - cur) * upn[i] for i in range(3)]
    if not all(math.isfinite(v) for v in o):
        o = [0.0, 0.0, 0.0]
    # direction
    y = r.random()
    if y < 0.4:
        zd = r.choice([-1, 1]) * logu(r, 1e-8, 1e-3)
    elif y < 0.48:
        zd = 0.0
    elif y < 0.55:
        zd = r.choice([-1, 1]) * 1.0
    else:
        zd = r.uniform(-1, 1)
    w = perp(r, upn)
    s = math.sqrt(max(0.0, 1 - zd * zd))
    d = [zd * upn[i] + s * w[i] for i in range(3)]
    if r.random() < 0.3:
        d = [v * logu(r, 1e-3, 1e3) for v in d]
    t = t_end_scaled(r, 1 / B if B > 1e-250 else 1.0)
    if r.random() < 0.15 and zd != 0:
        # very long ray in length scales of the climb
        t = r.choice([1e6, 1e8, 1e10]) / B
    return {"model": m, "origin": o, "direction": d, "t_end": t}


def gaussian(r):
    A = density(r)
    x = r.random()
    B = logu(r, 1e-3, 1e5) if x < 0.85 else (logu(r, 1e-10, 1e10) if x < 0.97 else logu(r, 1e-300, 1e300))
    c = [r.uniform(-5, 5) for _ in range(3)]
    m = {"kind": "gaussian_radial", "density": A, "falloff": B, "center": c}
    l = 1 / math.sqrt(B)
    u = rand_unit(r)
    y = r.random()
    r0 = l * (logu(r, 1e-3, 1) if y < 0.3 else logu(r, 1, 100))
    o = [c[i] + r0 * u[i] for i in range(3)]
    if not all(math.isfinite(v) for v in o):
        o = c[:]
    z = r.random()
    if z < 0.35:
        d = rand_unit(r)
    else:
        # aim past the centre at offset rc (grazing)
        rc = l * r.choice([r.uniform(0, 0.5), r.uniform(0, 10), logu(r, 1e-9, 1e-3), r.uniform(4, 8)])
        w = perp(r, u)
        target = [c[i] + rc * w[i] for i in range(3)]
        d = [target[i] - o[i] for i in range(3)]
        if r.random() < 0.5 and r0 < 10 * l:
            d = [-v for v in d]  # leaving
        if sum(v * v for v in d) == 0:
            d = rand_unit(r)
    dn = norm(d)
    beta = sum(dn[i] * (o[i] - c[i]) for i in range(3))
    k = r.random()
    if k < 0.2:
        t = -beta if beta < 0 else None  # exactly at closest approach
    elif k < 0.28 and beta < 0:
        t = -beta * (1 + r.choice([-1, 1]) * logu(r, 1e-15, 1e-3))
    else:
        t = t_end_scaled(r, l)
    return {"model": m, "origin": o, "direction": d, "t_end": t}


def exp_radial(r):
    A = density(r) if r.random() < 0.5 else logu(r, 1e-3, 10)
    R = r.choice([1.0, 6360.0, logu(r, 1e-3, 1e7)])
    H = R * logu(r, 1e-4, 1) if r.random() < 0.9 else logu(r, 1e-6, 1e6)
    B = 1 / H
    m = {"kind": "exponential_radial", "density": A, "falloff": B, "radius": R}
    y = r.random()
    if y < 0.4:
        rmax = R + 40 / B
    elif y < 0.8:
        m["max_radius"] = rmax = R + H * r.uniform(0.01, 60)
    else:
        rmax = R + 40 / B
        m["max_radius"] = None
        del m["max_radius"]
    if rmax <= R:
        m["max_radius"] = rmax = R * (1 + 1e-9) + 1e-300
    c = [r.uniform(-3, 3) * R for _ in range(3)]
    m["center"] = c
    u = rand_unit(r)
    z = r.random()
    if z < 0.45:
        r0 = rmax * r.uniform(1.0, 4.0)
    elif z < 0.85:
        r0 = R + (rmax - R) * r.random()
    else:
        r0 = R * r.random()  # inside the ground
    o = [c[i] + r0 * u[i] for i in range(3)]
    q = r.random()
    if q < 0.3:
        d = rand_unit(r)
    else:
        rc = r.choice([R + H * r.uniform(-2, 10), rmax * (1 - logu(r, 1e-12, 1e-3)), R * r.random(),
                       R + H * logu(r, 1e-6, 1)])
        w = perp(r, u)
        target = [c[i] + rc * w[i] for i in range(3)]
        d = [target[i] - o[i] for i in range(3)]
        if sum(v * v for v in d) == 0:
            d = rand_unit(r)
    dn = norm(d)
    beta = sum(dn[i] * (o[i] - c[i]) for i in range(3))
    k = r.random()
    if k < 0.15 and beta < 0:
        t = -beta
    elif k < 0.55:
        t = None
    else:
        t = t_end_scaled(r, rmax)
        if t is not None and t > 1e60:
            t = r.choice([t, None])
    return {"model": m, "origin": o, "direction": d, "t_end": t}


def profile_model(r, c=None, scale=None):
    n = r.randint(1, 8)
    scale = scale or logu(r, 1e-2, 1e4)
    radii = []
    x = scale * r.uniform(0, 1) * r.choice([0, 1, 1])
    for _ in range(n):
        radii.append(x)
        x = x + scale * logu(r, 1e-6, 1)
    # strictly increasing guaranteed since increments > 0 (unless rounding)
    for i in range(1, n):
        if not radii[i] > radii[i - 1]:
            radii[i] = radii[i - 1] * (1 + 1e-15) + 1e-300
    dens = []
    v = density(r) if r.random() < 0.3 else logu(r, 1e-3, 10) / scale
    for i in range(n):
        dens.append(v)
        w = r.random()
        if w < 0.2:
            pass
        elif w < 0.3:
            v = 0.0
        else:
            v = v * r.random()
    c = c or [r.uniform(-3, 3) * scale for _ in range(3)]
    return {"kind": "radial_profile", "center": c, "radii": radii, "densities": dens}, scale


def profile(r):
    m, scale = profile_model(r)
    c = m["center"]
    rmax = m["radii"][-1]
    u = rand_unit(r)
    r0 = rmax * r.choice([r.uniform(1, 3), r.random()])
    o = [c[i] + r0 * u[i] for i in range(3)]
    if r.random() < 0.3:
        d = rand_unit(r)
    else:
        rc = r.choice(m["radii"]) * r.choice([1.0, 1 - 1e-9, 1 + 1e-9, r.random()])
        if r.random() < 0.15:
            rc = 0.0
        w = perp(r, u)
        target = [c[i] + rc * w[i] for i in range(3)]
        d = [target[i] - o[i] for i in range(3)]
        if sum(v * v for v in d) == 0:
            d = rand_unit(r)
    dn = norm(d)
    beta = sum(dn[i] * (o[i] - c[i]) for i in range(3))
    k = r.random()
    if k < 0.15 and beta < 0:
        t = -beta
    elif k < 0.5:
        t = None
    else:
        t = t_end_scaled(r, rmax)
    return {"model": m, "origin": o, "direction": d, "t_end": t}


def summ(r, closed=False):
    n = r.randint(1, 5)
    layers = []
    base = None
    for _ in range(n):
        kinds = [mist, gaussian] + ([] if closed else [exp_radial, profile])
        g = r.choice(kinds + ["homogeneous"])
        if g == "homogeneous":
            layers.append({"kind": "homogeneous", "density": logu(r, 1e-4, 1)})
            continue
        q = g(r)
        if base is None:
            base = q
        layers.append(q["model"])
    if base is None:
        base = {"origin": [0.0, 0.0, 0.0], "direction": rand_unit(r), "t_end": logu(r, 1e-3, 1e3)}
    q = dict(base)
    q["model"] = {"kind": "sum", "layers": layers}
    # the geometry of the first non-homogeneous layer; shared centres for radial ones sometimes
    return q


GENERATORS = {
    "homogeneous": lambda r: {"model": {"kind": "homogeneous", "density": density(r)},
                              "origin": [r.uniform(-1e3, 1e3) for _ in range(3)],
                              "direction": rand_unit(r), "t_end": t_end_scaled(r, logu(r, 1e-3, 1e3))},
    "exponential_mist": mist,
    "gaussian_radial": gaussian,
    "exponential_radial": exp_radial,
    "radial_profile": profile,
    "sum_closed": lambda r: summ(r, True),
    "sum_mixed": lambda r: summ(r, False),
}
CLOSED = {"homogeneous", "exponential_mist", "gaussian_radial", "sum_closed"}
