"""A simulated corrector: a person who adapts the SCT in correction mode (paper §V-B, §V-D).

Like a person looking at the viewer, the corrector sees the table (its top height and near
edge), the object, and the live bent constraint (the directrix and the translucent tube); it
knows where it wants to grab the object (the scenario's grasp height). It finds the worst of two
problems a person would spot:

* *table*: the path (the mean line) rises through or under the table instead of in front of its
  near edge, or runs over the table lower than ``clearance`` above its top. The fix is a push
  across the directrix: back toward the user (−x) where the path rises, up (+z) where it runs
  level (the person remembers which part rises; a push along the directrix only slides ŝ);
* *grasp*: the level end of the approach (s ≥ ``grasp_from``) is more than ``grasp_tol`` below
  (or above) the grasp height (the gripper would close on the thermos' foot). The fix is a push
  up (or down).

It then does what a person does with the joystick (paper Fig. 4): slide ŝ to a problem (the red
sphere), push until that place is fixed (or for at most ``burst_s``), move on to the next
problem further along the path (back to the first after the last), and leave when none is
left. Sweeping along the path bends a long stretch evenly instead of kinking it at one place,
which matters because one null-space action bends only a few reference points where the
demonstrations agree. :data:`CORRECTION_SETTINGS` are the correction-mode settings it works
with (small P, so each push stays local). Decisions
are taken at ``rate_hz`` and held in between, so a slower person overshoots more; a push is a
full deflection scaled by ``push``, with ``noise_std`` of Gaussian noise per axis.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from sct_sim.constraints import GeneralizedCylinder
from sct_sim.errors import InvalidInputError
from sct_sim.sct.correction import CorrectionSettings

_EPS = 1e-9
#: Correction-mode settings the simulated corrector uses: local pushes (P = 5) with a gain of
#: 0.1 m per command-second at the least constrained place.
CORRECTION_SETTINGS = CorrectionSettings(gain=0.1, n_actions=5, decay=0.3)
#: Distance along the path (in s) between two places the person pushes in turn.
GAP = 0.02


@dataclass(frozen=True)
class CorrectorParams:
    """How a simulated person uses correction mode.

    Attributes:
        rate_hz: Decisions per second (the command is held in between).
        push: Deflection of a push, (0, 1].
        noise_std: Gaussian noise per axis of every command.
        s_tol: The red sphere counts as "there" within this distance in s.
        clearance: Wanted height of the path above the table top where it crosses it, m.
        back_margin: Wanted distance of the rising part of the path in front of the edge, m.
        grasp_tol: Accepted shortfall of the end of the approach below the grasp height, m.
        burst_s: Longest push at one place before the person moves on, s.
        quantize: Commands reduced to {−1, 0, 1} per axis (EMG-like interfaces).
    """

    rate_hz: float = 10.0
    push: float = 1.0
    noise_std: float = 0.02
    s_tol: float = 0.015
    clearance: float = 0.03
    back_margin: float = 0.03
    grasp_tol: float = 0.01
    burst_s: float = 1.5
    quantize: bool = False


CORRECTOR_PRESETS: dict[str, CorrectorParams] = {
    "expert": CorrectorParams(),
    "novice": CorrectorParams(rate_hz=3.0, push=0.7, noise_std=0.15, s_tol=0.03, burst_s=1.0),
    "low-bandwidth": CorrectorParams(
        rate_hz=2.0, push=1.0, noise_std=0.0, s_tol=0.03, burst_s=1.0, quantize=True
    ),
}


@dataclass(frozen=True)
class TableView:
    """What the person sees of the table: its top slab (heights of its top and underside) and
    where its near edge is."""

    top_z: float
    bottom_z: float
    near_edge_x: float

    @classmethod
    def from_sim(cls, sim: Any) -> TableView:
        """Read the table top box (geom ``table_top``) of a simulation's model."""
        model = sim.model
        geom = model.geom("table_top")
        pos, size = np.asarray(geom.pos), np.asarray(geom.size)
        return cls(
            top_z=float(pos[2] + size[2]),
            bottom_z=float(pos[2] - size[2]),
            near_edge_x=float(pos[0] - size[0]),
        )


def tube_rings(cyl: GeneralizedCylinder, n_around: int = 16) -> np.ndarray:
    """Boundary points of every section ellipse, (N, n_around, 3)."""
    phi = np.linspace(0.0, 2.0 * np.pi, n_around, endpoint=False)
    a, b = cyl.semi_axes[:, 0, None, None], cyl.semi_axes[:, 1, None, None]
    return (
        cyl.centers[:, None, :]
        + a * np.cos(phi)[None, :, None] * cyl.axes[:, None, 0, :]
        + b * np.sin(phi)[None, :, None] * cyl.axes[:, None, 1, :]
    )


@dataclass(frozen=True)
class Problem:
    """The worst problem the person sees: where (s), how much (m), and the fix direction."""

    kind: str
    s: float
    amount: float
    direction: np.ndarray


