"""The optional ``devices`` extra: its modules are imported only inside the backends, when a
device is opened or listed, so the rest of sct_sim runs without them."""

from __future__ import annotations

from sct_sim.errors import MissingExtraError, one_line

INSTALL = "pip install 'sct_sim[devices]'"


def missing_extra(feature: str, package: str, module: str, exc: ImportError) -> MissingExtraError:
    """The one-line error for ``feature`` ("a SpaceMouse") when ``import module`` failed: its
    ``package`` is not installed, or is but does not load (the C library it wraps missing)."""
    if isinstance(exc, ModuleNotFoundError) and exc.name == module:
        why = "which is not installed"
    else:
        why = f"which does not load ({one_line(exc)})"
    return MissingExtraError(f"{feature} needs {package}, {why}: {INSTALL}")
