"""Packages whose names are imported on first use (PEP 562).

A package's ``__init__`` lists its public names once, as imports under ``if TYPE_CHECKING:``
and in ``__all__`` (so type checkers, linters and readers see them as usual), and ends with
``__getattr__, __dir__ = lazy_exports(globals())``. Those imports are read
from the file itself, and a name's module is imported only when the name is first used: ``import
sct_sim.sim.scenarios`` or ``sct-sim trials --help`` then no longer pays for MuJoCo, mink and
SciPy through the package's other modules (docs/design.md §2.2).
"""

from __future__ import annotations

import ast
import importlib
from collections.abc import Callable
from typing import Any


def _type_checking_imports(path: str) -> dict[str, str]:
    """``name -> module`` of every ``from M import name`` under ``if TYPE_CHECKING:``."""
    with open(path, encoding="utf-8") as f:
        tree = ast.parse(f.read(), path)
    names: dict[str, str] = {}
    for node in tree.body:
        if isinstance(node, ast.If) and isinstance(node.test, ast.Name) \
                and node.test.id == "TYPE_CHECKING":
            for stmt in node.body:
                if isinstance(stmt, ast.ImportFrom) and stmt.module and not stmt.level:
                    names.update({a.asname or a.name: stmt.module for a in stmt.names})
    return names


def lazy_exports(
    namespace: dict[str, Any],
) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """``__getattr__`` and ``__dir__`` for the package whose globals are ``namespace`` (its
    ``__name__``, ``__file__`` and ``__all__`` are read from there).

    Raises:
        ImportError: ``__all__`` and the imports under ``if TYPE_CHECKING:`` name different
            things (a name that could not be found, or an import nobody can reach).
    """
    package, exported = namespace["__name__"], namespace["__all__"]
    where = _type_checking_imports(namespace["__file__"])
    if sorted(where) != sorted(exported):
        odd = sorted(set(where) ^ set(exported))
        raise ImportError(f"{package}: __all__ and its TYPE_CHECKING imports differ in {odd}")

    def __getattr__(name: str) -> Any:
        module = where.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        # Any failure is an ImportError naming its cause: an AttributeError would read as "no
        # such name" to `from pkg import name` and hasattr(), which would hide the real error.
        try:
            value = getattr(importlib.import_module(module), name)
        except Exception as exc:
            raise ImportError(f"{package}.{name}: importing it from {module} failed: "
                              f"{type(exc).__name__}: {exc}") from exc
        namespace[name] = value  # once: later uses are plain attribute reads
        return value

    def __dir__() -> list[str]:
        return sorted(set(namespace) | set(where))

    return __getattr__, __dir__