class Corrector:
    """A person correcting an SCT state through the runtime's correction mode.

    Args:
        table: The table as the person sees it.
        object_pos: The object's base position (world).
        grasp_height: Where the person wants to grab, above the object's base, m.
        params: Skill parameters (see :data:`CORRECTOR_PRESETS`).
        seed: Seed of the noise.
        grasp_from: The part of the approach (s ≥ this) that should run at grasp height.
    """

    def __init__(
        self,
        table: TableView,
        object_pos: np.ndarray,
        grasp_height: float,
        params: CorrectorParams | None = None,
        seed: int = 0,
        grasp_from: float = 0.8,
    ) -> None:
        self.table = table
        self.object_pos = np.asarray(object_pos, dtype=float)
        self.grasp_height = float(grasp_height)
        self.params = params or CorrectorParams()
        self.grasp_from = float(grasp_from)
        self.rng = np.random.default_rng(seed)
        self._held = np.zeros(3)
        self._next_decision = -np.inf
        self._goal: Problem | None = None
        self._burst_end = -np.inf
        self._cursor = -1.0

    # ------------------------------------------------------------------ seeing
    def remember(self, cyl: GeneralizedCylinder) -> None:
        """Note the path's overall direction per section before any bending (see problems)."""
        n = len(cyl.centers)
        idx = np.arange(n)
        chord = cyl.centers[np.minimum(idx + 5, n - 1)] - cyl.centers[np.maximum(idx - 5, 0)]
        self._rises = np.abs(chord[:, 2]) > np.abs(chord[:, 0])

    def problems(self, cyl: GeneralizedCylinder) -> list[Problem]:
        """Every section with a problem, in the world frame."""
        out = []
        p = self.params
        if getattr(self, "_rises", None) is None:
            self.remember(cyl)
        c = cyl.centers
        # The person watches the path (the mean line): where it rises it must do so in front
        # of the edge, by ``back_margin`` (the tube's width); where it runs over the table it
        # must stay ``clearance`` above the top.
        low = c[:, 2] < self.table.top_z + p.clearance
        edge = self.table.near_edge_x - np.where(self._rises, p.back_margin, 0.02)
        bad = low & (c[:, 0] > edge)
        back, up = np.array([-1.0, 0.0, 0.0]), np.array([0.0, 0.0, 1.0])
        for i in np.flatnonzero(bad):
            if self._rises[i]:
                out.append(Problem("table", float(cyl.inputs[i]), float(c[i, 0] - edge[i]), back))
            else:
                gap = self.table.top_z + p.clearance - c[i, 2]
                out.append(Problem("table", float(cyl.inputs[i]), float(gap), up))
        want = self.object_pos[2] + self.grasp_height - p.grasp_tol
        for i in np.flatnonzero(cyl.inputs >= self.grasp_from):
            gap = want - cyl.centers[i, 2]
            if gap > 0.0:
                out.append(
                    Problem("grasp", float(cyl.inputs[i]), float(gap), np.array([0, 0, 1.0]))
                )
        return out

    def next_problem(self, cyl: GeneralizedCylinder, after: float = -1.0) -> Problem | None:
        """The first problem along the path beyond ``after`` (or the first of all)."""
        found = sorted(self.problems(cyl), key=lambda pr: pr.s)
        if not found:
            return None
        return next((pr for pr in found if pr.s > after), found[0])

    # ------------------------------------------------------------------ acting
    def satisfied(self, runtime: Any) -> bool:
        """No problem left in the live constraint."""
        return self.next_problem(runtime.preview_constraint) is None

    def command(self, runtime: Any) -> np.ndarray:
        """The joystick command for this tick (held between decisions)."""
        if runtime.correction is None:
            raise InvalidInputError("the corrector needs the runtime in correction mode")
        now = runtime.sim.time
        if now + _EPS < self._next_decision:
            return self._held
        self._next_decision = now + 1.0 / self.params.rate_hz
        self._held = self._decide(runtime)
        return self._held

    def _decide(self, runtime: Any) -> np.ndarray:
        p = self.params
        cyl = runtime.preview_constraint
        session = runtime.correction
        now = runtime.sim.time
        found = self.problems(cyl)
        if not found:
            return np.zeros(3)
        # Push at one place until it is fixed (or the burst is over), then move on.
        fixed = self._goal is not None and not any(
            abs(pr.s - self._goal.s) < 1e-6 for pr in found
        )
        if self._goal is None or fixed or now >= self._burst_end - _EPS:
            if self._goal is not None:
                self._cursor = self._goal.s + GAP
            self._goal = self.next_problem(cyl, after=self._cursor)
            self._burst_end = np.inf
        goal = self._goal
        ds = goal.s - session.s_hat
        if abs(ds) > p.s_tol:
            u = np.sign(ds) * session.tangent()  # slide the red sphere along the directrix
        else:
            if not np.isfinite(self._burst_end):
                self._burst_end = now + p.burst_s
            u = p.push * goal.direction
        u = u + self.rng.normal(0.0, p.noise_std, 3)
        if p.quantize:
            u = np.where(np.abs(u) >= 0.5, np.sign(u), 0.0)
        return np.clip(u, -1.0, 1.0)


def run_correction(runtime: Any, corrector: Corrector, max_time_s: float = 300.0) -> dict[str, Any]:
    """Enter correction mode, let the corrector work until satisfied (or out of time), commit.

    Returns:
        ``{"satisfied", "modulation_time_s", "n_commands", "deformation_pct", "n_actions"}``.
    """
    runtime.enter_correction()
    start = runtime.sim.time
    satisfied = corrector.satisfied(runtime)
    while not satisfied and runtime.sim.time - start < max_time_s:
        runtime.tick(corrector.command(runtime))
        satisfied = corrector.satisfied(runtime)
    record = runtime.leave_correction(commit=True) or {
        "modulation_time_s": runtime.sim.time - start,
        "n_commands": 0,
        "n_actions": 0,
        "deformation_pct": runtime.deformation_pct,
    }
    return {"satisfied": satisfied, **{k: v for k, v in record.items() if k != "state"}}
