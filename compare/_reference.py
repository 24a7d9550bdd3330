"""The paper's reference values (Table 1 and the radial features of section 5).

The data live in the repository's ``data/reference/`` folder (see its
README); :func:`data_dir` finds it, or the folder named by the environment
variable ``BEDSCAN_DATA``.
"""

from __future__ import annotations

import importlib.resources
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from ._errors import BedscanError

__all__ = ["Reference", "load_reference", "percent_error", "data_dir"]


def data_dir() -> Path:
    """bedscan's data folder: bed specs, reference tables, samples.

    ``$BEDSCAN_DATA`` when set; else the installed package ``bedscan_data``
    (the repository's ``data/``, shipped in the wheel), found with
    :mod:`importlib.resources`; else, in a source tree whose install predates
    that package, the ``data/`` folder beside the packages.
    """
    env = os.environ.get("BEDSCAN_DATA")
    if env:
        path = Path(env)
        if not path.is_dir():
            raise BedscanError(f"{path}: BEDSCAN_DATA names no folder")
        return path
    try:
        path = Path(str(importlib.resources.files("bedscan_data")))
    except ModuleNotFoundError:
        path = Path(__file__).resolve().parent.parent / "data"
    if not (path / "beds").is_dir():
        raise BedscanError(
            f"{path}: bedscan data folder not found or incomplete (no beds/); reinstall "
            "bedscan, or set BEDSCAN_DATA to a copy of the repository's data/ folder")
    return path


@dataclass(frozen=True)
class Reference:
    """Reference values of the seed paper.

    Attributes
    ----------
    table1 : pandas.DataFrame
        One row per bed (TA1, TA2, OA1, OA2), indexed by ``bed``.
    radial_features : pandas.DataFrame
        Wall minima and tube peaks quoted in the text.
    """

    table1: pd.DataFrame
    radial_features: pd.DataFrame

    def bed(self, name: str) -> pd.Series:
        """Table 1 row of bed ``name``."""
        if name not in self.table1.index:
            raise BedscanError(f"unknown reference bed {name!r}; known: {list(self.table1.index)}")
        return self.table1.loc[name]


def load_reference(folder: str | os.PathLike | None = None) -> Reference:
    """Load Table 1 and the radial features.

    Examples
    --------
    >>> ref = load_reference()
    >>> float(ref.bed("TA1")["measured"])
    0.409
    """
    folder = Path(folder) if folder is not None else data_dir() / "reference"
    try:
        table1 = pd.read_csv(folder / "table1.csv").set_index("bed")
        features = pd.read_csv(folder / "radial_features.csv")
    except (OSError, ValueError, KeyError) as exc:
        raise BedscanError(f"{folder}: cannot read reference tables ({exc})") from None
    return Reference(table1=table1, radial_features=features)


def percent_error(predicted, measured):
    """Bulk voidage error as the paper's Table 1 reports it.

    ``100 (predicted - measured) / measured``.

    Examples
    --------
    >>> round(percent_error(0.422, 0.409), 2)
    3.18
    """
    predicted = np.asarray(predicted, dtype=np.float64)
    measured = np.asarray(measured, dtype=np.float64)
    out = 100.0 * (predicted - measured) / measured
    return float(out) if out.ndim == 0 else out
