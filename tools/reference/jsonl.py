"""Writing reference data as JSON Lines, shared by the generators in this folder.

Every generator writes one JSON object per line, compact (no spaces), with its input
doubles as JSON numbers (Python's repr, which round-trips) and its high-precision results
as strings of FIGURES significant digits (fmt), so that the Rust tests parse them without
loss: "0" for an exact zero, "inf" for an infinite value.
"""
import json
import os

import mpmath

FIGURES = 25  # significant digits of every written high-precision value


def fmt(x, figures=FIGURES):
    """An mpmath value as a string of `figures` significant digits ("0", "inf")."""
    if x == 0:
        return "0"
    if mpmath.isinf(x):
        return "inf"
    return mpmath.nstr(x, figures)


class Writer:
    """`with Writer(path) as w: w.write({...})`: one compact JSON object per line, the
    folder made if needed; `w.count` lines written."""

    def __init__(self, path):
        self.path = path
        self.count = 0
        self._fh = None

    def __enter__(self):
        os.makedirs(os.path.dirname(os.path.abspath(self.path)), exist_ok=True)
        self._fh = open(self.path, "w")
        return self

    def write(self, obj):
        self._fh.write(json.dumps(obj, separators=(",", ":")) + "\n")
        self.count += 1

    def __exit__(self, *exc):
        self._fh.close()
        return False
