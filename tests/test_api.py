"""The top-level API: lazy names resolve to the same objects whatever was imported first."""

import importlib
import inspect
import pkgutil
import subprocess
import sys

import dockfit


def test_lazy_names_survive_importing_every_submodule():
    for info in pkgutil.walk_packages(dockfit.__path__, "dockfit."):
        if info.name != "dockfit.__main__":
            importlib.import_module(info.name)
    for name in dockfit.__all__:
        obj = getattr(dockfit, name)
        if name == "theory":
            assert inspect.ismodule(obj)
        elif name != "__version__":
            assert not inspect.ismodule(obj), f"dockfit.{name} is shadowed by a submodule"


def test_import_dockfit_is_light():
    code = (
        "import sys, dockfit, dockfit.cli; "
        "heavy = [m for m in ('numpy', 'pandas', 'scipy', 'matplotlib', 'lmfit') if m in sys.modules]; "
        "print(','.join(heavy))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""
