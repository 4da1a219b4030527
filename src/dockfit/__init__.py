"""dockfit: analysis and parameter identification for robotic impact docking.

The method is that of Mitros, Rekleitis, Patsiaouras and Papadopoulos, "Impedance control
design for on-orbit docking using an analytical and experimental approach". Equation
numbers in docstrings are the paper's.

The top-level names are imported lazily so that ``import dockfit`` (and the CLI's
start-up) stays light; see :data:`__all__`. The submodules ``dockfit.design`` and
``dockfit.identify`` are modules (``from dockfit.design import design``): no top-level
function shares a submodule's name, so import order can never change what a name means.
"""

TYPE_CHECKING = False
if TYPE_CHECKING:
    from typing import Any

__version__ = "0.1.0"

_LAZY = {
    "Params": "dockfit.params",
    "load_params_toml": "dockfit.params",
    "theory": "dockfit.theory",
    "open_recording": "dockfit.io",
    "Recording": "dockfit.io",
    "simulate": "dockfit.sim",
    "sweep": "dockfit.sim",
    "SimResult": "dockfit.sim",
    "analyze": "dockfit.analysis",
    "RunAnalysis": "dockfit.analysis",
    "load_campaign": "dockfit.pipeline.manifest",
    "identify_campaign": "dockfit.identify",
    "montecarlo": "dockfit.uncertainty",
    "MonteCarloResult": "dockfit.uncertainty",
}

__all__ = ["__version__", *sorted(_LAZY)]


def __getattr__(name: str) -> "Any":
    mod = _LAZY.get(name)
    if mod is None:
        raise AttributeError(f"module 'dockfit' has no attribute {name!r}")
    import importlib

    if name == "theory":
        return importlib.import_module(mod)
    module = importlib.import_module(mod)
    return getattr(module, name)


def __dir__() -> list[str]:
    return list(__all__)
