"""Run the SCT runtime headless with a pilot function of your own.

The runtime turns a joystick command into a TCP target inside the active constraint, steps the
mink controller and the physics, and moves through the SCT's states (docs/design.md §4.2). A
pilot is any function of what you choose to let it see; this one follows the direction the
constraint lets it move (the green arrow of the teleop page), presses Grasp when the page
would say "at the grasp pose", then pushes up. The library's simulated people
(``sct_sim.users.Pilot``) are written the same way, but see only what a person would.

    python examples/02_headless_runtime.py [--scenario cup-edge] [--seed 0] [--small]
"""

from __future__ import annotations

import argparse

import numpy as np

from sct_sim.resources import DEFAULT_SCT
from sct_sim.sct import Runtime, SharedControlTemplate
from sct_sim.sim import SCENARIOS, load_scenario
from sct_sim.users import Pilot, observe

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--scenario", default="cup-edge", choices=list(SCENARIOS))
parser.add_argument("--seed", type=int, default=0, help="jitter of the start pose and object")
parser.add_argument("--small", action="store_true", help="a shorter time limit (a quick run)")
args = parser.parse_args()
time_limit = 12.0 if args.small else 30.0


def my_pilot(rt: Runtime) -> tuple[np.ndarray, bool]:
    """Full speed along the constraint; Grasp at its end; then straight up."""
    if rt.state.name == "approach":
        if rt.at_end:
            return np.zeros(3), True  # the trigger: approach -> lift (the gripper closes)
        return rt.travel_direction, False
    return np.array([0.0, 0.0, 1.0]), False


def run(pilot, label: str) -> None:
    sim = load_scenario(args.scenario)
    sim.reset(seed=args.seed)
    rt = Runtime(sim, SharedControlTemplate.load(DEFAULT_SCT))
    outside = 0
    while not rt.done and sim.time < time_limit:
        u, trigger = pilot(sim, rt)
        rt.tick(u, trigger)  # one 10 ms control period
        outside += not rt.constraint.contains(rt.target)  # never: the target is projected
    events = ", ".join(f"{old} -> {new} at {t:.2f} s" for t, old, new in rt.events) or "none"
    print(f"{label}: transitions {events}; the object is {100 * sim.lift_height():.1f} cm up, "
          f"grasped {sim.grasped()}; target outside the constraint on {outside} ticks")


run(lambda sim, rt: my_pilot(rt), "my pilot")

# The same loop with the library's simulated novice: it sees the object, the gripper and the
# page's notice (observe), never the constraint, and is slow, noisy and biased like a person.
novice = Pilot.from_preset("novice", load_scenario(args.scenario).scenario.grasp_height)
novice.reset([args.seed, 1])
run(lambda sim, rt: novice(observe(sim, rt.at_end)), "simulated novice")
