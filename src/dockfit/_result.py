"""The one shape every dockfit result has (lmfit's ``ModelResult``, python-control's
``TimeResponseData``).

A result is a dataclass of plain numbers and arrays with

* ``to_dict()``: the command's JSON object (JSON-able, SI);
* ``summary() -> dict``: the headline numbers (JSON-able), a subset of ``to_dict()``;
* ``fit_report() -> str``: the text the command prints;
* ``_repr_html_()``: the notebook view (by default the summary as a table);
* ``to_pandas(kind=None)``: one of its tables as a DataFrame (pandas imported there), the
  kinds listed in ``table_kinds``;
* ``plot(kind=None, ax=None, **kwargs)``: one of its figures, forwarded to
  :func:`dockfit.plotting.plot_result` (matplotlib imported there), the kinds listed in
  ``plot_kinds``.

Subclasses set ``table_kinds`` (kind -> name of the method that builds that table) and
define ``to_dict``, ``summary`` and ``fit_report``; the dispatch lives here, once.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, ClassVar

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd
    from matplotlib.figure import Figure

__all__ = ["ResultBase"]


class ResultBase:
    """Mixin of the shared result interface; see the module docstring."""

    #: Table kinds of :meth:`to_pandas`, the first the default: kind -> method name.
    table_kinds: ClassVar[dict[str, str]] = {}

    def to_dict(self) -> dict[str, Any]:
        """Return the JSON object of the command that made this result.

        Returns
        -------
        dict
            JSON-able, SI.
        """
        raise NotImplementedError

    def summary(self) -> dict[str, Any]:
        """Return the headline numbers (JSON-able).

        Returns
        -------
        dict
            A subset of :meth:`to_dict`.
        """
        return self.to_dict()

    def fit_report(self) -> str:
        """Return the text report (what the command prints).

        Returns
        -------
        str
            Multi-line text.
        """
        from dockfit.printfuncs import dict_report

        return dict_report(type(self).__name__, self.summary())

    def _repr_html_(self) -> str:
        from dockfit.printfuncs import dict_html

        return dict_html(type(self).__name__, self.summary())

    @classmethod
    def plot_kinds(cls) -> tuple[str, ...]:
        """Return the figure kinds :meth:`plot` draws, the first the default.

        Returns
        -------
        tuple of str
            The kinds.
        """
        from dockfit.plotting import plot_kinds

        return plot_kinds(cls.__name__)

    def to_pandas(self, kind: str | None = None) -> pd.DataFrame:
        """Return one of the result's tables as a DataFrame.

        Parameters
        ----------
        kind : str, optional
            One of :attr:`table_kinds` (default: the first).

        Returns
        -------
        pandas.DataFrame
            SI columns; units in ``attrs["units"]`` where the table has them.
        """
        kinds = type(self).table_kinds
        if not kinds:
            raise NotImplementedError(f"{type(self).__name__} has no tables")
        name = next(iter(kinds)) if kind is None else kind
        if name not in kinds:
            raise ValueError(
                f"unknown table kind {name!r} of {type(self).__name__}; "
                f"choose one of {', '.join(kinds)}"
            )
        frame: pd.DataFrame = getattr(self, kinds[name])()
        return frame

    def plot(self, kind: str | None = None, ax: Any = None, **kwargs: Any) -> Figure:
        """Draw one of the result's figures (see :meth:`plot_kinds`).

        Parameters
        ----------
        kind : str, optional
            The figure (default: the first of :meth:`plot_kinds`).
        ax : matplotlib Axes or sequence of Axes, optional
            Where to draw; a new figure when omitted.
        **kwargs
            Passed to the plotting function.

        Returns
        -------
        matplotlib.figure.Figure
            The figure drawn into.
        """
        from dockfit.plotting import plot_result

        return plot_result(self, kind, ax=ax, **kwargs)
