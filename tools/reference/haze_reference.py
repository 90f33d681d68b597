"""Reference transmittances at 50 digits with mpmath for the test of Beer's law as powers of
one exponential (`CommonBase`, crates/aerial/src/scatter/haze.rs): e^(-k_c*tau) for the
chapter's extinction ratios k = (3, 7.5, 60) (exact in binary, so e^(-k*tau) is taken of
the exact product), at 3001 depths tau log-spread from 1e-300 to 1000/60 (k*tau to 1000,
past where the powers hand over to one exp per channel and where T underflows), plus the
depths around the hand-over (g*tau*max(n) = 708, g = 1.5, max(n) = 40).

Each line: tau (repr of the double) and e^(-3 tau), e^(-7.5 tau), e^(-60 tau) to 25
significant digits (0 below 1e-320, where the test compares absolutely).

Run: python3 tools/reference/haze_reference.py > crates/aerial/src/scatter/haze_reference.txt
"""
import math

import mpmath as mp

mp.mp.dps = 50

taus = {10 ** (-300 + i * (300 + math.log10(1000 / 60)) / 3000) for i in range(3001)}
edge = 708 / (1.5 * 40)
for i in range(-20, 21):
    taus.add(edge * (1 + i * 1e-6))
for tau in sorted(taus):
    values = []
    for k in (3, 7.5, 60):
        t = mp.exp(-mp.mpf(k) * mp.mpf(tau))
        values.append("0" if t < mp.mpf(10) ** -320 else mp.nstr(t, 25))
    print(repr(tau), *values)
