"""The paper's printed model values: loading them, and comparing ours with them.

A campaign CSV may have a companion ``<stem>_printed.csv`` (the paper's printed model
columns, one row per case). :func:`load_printed` reads it (the report's only input besides
the campaign); :func:`compare_with_printed` lists, per case and quantity, our value beside
the printed one and whether they differ by more than the printed rounding.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from dockfit.report._numbers import as_float

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd

    from dockfit.campaign import Campaign
    from dockfit.report.predictions import CasePrediction, Predictions

__all__ = [
    "PrintedDifference",
    "PrintedValues",
    "compare_with_printed",
    "load_printed",
    "printed_for",
]

#: Half a unit of the last printed digit: differences below this are rounding.
ROUNDING = {"u_rel_f": 0.005e-3, "t_imp": 0.005, "t_tot": 0.005}


@dataclass(frozen=True)
class PrintedValues:
    """The printed model columns of a campaign (SI), indexed by case.

    Attributes
    ----------
    frame : pandas.DataFrame
        Indexed by ``case``; columns such as ``u_rel_f_sim``, ``t_imp_theory``,
        ``t_tot_estimate`` and the printed errors ``e_*_pct``.
    """

    frame: pd.DataFrame

    def value(self, case: str, column: str) -> float:
        """One printed value.

        Parameters
        ----------
        case : str
            Case label.
        column : str
            Column of the printed table.

        Returns
        -------
        float
            The value; NaN when the case or column is not printed.
        """
        if case not in self.frame.index or column not in self.frame.columns:
            return math.nan
        return as_float(self.frame.loc[case, column])

    def column(self, cases: list[str], column: str, scale: float = 1.0) -> list[float]:
        """One printed column over the given cases, times ``scale`` (NaN where not printed).

        Parameters
        ----------
        cases : list of str
            Case labels, in table order.
        column : str
            Column of the printed table.
        scale : float, optional
            Factor (``1e3`` for m/s -> mm/s).

        Returns
        -------
        list of float
            One value per case.
        """
        return [self.value(c, column) * scale for c in cases]


@dataclass(frozen=True)
class PrintedDifference:
    """One model value of ours beside the paper's printed one.

    Attributes
    ----------
    case : str
        Case label.
    quantity : str
        The table column compared (with its display unit, e.g. ``"t_imp sim (s)"``).
    printed : float
        The printed value, SI.
    ours : float
        Our value, SI.
    beyond_rounding : bool
        Whether they differ by more than half a unit of the printed last digit.
    why : str
        The known reason for the difference (empty when within rounding).
    """

    case: str
    quantity: str
    printed: float
    ours: float
    beyond_rounding: bool
    why: str

    @property
    def scale(self) -> float:
        """Factor from SI to the quantity's display unit (1e3 for mm/s, else 1)."""
        return 1e3 if "mm/s" in self.quantity else 1.0

    @property
    def difference_pct(self) -> float:
        """``100 (ours - printed) / printed``; NaN when the printed value is 0."""
        a, b = self.printed, self.ours
        return 100 * (b - a) / a if a else math.nan


def load_printed(campaign_path: str | Path | None) -> pd.DataFrame | None:
    """Load the companion ``<stem>_printed.csv`` of a campaign CSV (printed model columns).

    Parameters
    ----------
    campaign_path : path-like or None
        The campaign file.

    Returns
    -------
    pandas.DataFrame or None
        Indexed by ``case``; None when there is no companion file.
    """
    import pandas as pd

    if campaign_path is None:
        return None
    p = Path(campaign_path)
    comp = p.with_name(f"{p.stem}_printed.csv")
    if not comp.is_file():
        return None
    try:
        df = pd.read_csv(comp, dtype={"case": str})
    except (OSError, ValueError):
        return None
    if "case" not in df:
        return None
    return df.set_index("case")


def printed_for(campaign: Campaign, printed: pd.DataFrame | None = None) -> PrintedValues | None:
    """The printed values to compare a campaign with.

    Parameters
    ----------
    campaign : Campaign
        The campaign.
    printed : pandas.DataFrame, optional
        Printed columns indexed by case; default: the campaign CSV's companion
        ``<stem>_printed.csv`` when there is one (manifests have none).

    Returns
    -------
    PrintedValues or None
        None when there is nothing printed to compare with.
    """
    src = campaign.source
    if printed is None and src is not None and src.suffix.lower() == ".csv":
        printed = load_printed(src)
    return PrintedValues(printed) if printed is not None else None


#: (quantity, printed column, our CasePrediction attribute, why they may differ)
_COMPARED = (
    (
        "u_rel_f sim (mm/s)",
        "u_rel_f_sim",
        "u_rel_f_sim",
        "our simulator vs the paper's Simulink model",
    ),
    (
        "t_imp theory (s)",
        "t_imp_theory",
        "t_imp_theory",
        "eq. 14 with the printed k_c does not give the printed value (data/paper/README.md, item 2)",
    ),
    (
        "t_imp sim (s)",
        "t_imp_sim",
        "t_imp_sim",
        "contact model and k_i, b_i of the paper's simulation are not given; ours ends the contact when the force returns to zero",
    ),
    (
        "t_tot estimate (s)",
        "t_tot_estimate",
        "t_tot_estimate",
        "d_dc is not printed: ours is identified from the experiments; the printed estimates imply 10.2-10.5 mm (README item 5)",
    ),
)


def _difference(
    case: str, pred: CasePrediction, printed: PrintedValues, spec: tuple[str, str, str, str]
) -> PrintedDifference | None:
    """Our value of one quantity beside the printed one; None when either is unknown."""
    quantity, column, attr, why = spec
    a = printed.value(case, column)
    b = float(getattr(pred, attr))
    if not (math.isfinite(a) and math.isfinite(b)):
        return None
    beyond = abs(a - b) > ROUNDING.get(quantity.split()[0], 0.005)
    return PrintedDifference(case, quantity, a, b, beyond, why if beyond else "")


def compare_with_printed(
    predictions: Predictions, printed: PrintedValues
) -> list[PrintedDifference]:
    """Our model values beside the printed ones, for every case and quantity both give.

    Parameters
    ----------
    predictions : Predictions
        Our model columns.
    printed : PrintedValues
        The printed ones.

    Returns
    -------
    list of PrintedDifference
        Case by case (campaign order), quantities in Table 1, 2, 3 order.
    """
    out: list[PrintedDifference] = []
    for case, pred in predictions.cases.items():
        for spec in _COMPARED:
            d = _difference(case, pred, printed, spec)
            if d is not None:
                out.append(d)
    return out
