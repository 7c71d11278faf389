"""Adapting an SCT to a scene: the simulated corrector works in correction mode (paper §V-D).

What ``sct-sim adapt`` and ``scripts/table1_corrections.py`` run: load the SCT and the scene,
place the object, let a :class:`~sct_sim.users.corrector.Corrector` bend the approach until it
sees no problem (or its time is up), and return the adapted SCT with the correction's report.
"""

from __future__ import annotations

import math
from typing import Any

from sct_sim.errors import InvalidInputError
from sct_sim.pairing import check_pairing
from sct_sim.sct import Runtime, SharedControlTemplate
from sct_sim.sim import load_scenario
from sct_sim.sim.placement import placement_checker
from sct_sim.users.corrector import CORRECTION_SETTINGS, TableView, run_correction
from sct_sim.users.registry import CORRECTORS, CorrectorTask


def adapt(
    scenario: str,
    sct_path: str,
    user: str = "expert",
    seed: int = 0,
    max_time_s: float = 300.0,
    object_xy: tuple[float, float] | None = None,
    progress: bool = False,
) -> tuple[SharedControlTemplate, dict[str, Any]]:
    """Run the simulated corrector on ``scenario`` (with the object at ``object_xy`` if given).

    Returns:
        The adapted SCT (its ``source`` and ``scene`` say how it was made) and the report:
        scenario, object (x, y), user, seed, the state corrected (the first: the corrector
        knows the approach's problems, table clearance and grasp height) and the
        :func:`run_correction` record.

    Raises:
        InvalidInputError: an unknown corrector (:data:`~sct_sim.users.CORRECTORS`),
            ``max_time_s`` not a finite number > 0, a negative seed, an SCT that may not run
            on the scenario (:func:`~sct_sim.pairing.check_pairing`), an object placement no
            trial could start from (:class:`~sct_sim.sim.placement.PlacementError`);
            :class:`~sct_sim.errors.FileFormatError` for the SCT file.
    """
    make_corrector = CORRECTORS[user]
    if not (math.isfinite(max_time_s) and max_time_s > 0):
        raise InvalidInputError(f"max_time_s must be a finite number > 0 s, got {max_time_s}")
    if seed < 0:
        raise InvalidInputError(f"seed must be >= 0, got {seed}")
    sct = SharedControlTemplate.load(sct_path)
    sim = load_scenario(scenario)
    check_pairing(sct, sct_path, scenario)
    if object_xy is not None:
        placement_checker(scenario).check(object_xy)
    sim.reset(seed=seed, object_xy=object_xy)
    runtime = Runtime(sim, sct, correction=CORRECTION_SETTINGS)
    corrected = runtime.state.name  # the corrector bends the state the session starts in
    corrector = make_corrector(CorrectorTask(
        TableView.from_sim(sim), sim.object_pose()[0], sim.scenario.grasp_height, seed=seed
    ))
    report = run_correction(runtime, corrector, max_time_s=max_time_s, progress=progress)
    where = "" if object_xy is None else f" with the object at {tuple(object_xy)}"
    sct.source = f"{sct_path} adapted on {scenario}{where} by the simulated {user} corrector"
    sct.scene = scenario
    report = {
        "scenario": scenario,
        "object_xy": sim.object_pose()[0][:2].tolist(),
        "user": user,
        "seed": seed,
        "state": corrected,
        **report,
    }
    return sct, report
