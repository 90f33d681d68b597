"""Single-scattering radiance of the physical sky (preset earth) along a few views, written
from the physics, not from the library's code (crates/aerial/src/scatter/physical.rs).

Writes crates/aerial/tests/data/physical_sky_reference.jsonl: one JSON object per line,

    {"name": "<view>", "origin": [x, y, z], "direction": [x, y, z], "sun": [x, y, z],
     "radiance": ["<r>", "<g>", "<b>"], "transmittance": ["<r>", "<g>", "<b>"]}

in metres, the planet's centre at the origin, the directions unit vectors (doubles, taken
as exact; the observer on the +z axis, direction (cos e sin a, cos e cos a, sin e) for
elevation e and azimuth a, the sun at azimuth 0).  For one sun of irradiance E_c and a
view ray x(t) = o + t v (t from where it enters the top sphere to where it leaves it or
meets the ground),

  L_c = E_c * int exp(-tau_c(t)) * T_sun,c(x(t)) * (bR_c rhoR P_R(mu) + bMs rhoM P_M(mu)) dt

(W m^-2 sr^-1 nm^-1, exposure 1), the radiance scattered once toward the eye:
  - light of irradiance E (W m^-2 nm^-1) crossing dt at x is scattered into the solid
    angle dw toward the eye with probability b(x) P(theta) dw dt (P per steradian,
    normalised over the sphere); per unit solid angle that is the radiance
    E b P dt; it reaches the eye attenuated by exp(-tau(t)),
    tau_c(t) = int_0^t kappa_c(x(t')) dt' the view ray's optical depth;
  - theta is the angle between the light's travel, -s (s toward the sun), and the
    scattered light's, -v: mu = cos theta = v.s (mu = 1 looking at the sun, where the
    forward-peaked Mie phase is largest);
  - T_sun,c(x) = exp(-int_0^inf kappa_c(x + u s) du) to the top, 0 where the ray toward
    the sun meets the ground (x.s < 0 and |x - (x.s) s| < R: the planet's shadow);
  - P_R = 3/(16 pi) (1 + mu^2) (Rayleigh); P_M = 3/(8 pi) (1 - g^2)(1 + mu^2) /
    ((2 + g^2)(1 + g^2 - 2 g mu)^(3/2)) (Cornette-Shanks, g = 0.8);
  - densities of the altitude h = r - R: rhoR = exp(-h/8000), rhoM = exp(-h/1200) up to
    the top radius T (0 beyond), rhoO the ozone tent: 0 below 10 km, (h - 10 km)/15 km up
    to 25 km, (40 km - h)/15 km up to 40 km, 0 above;
  - kappa_c = bR_c rhoR + bMe rhoM + bO_c rhoO: Rayleigh scatters only, Mie extinction
    bMe = 4.44e-6 with scattering bMs = 3.996e-6 m^-1, ozone absorbs only;
  - R = 6 360 km, T = 6 420 km, bR = (5.802, 13.558, 33.1)e-6 m^-1,
    bO = (0.650, 1.881, 0.085)e-6 m^-1, E = (1.474, 1.8504, 1.91198) (Bruneton's Earth
    as in Hillaire 2020, the library's preset; the test takes the library's defaults and
    checks that they are these).
Also written, T_c = exp(-tau_c) of the whole view ray (what the march returns as its
transmittance).

Views: from the ground (zenith, near the horizon toward and away from a 30 and a 2 degree
sun, 0.5 degree from a 30 degree sun, across a 60 degree sun, oblique under a 10 degree
sun), twilight (zenith under a -2 degree sun, toward a -6 degree sun: the view rays enter
the planet's shadow), from 10 km (horizontal, and down to the ground), from space at
100 km (nadir to the ground, limbs at 20 km tangent altitude under a 5 degree sun and at
5 km away from a sun on the observer's horizon: lit where the ray enters the air, in the
planet's shadow from 585 km on, before its tangent point) and from 1000 km down to the ground at a grazing angle.

Integration (double precision, numpy): composite Gauss-Legendre on both the view ray and
every ray toward the sun, the pieces cut where the integrand is not smooth or changes
fast:
  - the view ray at its crossings of altitude shells (every 150 m below 3 km, 500 m to
    12 km, 2 km to 60 km), which include the ozone tent's kinks (10, 25, 40 km), at the
    closest approach, where it enters or leaves the planet's shadow (the jump of T_sun)
    and where the ray toward the sun grazes one of the tent's spheres (a (.)^(3/2) kink
    of the sun's ozone column);
  - each ray toward the sun at its crossings of the same shells and at its closest
    approach (the tangent point);
  - tau_c(t) at each node of the view ray: the sum over the earlier pieces plus the rule
    on [piece start, t] (the densities are smooth there).
Each view is integrated twice, at (2 sub-pieces, 16 nodes) and at (3 sub-pieces, 20
nodes) per piece on both rays; the two must agree to CHECK_REL = 1e-10 relative in every
channel (asserted; the summary prints the worst), and the finer is written, to 17 digits.
(Measured: 1e-14..4e-13 apart for the lit views.  The twilight views converge more slowly,
algebraically, near the shadow's edge: 5e-11 apart, and (4, 24) is within 1e-12 of (6, 24).)  Checks
of the formulas themselves: the phase functions' normalisation and mean cosines by mpmath
quadrature; the zenith view's T_c against the closed form exp(-(bR_c H_R (1 - e^(-60/8))
+ bMe H_M (1 - e^(-50)) + bO_c 15 km)).

Run:  python3 tools/reference/physical_sky_reference.py [--out PATH]
Deterministic.  About 75 s of CPU.
"""
import argparse
import math
import os
import sys
import time

