"""Which SCT may run on which scenario: the one rule ``trials``, ``sweep``, ``adapt`` and the
teleop page apply before any work (docs/design.md §4.4).

An SCT runs on a scenario when its skill is the scenario's task (a pick SCT on a pick scene)
and every scene site its states name (site anchors, ``reached`` transitions, tilts) is in the
scene. The object need not be the one demonstrated: adapting an SCT learned on the cup to the
thermos is the paper's point (§V-D), and an adapted SCT keeps the object it was learned on.
"""

from __future__ import annotations

from functools import cache
from pathlib import Path

import mujoco

from sct_sim.errors import InvalidInputError
from sct_sim.resources import default_sct, shown_path
from sct_sim.sct import Reached, SctState, SharedControlTemplate, TiltState
from sct_sim.sct.anchors import parse_anchor
from sct_sim.sim.scenarios import get_scenario


def sct_sites(sct: SharedControlTemplate) -> list[str]:
    """The scene sites an SCT's states refer to: site anchors, ``reached`` transitions, tilts."""
    sites: list[str] = []
    for st in sct.states:
        if isinstance(st, SctState):
            sites.extend(parse_anchor(st.anchor).sites)
        if isinstance(st, TiltState):
            sites.append(st.site)
        if isinstance(st.transition, Reached):
            sites.append(st.transition.site)
    return sites


@cache
def scene_sites(scenario: str) -> frozenset[str]:
    """The names of a scenario's sites (its scene compiled, nothing simulated)."""
    model = mujoco.MjSpec.from_file(str(get_scenario(scenario).path)).compile()
    return frozenset(model.site(i).name for i in range(model.nsite))


def check_pairing(sct: SharedControlTemplate, path: str | Path, scenario: str) -> None:
    """Raise a one-line InvalidInputError, naming the file, unless ``sct`` (read from
    ``path``) may run on ``scenario`` (module docstring); an unknown scenario is one too."""
    task = get_scenario(scenario).task
    if sct.name != task:
        raise InvalidInputError(
            f"{shown_path(path)}: an SCT for the {sct.name!r} skill cannot run the {task!r} "
            f"task of scenario {scenario!r} (its shipped SCT: {shown_path(default_sct(task))})"
        )
    missing = sorted(set(sct_sites(sct)) - scene_sites(scenario))
    if missing:
        raise InvalidInputError(
            f"{shown_path(path)}: its states use the site(s) {missing}, which scenario "
            f"{scenario!r} does not have"
        )
