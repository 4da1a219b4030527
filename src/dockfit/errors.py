"""The one error hierarchy of dockfit.

Every failure that a user can cause (a bad file, a bad parameter, an unwritable folder)
is raised as a subclass of :class:`DockfitError`. The command line turns it into a single
line ``dockfit: error: <message>`` on stderr and the exit status of its class; only
``--debug`` shows a traceback. Anything else escaping is a bug in dockfit.

Exit statuses
-------------
====  =====================================================================
code  meaning
====  =====================================================================
0     success
1     internal error (a bug: please report it with ``--debug`` output)
2     usage error (bad command-line arguments), :class:`UsageError`
3     bad parameters (TOML, flags, metadata), :class:`ParameterError`
4     unreadable or malformed input file, :class:`InputError` and subclasses
5     the data cannot answer the question (no impact, no fit), :class:`AnalysisError`
6     output cannot be written, :class:`OutputError`
7     an optional feature is unavailable, :class:`FeatureUnavailableError`
====  =====================================================================
"""

from __future__ import annotations


class DockfitError(Exception):
    """Base class of every error that dockfit reports to a user.

    Parameters
    ----------
    message : str
        One sentence: what is wrong and what to do about it.
    """

    exit_code: int = 1

    def __init__(self, message: str) -> None:
        super().__init__(message)
        self.message = message

    def __str__(self) -> str:
        return self.message


class UsageError(DockfitError):
    """Bad command-line usage (unknown flag, malformed ``--vary``)."""

    exit_code = 2


class ParameterError(DockfitError):
    """Experiment parameters are missing, unknown, of the wrong type or out of range."""

    exit_code = 3


class InputError(DockfitError):
    """An input file cannot be read or does not hold what dockfit needs."""

    exit_code = 4


class FormatError(InputError):
    """An input file is not of the format it claims to be, or is corrupt."""


class TopicError(InputError):
    """The topics needed (poses, wrench) are missing or ambiguous in a recording."""


class CampaignError(InputError):
    """A campaign CSV or manifest is malformed."""


class SchedulerError(InputError):
    """A Dask scheduler named with ``--scheduler`` cannot be reached (exit 4)."""


class AnalysisError(DockfitError):
    """The data cannot answer the question (no impact found, a fit that cannot converge)."""

    exit_code = 5


class NoImpactError(AnalysisError):
    """No impact was found in the force trace."""


class OutputError(DockfitError):
    """An output file or folder cannot be written."""

    exit_code = 6


class FeatureUnavailableError(DockfitError):
    """An optional feature (PDF output, for example) needs a package that is not installed."""

    exit_code = 7


class DockfitWarning(UserWarning):
    """Warning category for partly usable data (dropouts, truncated files)."""
