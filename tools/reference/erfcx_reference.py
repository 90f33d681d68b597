"""Reference values of erfcx(x) = e^(x^2)*erfc(x) at 50 digits with mpmath, for the test of
the lanes' erfcx (crates/aerial/src/lanes/mod.rs): 2001 evenly spaced points of [0, 8],
each interval end of the table and its neighbours, and tiny arguments. Each line:
x (repr of the double) and erfcx(x) to 25 significant digits.

Run: python3 tools/reference/erfcx_reference.py > crates/aerial/src/lanes/erfcx_reference.txt
"""
import math

import mpmath as mp

mp.mp.dps = 50

xs = {i * 8.0 / 2000 for i in range(2001)}
for j in range(33):
    end = j / 4
    xs.update({end, math.nextafter(end, 0.0), math.nextafter(end, 9.0)})
xs.update({2.0**-e for e in range(10, 1075, 7)})
for x in sorted(v for v in xs if 0.0 <= v <= 8.0):
    value = mp.exp(mp.mpf(x) ** 2) * mp.erfc(mp.mpf(x))
    print(repr(x), mp.nstr(value, 25))
