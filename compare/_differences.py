"""How the paper's beds differ from each other, and what a common shift can do.

The four beds of Table 1 pair up: the same pellets with three tubes or one
(TA1 - OA1, TA2 - OA2) and the same tubes with large or small pellets
(TA1 - TA2, OA1 - OA2). A model that gets every bed-to-bed difference right
can be off only by a common offset, which one global parameter removes; a
model whose differences are wrong cannot be fixed by any global setting
that shifts all beds alike. :func:`bed_differences` tabulates measured, the
paper's DigiCGP and ours; :func:`best_common_shift` gives the smallest
worst-bed error any common shift of ours can reach (the feasibility bound of
a calibration that moves all beds together).
"""

from __future__ import annotations

import math
from typing import Any, Mapping, Sequence

import numpy as np

__all__ = ["PAIRS", "bed_differences", "best_common_shift", "leave_one_out_rows", "DIFFERENCE_TARGETS"]

PAIRS: tuple[tuple[str, str, str], ...] = (
    ("TA1", "OA1", "two extra tubes, 8.6 mm pellets"),
    ("TA2", "OA2", "two extra tubes, 5.3 mm pellets"),
    ("TA1", "TA2", "pellet size, three tubes"),
    ("OA1", "OA2", "pellet size, one tube"),
)
"""The bed-to-bed differences of Table 1, with what differs."""

DIFFERENCE_TARGETS = {("TA1", "OA1"): ("at least +0.030", lambda d: d >= 0.030),
                      ("TA2", "OA2"): ("negative, as measured", lambda d: d < 0.0)}
"""Targets on our DigiCGP differences (measured: TA1 - OA1 = +0.050, TA2 - OA2 = -0.011)."""


def bed_differences(ours: Mapping[str, tuple[float, float, int]],
                    table1: Mapping[str, Mapping[str, float]],
                    percent: float = 3.0) -> list[dict[str, Any]]:
    """Bed-to-bed differences, measured, the paper's DigiCGP and ours.

    Parameters
    ----------
    ours : mapping of bed name to (mean, sd, n)
        Our DigiCGP bulk voidage per bed (sample sd over ``n`` repeats).
    table1 : mapping of bed name to a row with ``measured`` and ``digicgp``
    percent : float
        The per-bed error bound (default 3 %).

    Returns
    -------
    list of dict
        One row per pair of :data:`PAIRS` whose beds are both present:
        ``pair``, ``what``, ``measured``, ``paper_digicgp``, ``ours``,
        ``ours_se`` (standard error of our difference; NaN unless both
        beds have two or more repeats), ``shift_ok``
        (whether a common shift could still bring both beds within
        ``percent``: ``|ours - measured| <= percent/100 * (m_a + m_b)``),
        ``target`` and ``passed`` where the pair has a target.
    """
    rows = []
    for a, b, what in PAIRS:
        if a not in ours or b not in ours or a not in table1 or b not in table1:
            continue
        ma, mb = float(table1[a]["measured"]), float(table1[b]["measured"])
        pa, pb = float(table1[a]["digicgp"]), float(table1[b]["digicgp"])
        (oa, sa, na), (ob, sb, nb) = ours[a], ours[b]
        se = (math.sqrt(sa ** 2 / na + sb ** 2 / nb)
              if na > 1 and nb > 1 and math.isfinite(sa) and math.isfinite(sb) else math.nan)
        d_ours, d_meas = oa - ob, ma - mb
        row = {"pair": f"{a} - {b}", "what": what, "measured": d_meas, "paper_digicgp": pa - pb,
               "ours": d_ours, "ours_se": se,
               "shift_ok": bool(abs(d_ours - d_meas) <= percent / 100.0 * (ma + mb))}
        if (a, b) in DIFFERENCE_TARGETS:
            text, test = DIFFERENCE_TARGETS[(a, b)]
            row["target"] = text
            row["passed"] = bool(test(d_ours))
        rows.append(row)
    return rows


def best_common_shift(ours: Mapping[str, float], measured: Mapping[str, float]
                      ) -> tuple[float, float]:
    """The common shift ``s`` minimising ``max_i |ours_i + s - m_i| / m_i``.

    Returns ``(s, worst percent error)``. The worst error is convex in
    ``s``, so a bracketing search finds the minimum to 1e-9.

    >>> s, worst = best_common_shift({"A": 0.42, "B": 0.40}, {"A": 0.40, "B": 0.40})
    >>> round(s, 4), round(worst, 2)
    (-0.01, 2.5)
    """
    names = [n for n in ours if n in measured]
    if not names:
        return math.nan, math.nan
    o = np.array([ours[n] for n in names], float)
    m = np.array([measured[n] for n in names], float)

    def worst(s: float) -> float:
        return float(np.max(np.abs(o + s - m) / m))

    lo, hi = float(np.min(m - o)) - 1.0, float(np.max(m - o)) + 1.0
    for _ in range(200):
        a, b = lo + (hi - lo) / 3.0, hi - (hi - lo) / 3.0
        if worst(a) <= worst(b):
            hi = b
        else:
            lo = a
    s = 0.5 * (lo + hi)
    return s, 100.0 * worst(s)


def leave_one_out_rows(rows: Sequence[Mapping[str, Any]], percent: float = 3.0
                       ) -> list[dict[str, Any]]:
    """Leave-one-out rows of a calibration (``calibration.json``), judged.

    Each row's error is the simulated one where the left-out bed was packed
    at its fit (``simulated_percent_error``), else the response-surface
    prediction's (``percent_error``); ``passed`` = ``|error| <= percent``.
    """
    out = []
    for r in rows:
        r = dict(r)
        simulated = r.get("simulated_percent_error")
        use = simulated if simulated is not None and math.isfinite(float(simulated)) \
            else r.get("percent_error")
        r["judged_percent_error"] = float(use)
        r["judged_on"] = "packed at the fit" if use is simulated else "response surface"
        r["passed"] = bool(abs(float(use)) <= percent)
        out.append(r)
    return out
