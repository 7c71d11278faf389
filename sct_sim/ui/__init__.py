"""The browser teleop page (viser). Only :mod:`sct_sim.cli` and this package import it.

:class:`TeleopApp` is the session logic (testable without a browser); :class:`TeleopPage` draws
it with viser and mjviser; :func:`serve` starts both on a viser server behind the session's gateway.
Names are imported on first use (:mod:`sct_sim.lazy`): ``sct-sim teleop --help`` costs no viser.
"""

from typing import TYPE_CHECKING

from sct_sim.lazy import lazy_exports

if TYPE_CHECKING:
    from sct_sim.resources import DEFAULT_SCT
    from sct_sim.ui.app import Snapshot, TeleopApp
    from sct_sim.ui.cli import TeleopServer, serve
    from sct_sim.ui.page import TeleopPage

__all__ = ["DEFAULT_SCT", "Snapshot", "TeleopApp", "TeleopPage", "TeleopServer", "serve"]

__getattr__, __dir__ = lazy_exports(globals())
