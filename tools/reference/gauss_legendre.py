"""Nodes and weights of the Gauss-Legendre rules hard-coded in
crates/aerial/src/depth/gauss_legendre.rs, at 40 digits with mpmath.

Run: python3 tools/reference/gauss_legendre.py [n ...]   (default: 8)
"""
import sys

import mpmath as mp

mp.mp.dps = 40


def rule(n):
    p = lambda t: mp.legendre(n, t)
    out = []
    for i in range(n):
        x = mp.cos(mp.pi * (i + 0.75) / (n + 0.5))
        for _ in range(60):
            x = x - p(x) / mp.diff(p, x)
        w = 2 / ((1 - x**2) * mp.diff(p, x) ** 2)
        if x > 0:
            out.append((x, w))
    return out


for n in [int(a) for a in sys.argv[1:]] or [8]:
    print(f"// {n}-point rule: (node, weight) for the positive nodes")
    for x, w in rule(n):
        print(f"    ({mp.nstr(x, 20)}, {mp.nstr(w, 20)}),")
