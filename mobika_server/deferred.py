"""Library modules the daemon's imports pull in but nothing runs before it serves, executed at their first use."""

from __future__ import annotations

import importlib
import importlib.machinery
import importlib.util
import sys
import threading
import types
from typing import Any

# scipy's array-API layer (scipy._lib.array_api_compat.numpy, imported with scipy.sparse at the first approach, and
# with scipy.ndimage before serving where the compiled grid transforms are not built) copies numpy's namespace, which
# imports every submodule numpy loads on demand: the Fortran wrapper generator, the test tools, masked arrays,
# polynomials (~0.08 s of CPU); and scipy.ndimage imports scipy.special (~0.05 s) for two spline filters of its own.
# scipy's package itself (its test runner's imports, the version checks: ~0.02 s) runs with the first of these
# imports, nothing else before serving needing it. None of them is used while the daemon starts
# (tests/test_start_imports.py).
UNUSED_AT_START = ("numpy.f2py", "numpy.testing", "numpy.ma", "numpy.polynomial", "scipy", "scipy.special")

_locks: dict[str, threading.RLock] = {}  # per deferred module: held while its code runs
_loading: set[str] = set()


class _Deferred(types.ModuleType):
    """A module whose code runs at the first access to one of its attributes, once, whichever thread comes first
    (another waits until it is loaded, as an import would). Its ``__spec__`` alone, which an import statement
    reads, runs nothing."""

    def __getattribute__(self, attr: str) -> Any:
        spec = types.ModuleType.__getattribute__(self, "__spec__")
        if attr == "__spec__":
            return spec
        with _locks[spec.name]:
            if type(self) is _Deferred:
                if spec.name in _loading:  # the module's own code, or an import it makes, asking while it runs
                    return types.ModuleType.__getattribute__(self, attr)
                _run(self, spec)
        return getattr(self, attr)


def _run(module: types.ModuleType, spec: Any) -> None:
    _loading.add(spec.name)
    try:
        spec.loader.exec_module(module)
    except BaseException:
        sys.modules.pop(spec.name, None)  # as a failed import leaves it: the next import tries again
        raise
    finally:
        _loading.discard(spec.name)
    object.__setattr__(module, "__class__", types.ModuleType)


def defer(name: str) -> None:
    """Put the module ``name`` in ``sys.modules`` and on its package, its code not run until an attribute of it is
    used; nothing if it is loaded already or not installed. Its package is imported now, unless it is deferred
    itself: then its code does not run either (the module is found on the package's path)."""
    if name in sys.modules:
        return
    package, _, child = name.rpartition(".")
    parent = importlib.import_module(package) if package else None
    if parent is not None and type(parent) is _Deferred:  # find_spec would run the package's code for its __path__
        spec = importlib.machinery.PathFinder.find_spec(name, parent.__spec__.submodule_search_locations)
    else:
        spec = importlib.util.find_spec(name)
    if spec is None or spec.loader is None:
        return
    module = importlib.util.module_from_spec(spec)
    _locks[name] = threading.RLock()
    module.__class__ = _Deferred
    sys.modules[name] = module
    if parent is not None:
        setattr(parent, child, module)


def loaded(name: str) -> bool:
    """Whether the module ``name`` has been imported and its code run (a deferred one not yet used: False)."""
    module = sys.modules.get(name)
    return module is not None and type(module) is not _Deferred


def defer_unused_at_start() -> None:
    """Defer UNUSED_AT_START (``launch.main`` does, before the CLI's imports)."""
    for name in UNUSED_AT_START:
        defer(name)
