"""The HTML kit of the report pages: style sheet, number formats, tables, figures.

Shared by :func:`compare.write_report` and :func:`compare.write_validation`;
every page is self-contained (figures embedded as base64 PNG).
"""

from __future__ import annotations

import base64
import html
import math
from typing import Any, Iterable

__all__ = ["SOURCE_LABELS", "CSS", "source_label", "num", "text", "pm", "table", "img"]

SOURCE_LABELS: dict[str, str] = {"digicgp": "DigiCGP", "digipac": "DigiPac", "measured": "measured"}
"""How tables, legends and captions name a bed's ``source``; other sources show as they are."""


def source_label(source: str) -> str:
    """``"DigiCGP"`` for ``"digicgp"``, and so on; an unknown source unchanged.

    >>> source_label("digipac"), source_label("other")
    ('DigiPac', 'other')
    """
    return SOURCE_LABELS.get(source, source)


def num(v: Any, digits: int = 3) -> str:
    if v is None:
        return "&ndash;"
    try:
        x = float(v)
    except (TypeError, ValueError):
        return html.escape(str(v))
    return f"{x:.{digits}f}" if math.isfinite(x) else "&ndash;"


def text(v: Any) -> str:
    return "&ndash;" if v is None else html.escape(str(v))


def pm(mean: float, sd: float, n: int, digits: int = 3) -> str:
    if not math.isfinite(mean):
        return "&ndash;"
    sd_txt = f" &plusmn; {sd:.{digits}f}" if math.isfinite(sd) else ""
    return f"{mean:.{digits}f}{sd_txt} <span class='n'>(n={n})</span>"


def table(headers: Iterable[str], rows: Iterable[Iterable[str]], *, table_id: str,
           caption: str) -> str:
    head = "".join(f"<th>{h}</th>" for h in headers)
    body = "\n".join("<tr>" + "".join(f"<td>{c}</td>" for c in r) + "</tr>" for r in rows)
    return (f"<table id='{table_id}'><caption>{caption}</caption>\n<thead><tr>{head}</tr></thead>\n"
            f"<tbody>\n{body}\n</tbody></table>")


def img(png: bytes, alt: str, img_id: str) -> str:
    data = base64.b64encode(png).decode("ascii")
    return f"<figure><img class='plot' id='{img_id}' alt='{html.escape(alt)}' src='data:image/png;base64,{data}'>" \
           f"<figcaption>{html.escape(alt)}</figcaption></figure>"


CSS = """
body{font-family:DejaVu Sans,Helvetica,Arial,sans-serif;margin:1.5em auto;max-width:1100px;color:#111;
line-height:1.4;padding:0 1em}
h1{font-size:1.5em;margin-bottom:.2em}h2{font-size:1.15em;margin-top:1.6em;border-bottom:1px solid #ccc}
table{border-collapse:collapse;margin:.6em 0 1em;font-size:.9em}
caption{caption-side:bottom;text-align:left;font-size:.85em;color:#444;padding-top:.3em}
th,td{border:1px solid #bbb;padding:.25em .5em;text-align:right}th{background:#f1f1f1}
td:first-child,th:first-child{text-align:left}.n{color:#666;font-size:.85em}
figure{margin:.5em 0 1.2em}img.plot{max-width:100%;height:auto;border:1px solid #ddd}
figcaption{font-size:.85em;color:#444}.note{font-size:.9em;color:#333}code{font-size:.95em}
"""
