"""placeholder"""

from pathlib import Path


def guess_can_open(path: Path) -> bool:
    """Placeholder.

    Parameters
    ----------
    path : Path
        A path.

    Returns
    -------
    bool
        False.
    """
    return False