import mpmath
import numpy as np

import jsonl

CHECK_REL = 1e-10
R, TOP = 6_360_000.0, 6_420_000.0
H_R, H_M = 8000.0, 1200.0
TENT = (10_000.0, 25_000.0, 40_000.0)
B_R = np.array([5.802e-6, 13.558e-6, 33.1e-6])
B_MS, B_ME = 3.996e-6, 4.44e-6
B_O = np.array([0.650e-6, 1.881e-6, 0.085e-6])
E_SUN = np.array([1.474, 1.8504, 1.91198])
G = 0.8
SHELLS = np.unique(np.concatenate([
    np.arange(150.0, 3000.0, 150.0), np.arange(3000.0, 12000.0, 500.0),
    np.arange(12000.0, 60000.0, 2000.0), TENT]))

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
DEFAULT_OUT = os.path.join(ROOT, "crates", "aerial", "tests", "data",
                           "physical_sky_reference.jsonl")


def rayleigh_phase(mu):
    return 3 / (16 * math.pi) * (1 + mu * mu)


def cornette_shanks(mu, g=G):
    return (3 / (8 * math.pi) * (1 - g * g) * (1 + mu * mu)
            / ((2 + g * g) * (1 + g * g - 2 * g * mu) ** 1.5))


def check_phases():
    """Normalisation 1 and mean cosines (0; 3g/5 (4 + g^2)/(2 + g^2)) by mpmath."""
    with mpmath.workdps(30):
        g = mpmath.mpf(G)
        pr = lambda m: 3 / (16 * mpmath.pi) * (1 + m * m)
        pm = lambda m: (3 / (8 * mpmath.pi) * (1 - g * g) * (1 + m * m)
                        / ((2 + g * g) * (1 + g * g - 2 * g * m) ** 1.5))
        sphere = lambda f: 2 * mpmath.pi * mpmath.quad(f, [-1, 0, 0.9, 0.99, 1])
        assert abs(sphere(pr) - 1) < 1e-25 and abs(sphere(lambda m: m * pr(m))) < 1e-25
        assert abs(sphere(pm) - 1) < 1e-25
        mean = 3 * g / 5 * (4 + g * g) / (2 + g * g)
        assert abs(sphere(lambda m: m * pm(m)) - mean) < 1e-25
    # The double versions used below are the same formulas.
    for m in (-1.0, -0.3, 0.0, 0.7, 1.0):
        assert abs(cornette_shanks(m) - float(pm(mpmath.mpf(m)))) < 1e-13 * cornette_shanks(m)
        assert abs(rayleigh_phase(m) - float(pr(mpmath.mpf(m)))) < 1e-15


def radius_along(p, d, t):
    """|p + t d| for unit d, as sqrt(rc^2 + (t + b)^2) (no cancellation of |p|^2)."""
    b = p @ d
    rc2 = np.sum((p - b * d) ** 2)
    return np.sqrt(rc2 + (t + b) ** 2)


def sphere_crossings(p, d, radii):
    """t (any sign) where p + t d crosses the spheres of `radii` about the centre."""
    b = p @ d
    rc = math.sqrt(np.sum((p - b * d) ** 2))
    radii = np.asarray(radii)
    ok = radii > rc
    half = np.sqrt((radii[ok] - rc) * (radii[ok] + rc))
    return np.concatenate([-b - half, -b + half])


