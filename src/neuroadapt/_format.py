"""Numbers for people: tables in reports round to a few significant digits (the CSV
files keep full precision)."""

from __future__ import annotations

import math


def fmt_number(v: float, sig: int = 4) -> str:
    """``v`` to ``sig`` significant digits: positional from 1e-4 to 1e6 (thousands
    grouped by a thin space), otherwise in exponent form.

    >>> fmt_number(11375.4), fmt_number(0.00059494), fmt_number(2.0), fmt_number(3.2e-7)
    ('11\u2009380', '0.0005949', '2', '3.2e-07')
    """
    if v == 0 or not math.isfinite(v):
        return f"{v:g}"
    e = math.floor(math.log10(abs(v)))
    if not -4 <= e < 6:
        return f"{v:.{sig}g}"
    rounded = float(f"{v:.{sig}g}")
    e = math.floor(math.log10(abs(rounded)))  # 9999.7 rounds up to 10 000
    text = f"{rounded:,.{max(0, sig - 1 - e)}f}"
    if "." in text:
        text = text.rstrip("0").rstrip(".")
    return text.replace(",", "\u2009")


def fmt(v) -> str:
    """A table cell for people: floats by :func:`fmt_number`, an em dash for missing."""
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "—"
    if isinstance(v, float):
        return fmt_number(v)
    return str(v)
