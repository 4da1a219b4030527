"""A campaign as arrays: the measured columns, their errors and the inputs of the models."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, fields
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from dockfit import theory as T  # noqa: N812

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd

    from dockfit.campaign import Campaign

__all__ = ["CampaignArrays", "spring_groups"]

FArr = NDArray[np.float64]


@dataclass
class CampaignArrays:
    """The campaign's columns as float arrays (NaN where unknown), SI units.

    Attributes
    ----------
    case : list of str
        Labels.
    m_c, m_t, m_pt, k_cp, u0 : ndarray
        Inputs (kg, N/m, m/s).
    uf, t_imp, t_tot : ndarray
        Measured separation speed (m/s), impact and total times (s).
    se_u0, se_uf, se_t_imp, se_t_tot : ndarray
        Their one-sigma standard errors where the campaign gives them.
    p, k_c, b_c, k_i, b_i, b_i_frac, d_dc, t_d : ndarray
        Optional parameter columns (the campaign's nominal values; ``p`` and ``b_c`` are
        never used as known by the fit).
    mu_slow : ndarray
        Slow-mode mass of the pretensioned spring (:func:`dockfit.theory.slow_mode_mass`), kg.
    mu : ndarray
        Two-body mass of eq. 22, kg (the paper's model).
    """

    case: list[str]
    m_c: FArr
    m_t: FArr
    m_pt: FArr
    k_cp: FArr
    u0: FArr
    uf: FArr
    t_imp: FArr
    t_tot: FArr
    se_u0: FArr
    se_uf: FArr
    se_t_imp: FArr
    se_t_tot: FArr
    p: FArr
    k_c: FArr
    b_c: FArr
    k_i: FArr
    b_i: FArr
    b_i_frac: FArr
    d_dc: FArr
    t_d: FArr
    mu_slow: FArr = field(init=False)
    mu: FArr = field(init=False)

    def __post_init__(self) -> None:
        self.mu_slow = np.asarray(T.slow_mode_mass(self.m_c, self.m_t, self.m_pt), dtype=float)
        self.mu = np.asarray(T.two_body_mass(self.m_c, self.m_t), dtype=float)

    @classmethod
    def from_campaign(cls, campaign: Campaign) -> CampaignArrays:
        """Read the arrays from a :class:`dockfit.campaign.Campaign` (no pandas needed).

        Parameters
        ----------
        campaign : Campaign
            The campaign.

        Returns
        -------
        CampaignArrays
            The arrays.
        """
        return cls._from_columns(campaign.cases, campaign.column)

    @classmethod
    def from_table(cls, t: pd.DataFrame) -> CampaignArrays:
        """Read the arrays from a campaign table (:attr:`dockfit.campaign.Campaign.table`).

        Parameters
        ----------
        t : pandas.DataFrame
            The campaign table.

        Returns
        -------
        CampaignArrays
            The arrays.
        """

        def col(name: str) -> FArr:
            if name not in t:
                return np.full(len(t), np.nan)
            return np.asarray(t[name].to_numpy(dtype=float), dtype=float)

        return cls._from_columns([str(c) for c in t["case"]], col)

    @classmethod
    def _from_columns(cls, case: list[str], col: Callable[[str], FArr]) -> CampaignArrays:
        return cls(
            case=case,
            m_c=col("m_c"),
            m_t=col("m_t"),
            m_pt=col("m_pt"),
            k_cp=col("k_cp"),
            u0=col("u_rel_0"),
            uf=col("u_rel_f"),
            t_imp=col("t_imp"),
            t_tot=col("t_tot"),
            se_u0=col("u_rel_0_stderr"),
            se_uf=col("u_rel_f_stderr"),
            se_t_imp=col("t_imp_stderr"),
            se_t_tot=col("t_tot_stderr"),
            p=col("p"),
            k_c=col("k_c"),
            b_c=col("b_c"),
            k_i=col("k_i"),
            b_i=col("b_i"),
            b_i_frac=col("b_i_frac"),
            d_dc=col("d_dc"),
            t_d=col("t_d"),
        )

    def subset(self, idx: Sequence[int]) -> CampaignArrays:
        """The rows ``idx`` (in that order).

        Parameters
        ----------
        idx : sequence of int
            Row indices.

        Returns
        -------
        CampaignArrays
            A new object.
        """
        ix = np.asarray(idx, dtype=int)
        kw: dict[str, Any] = {}
        for f in fields(self):
            if not f.init:
                continue
            v = getattr(self, f.name)
            kw[f.name] = [v[i] for i in ix] if isinstance(v, list) else v[ix]
        return CampaignArrays(**kw)

    def __len__(self) -> int:
        return len(self.case)

    def value(self, name: str, i: int) -> float | None:
        """One cell as a float, None where unknown.

        Parameters
        ----------
        name : str
            Attribute name.
        i : int
            Row.

        Returns
        -------
        float or None
            The value.
        """
        v = float(getattr(self, name)[i])
        return v if math.isfinite(v) else None


def spring_groups(d: CampaignArrays) -> list[tuple[float, list[int]]]:
    """The springs of a campaign: one per distinct nominal ``k_cp``, in increasing order.

    Parameters
    ----------
    d : CampaignArrays
        The campaign.

    Returns
    -------
    list of (float, list of int)
        ``(k_cp, row indices)``.
    """
    out: dict[float, list[int]] = {}
    for i, k in enumerate(d.k_cp):
        out.setdefault(float(k), []).append(i)
    return sorted(out.items())
