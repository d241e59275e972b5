"""A deferred module runs its code at its first use, once, whichever thread uses it first; a failing one is retried."""

from __future__ import annotations

import importlib
import sys
import threading
from pathlib import Path

import pytest

from mobika_server.deferred import defer, loaded

SLOW = """
import time
RUNS = getattr(__import__("builtins"), "_deferred_runs", [])
RUNS.append(__name__)
time.sleep(0.2)  # a second thread asks while this runs
from .part import VALUE
DONE = True
"""


@pytest.fixture
def package(tmp_path: Path, monkeypatch: pytest.MonkeyPatch):
    """A package ``dpkg`` with a slow submodule ``dpkg.slow`` (importing ``dpkg.part``) and a broken ``dpkg.bad``."""
    root = tmp_path / "dpkg"
    root.mkdir()
    (root / "__init__.py").write_text("")
    (root / "slow").mkdir()
    (root / "slow" / "__init__.py").write_text(SLOW)
    (root / "slow" / "part.py").write_text("VALUE = 42\n")
    (root / "bad.py").write_text("raise RuntimeError('broken')\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    runs: list[str] = []
    monkeypatch.setattr("builtins._deferred_runs", runs, raising=False)
    yield runs
    for name in [m for m in sys.modules if m == "dpkg" or m.startswith("dpkg.")]:
        del sys.modules[name]


def test_a_deferred_module_runs_at_its_first_use_and_an_import_gives_the_same_module(package):
    defer("dpkg.slow")
    assert "dpkg.slow" in sys.modules and not loaded("dpkg.slow")
    assert package == []
    module = importlib.import_module("dpkg.slow")
    assert package == [] and not loaded("dpkg.slow")  # an import statement alone runs nothing
    import dpkg

    assert dpkg.slow is module
    assert module.VALUE == 42 and module.DONE
    assert package == ["dpkg.slow"] and loaded("dpkg.slow")
    assert type(module).__name__ == "module"


def test_two_threads_using_it_at_once_both_get_the_whole_module_run_once(package):
    defer("dpkg.slow")
    module = sys.modules["dpkg.slow"]
    seen: list[object] = []
    threads = [threading.Thread(target=lambda: seen.append(getattr(module, "DONE", None))) for _ in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(5)
    assert seen == [True, True]
    assert package == ["dpkg.slow"]


def test_a_module_that_fails_raises_at_its_first_use_and_is_imported_afresh_later(package):
    defer("dpkg.bad")
    with pytest.raises(RuntimeError, match="broken"):
        sys.modules["dpkg.bad"].anything  # noqa: B018
    assert "dpkg.bad" not in sys.modules
    with pytest.raises(RuntimeError, match="broken"):
        importlib.import_module("dpkg.bad")


def test_a_loaded_or_missing_module_is_left_alone(package):
    import dpkg.slow.part as part

    defer("dpkg.slow.part")
    assert sys.modules["dpkg.slow.part"] is part and loaded("dpkg.slow.part")
    defer("dpkg.missing")
    assert "dpkg.missing" not in sys.modules and not loaded("dpkg.missing")


def test_a_deferred_package_and_its_deferred_submodule_run_only_at_their_first_use(package, tmp_path: Path):
    (tmp_path / "dpkg" / "__init__.py").write_text("getattr(__import__('builtins'), '_deferred_runs').append(__name__)\n")
    defer("dpkg")
    defer("dpkg.slow")
    assert package == [] and not loaded("dpkg") and not loaded("dpkg.slow")
    import dpkg.slow

    assert package == []  # the import statement alone runs neither
    assert dpkg.slow.VALUE == 42
    assert package == ["dpkg", "dpkg.slow"] and loaded("dpkg") and loaded("dpkg.slow")
