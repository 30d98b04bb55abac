"""Load Rss6Plant.fmu's Python code from the FMU's own ``resources/python/`` folder.

Run by the FMU's binary (``runpy.run_path``, so this file itself never enters
``sys.modules``) in whatever interpreter it runs in: its own embedded one in a C or Rust
host, the host's in a Python host such as fmpy, where the project's packages (``models``,
``controller``, ``rss6``) may already be imported from a checkout or from another copy of
this FMU. :func:`load` therefore imports the FMU's copies with those names set aside,
checks that every module it got comes from the FMU, and puts the host's modules back: each
FMU copy runs its own code, and a moved or deleted checkout does not matter.
"""
import importlib
import sys
from pathlib import Path

SLAVE_MODULE = "rss6_plant_fmu"


def load(python_dir: str):
    """The slave module imported from ``python_dir`` (raises with the reason if it cannot)."""
    folder = Path(python_dir)
    names = {p.name.removesuffix(".py") for p in folder.iterdir()
             if p.suffix == ".py" or (p / "__init__.py").is_file()}

    def ours(module_name: str) -> bool:
        return module_name.partition(".")[0] in names

    hosts = {name: sys.modules.pop(name) for name in list(sys.modules) if ours(name)}
    sys.path.insert(0, str(folder))
    try:
        importlib.invalidate_caches()
        try:
            module = importlib.import_module(SLAVE_MODULE)
        except ModuleNotFoundError as error:
            raise ModuleNotFoundError(
                f"{error}: Rss6Plant.fmu needs a Python with exudyn and numpy; this one is "
                f"{sys.version.split()[0]} at {sys.prefix} with sys.path {sys.path[1:]} "
                f"(in a Python host, install them into the host's Python; in any other "
                f"host, set RSS6_PLANT_PYTHONPATH or RSS6_PLANT_LIBPYTHON: docs/fmus.md)"
            ) from None
        loaded = {name: sys.modules.pop(name) for name in list(sys.modules) if ours(name)}
        foreign = sorted(name for name, m in loaded.items()
                         if getattr(m, "__file__", None)
                         and not Path(m.__file__).resolve().is_relative_to(folder.resolve()))
        if foreign:
            raise ImportError(f"modules not from the FMU's resources: {foreign}")
        return module
    finally:
        sys.path.remove(str(folder))
        sys.modules.update(hosts)