def coefficients(r):
    """(kappa (n, 3), Rayleigh density (n,), Mie density (n,)) at radii r."""
    h = r - R
    inside = r <= TOP
    rho_r = np.where(inside, np.exp(-h / H_R), 0.0)
    rho_m = np.where(inside, np.exp(-h / H_M), 0.0)
    lo, peak, hi = TENT
    rho_o = np.clip(np.minimum((h - lo) / (peak - lo), (hi - h) / (hi - peak)), 0.0, None)
    kappa = rho_r[:, None] * B_R + rho_m[:, None] * B_ME + rho_o[:, None] * B_O
    return kappa, rho_r, rho_m


def panels(cuts, sub, nodes):
    """Gauss-Legendre (t, w) on each of `sub` equal parts of every [cuts[i], cuts[i+1]]."""
    x, w = np.polynomial.legendre.leggauss(nodes)
    edges = np.concatenate([np.linspace(a, b, sub + 1)[:-1] for a, b in zip(cuts[:-1], cuts[1:])]
                           + [cuts[-1:]])
    a, b = edges[:-1, None], edges[1:, None]
    return (0.5 * (b - a) * x + 0.5 * (b + a)), 0.5 * (b - a) * w, edges


def sun_depth(x, s, sub, nodes):
    """Per-channel tau from x toward the sun s to the top; None if the ground blocks it."""
    b = x @ s
    rc = math.sqrt(np.sum((x - b * s) ** 2))
    if b < 0 and rc < R:
        return None
    t_top = -b + math.sqrt((TOP - rc) * (TOP + rc))
    cuts = [0.0, t_top]
    if 0 < -b < t_top:
        cuts.append(-b)
    cuts.extend(t for t in sphere_crossings(x, s, R + SHELLS) if 0 < t < t_top)
    cuts = np.unique(cuts)
    t, w, _ = panels(cuts, sub, nodes)
    kappa, _, _ = coefficients(radius_along(x, s, t.ravel()))
    return (w.ravel()[:, None] * kappa).sum(0)


def shadow_crossings(p, v, s, radius):
    """t where p + t v crosses the cylinder of `radius` about the axis through the centre
    along s, on its night side (x.s < 0): |x|^2 - (x.s)^2 = radius^2."""
    q = p - (p @ s) * s
    u = v - (v @ s) * s
    a, b, c = u @ u, q @ u, (math.sqrt(q @ q) - radius) * (math.sqrt(q @ q) + radius)
    disc = b * b - a * c
    if a == 0 or disc < 0:
        return []
    root = math.sqrt(disc)
    # (The numerically stable pair of roots.)
    k = -(b + math.copysign(root, b))
    ts = [k / a, c / k] if k != 0 else [-b / a]
    return [t for t in ts if (p + t * v) @ s < 0]


def view_extent(p, v):
    """(start, end) of the view ray inside the top sphere and above the ground."""
    b = p @ v
    rc = math.sqrt(np.sum((p - b * v) ** 2))
    half = math.sqrt((TOP - rc) * (TOP + rc))
    start, end = max(0.0, -b - half), -b + half
    if rc < R and -b > 0:  # meets the ground ahead
        end = min(end, -b - math.sqrt((R - rc) * (R + rc)))
    return start, end


def radiance(p, v, s, sub, nodes):
    start, end = view_extent(p, v)
    cuts = [start, end]
    extra = list(sphere_crossings(p, v, R + SHELLS)) + [-(p @ v)]
    for radius in (R, R + TENT[0], R + TENT[1], R + TENT[2]):
        extra.extend(shadow_crossings(p, v, s, radius))
    cuts.extend(t for t in extra if start < t < end)
    cuts = np.unique(cuts)
    t, w, edges = panels(cuts, sub, nodes)
    x, wx = np.polynomial.legendre.leggauss(nodes)
    # tau at the pieces' starts, then at every node from its piece's start.
    kappa, rho_r, rho_m = coefficients(radius_along(p, v, t.ravel()))
    tau_piece = np.concatenate([np.zeros((1, 3)),
                                np.cumsum((w[:, :, None] * kappa.reshape(*t.shape, 3)).sum(1), 0)])
    a = edges[:-1, None, None]
    tt = t[:, :, None]
    inner_t = 0.5 * (tt - a) * x + 0.5 * (tt + a)
    inner_w = 0.5 * (tt - a) * wx
    k_inner, _, _ = coefficients(radius_along(p, v, inner_t.ravel()))
    tau_node = tau_piece[:-1, None, :] + (inner_w[..., None] * k_inner.reshape(*inner_t.shape, 3)).sum(2)
    tau_node = tau_node.reshape(-1, 3)
    mu = v @ s
    pr, pm = rayleigh_phase(mu), cornette_shanks(mu)
    total = np.zeros(3)
    for i, (ti, wi) in enumerate(zip(t.ravel(), w.ravel())):
        tau_sun = sun_depth(p + ti * v, s, sub, nodes)
        if tau_sun is None:
            continue
        source = B_R * rho_r[i] * pr + B_MS * rho_m[i] * pm
        total += wi * np.exp(-tau_node[i] - tau_sun) * source
    return E_SUN * total, np.exp(-tau_piece[-1])


def direction(elevation, azimuth):
    e, a = math.radians(elevation), math.radians(azimuth)
    d = np.array([math.cos(e) * math.sin(a), math.cos(e) * math.cos(a), math.sin(e)])
    return d / math.sqrt(d @ d)


def limb(altitude, tangent):
    """The elevation (degrees) at which a view from `altitude` grazes `tangent`."""
    return -math.degrees(math.acos((R + tangent) / (R + altitude)))


def views():
    """(name, altitude m, sun elevation, view elevation, view azimuth), degrees."""
    return [
        ("ground/zenith/sun30", 0.0, 30.0, 90.0, 0.0),
        ("ground/el1/toward_sun30", 0.0, 30.0, 1.0, 0.0),
        ("ground/el1/away_sun30", 0.0, 30.0, 1.0, 180.0),
        ("ground/el5/toward_sun2", 0.0, 2.0, 5.0, 0.0),
        ("ground/el5/away_sun2", 0.0, 2.0, 5.0, 180.0),
        ("ground/el0.1/toward_sun2", 0.0, 2.0, 0.1, 0.0),
        ("ground/el30.5/near_sun30", 0.0, 30.0, 30.5, 0.0),
        ("ground/el10/across_sun60", 0.0, 60.0, 10.0, 90.0),
        ("ground/el45_az120/sun10", 0.0, 10.0, 45.0, 120.0),
        ("twilight/zenith/sun-2", 0.0, -2.0, 90.0, 0.0),
        ("twilight/el20/toward_sun-6", 0.0, -6.0, 20.0, 0.0),
        ("h10km/horizontal_az30/sun10", 10_000.0, 10.0, 0.0, 30.0),
        ("h10km/el-5_to_ground/sun20", 10_000.0, 20.0, -5.0, 0.0),
        ("space100km/nadir/sun30", 100_000.0, 30.0, -90.0, 0.0),
        ("space100km/limb20km_az90/sun5", 100_000.0, 5.0, limb(100_000.0, 20_000.0), 90.0),
        ("space100km/limb5km_into_shadow/sun0", 100_000.0, 0.0, limb(100_000.0, 5_000.0), 180.0),
        ("space1000km/grazing_to_ground/sun15", 1_000_000.0, 15.0, limb(1_000_000.0, 0.0) - 0.5, 60.0),
    ]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default=DEFAULT_OUT)
    args = ap.parse_args()
    t0 = time.time()
    check_phases()
    worst = 0.0
    with jsonl.Writer(args.out) as out:
        for name, alt, sun_el, el, az in views():
            p = np.array([0.0, 0.0, R + alt])
            v, s = direction(el, az), direction(sun_el, 0.0)
            coarse, _ = radiance(p, v, s, 2, 16)
            fine, trans = radiance(p, v, s, 3, 20)
            rel = float(np.max(np.abs(coarse / fine - 1)))
            worst = max(worst, rel)
            if name == "ground/zenith/sun30":
                closed = np.exp(-(B_R * H_R * (1 - math.exp(-60 / 8)) + B_ME * H_M * (1 - math.exp(-50))
                                  + B_O * 15_000.0))
                assert np.max(np.abs(trans / closed - 1)) < 1e-13, (trans, closed)
            out.write({"name": name, "origin": [float(c) for c in p], "direction": [float(c) for c in v],
                       "sun": [float(c) for c in s],
                       "radiance": [jsonl.fmt(mpmath.mpf(float(c)), 17) for c in fine],
                       "transmittance": [jsonl.fmt(mpmath.mpf(float(c)), 17) for c in trans]})
            print(f"{name:40s} L = {fine[0]:.10e} {fine[1]:.10e} {fine[2]:.10e}  "
                  f"T_b = {trans[2]:.6e}  two resolutions agree to {rel:.1e}")
            sys.stdout.flush()
            if not rel < CHECK_REL:
                print("FAILED", name, rel, file=sys.stderr)
                sys.exit(1)
    print(f"wrote {args.out} ({out.count} lines); the two resolutions agree to {worst:.1e} "
          f"(required {CHECK_REL:.0e}); runtime {time.time() - t0:.1f} s")


if __name__ == "__main__":
    main()
