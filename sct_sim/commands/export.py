"""``sct-sim export DEMOS... --format robomimic --out PATH.hdf5``: demonstrations or recorded
trial episodes as a dataset other tools read (:mod:`sct_sim.datasets`)."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING, Any

from sct_sim import __version__
from sct_sim.commands.argtypes import demo_file, float_in, int_in
from sct_sim.errors import InvalidInputError
from sct_sim.sim.scenarios import SCENARIOS

if TYPE_CHECKING:
    from sct_sim.demos import DemoSet
    from sct_sim.sim import Simulation

#: Dataset formats written (:mod:`sct_sim.datasets`); here, not there, so that ``--help`` costs
#: no numpy.
FORMATS = ("robomimic",)
#: Formats asked for that are not written, and why (the README says the same).
ABSENT = {
    "lerobot": "LeRobot datasets are not written: the lerobot package pulls in PyTorch "
               "(about 1 GB) for a file format; export --format robomimic instead",
}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "demos", nargs="+", type=demo_file,
        help="demonstration .npz files (shipped ones by name) or trial episodes from "
             "'sct-sim trials --record'; all of one scene and one set of states",
    )
    parser.add_argument("--format", default="robomimic",
                        help=f"one of {', '.join(FORMATS)} (default: robomimic)")
    parser.add_argument("--out", required=True, help="HDF5 file to write")
    parser.add_argument(
        "--valid-fraction", type=float_in(0.0, 0.9, lo_open=False), default=0.1,
        help="share of the demonstrations in mask/valid (at least one when > 0)",
    )
    parser.add_argument("--seed", type=int_in(0), default=0, help="seed of the train/valid split")


def env_args(sim: Simulation, sets: list[DemoSet]) -> dict[str, Any]:
    """What the data was recorded on: scene, controller, rates, the SCT of recorded trials."""
    scts = []
    for s in sets:
        if s.episode is not None:
            entry = {"file": s.episode.get("config", {}).get("sct"), **(s.episode.get("sct") or {})}
            if entry not in scts:
                scts.append(entry)
    first = sets[0]
    return {
        "env_name": first.scene,
        "type": "sct_sim",
        "env_version": __version__,
        "env_kwargs": {
            "scene": first.scene,
            "controller": {
                "name": "mink differential IK (docs/design.md §4.2), one IK solve per control "
                        "period, joint position actuators",
                "control_hz": round(1.0 / sim.control_dt, 9),
                "physics_hz": round(1.0 / sim.model.opt.timestep, 9),
                "substeps": sim.n_substeps,
            },
            "sct": scts[0] if len(scts) == 1 else (scts or None),
        },
        "action": "TCP target position (m, world), orientation (w, x, y, z), gripper (0 open, "
                  "1 closed)",
        "state": "Simulation.state(): mj_getState(mjSTATE_INTEGRATION), IK configuration (7), "
                 "object rest height",
        "state_names": list(first.state_names),
        "source": sorted({s.source for s in sets}),
    }


def run(args: argparse.Namespace) -> int:
    # Imported here so that ``--help`` and argument errors cost no MuJoCo.
    from sct_sim.datasets import HDF5_FILE, robomimic_bytes
    from sct_sim.demos import DemoSet
    from sct_sim.fileio import atomic_write_bytes, check_outputs
    from sct_sim.sim import load_scenario

    if args.format in ABSENT:
        raise InvalidInputError(f"--format {args.format}: {ABSENT[args.format]}")
    if args.format not in FORMATS:
        raise InvalidInputError(f"--format {args.format}: unknown format; valid: "
                                f"{', '.join(FORMATS)}")
    check_outputs([("--out", args.out, HDF5_FILE)],
                  [(f"demos[{i}]", p) for i, p in enumerate(args.demos)])
    sets = [DemoSet.load(p) for p in args.demos]
    first = sets[0]
    for path, s in zip(args.demos, sets, strict=True):
        if s.scene not in SCENARIOS:
            raise InvalidInputError(f"{path}: recorded on unknown scene {s.scene!r}")
        if (s.scene, s.state_names, s.site_names) != (first.scene, first.state_names,
                                                      first.site_names):
            raise InvalidInputError(
                f"{path}: recorded on {s.scene!r} with states {list(s.state_names)}, unlike "
                f"{args.demos[0]} ({first.scene!r}, {list(first.state_names)}): export them "
                "to separate files")
    sim = load_scenario(first.scene)
    for path, s in zip(args.demos, sets, strict=True):
        width = s.demos[0].mj_state.shape[1]
        if width != sim.state_size:
            raise InvalidInputError(
                f"{path}: its states have {width} values, scene {first.scene!r} needs "
                f"{sim.state_size}: recorded with another version of the scene?")
    merged = DemoSet([d for s in sets for d in s.demos], scene=first.scene,
                     source=first.source, state_names=first.state_names,
                     site_names=first.site_names)
    # A demonstration shows the task done; a trial succeeded if its judge said so.
    success = [s.episode is None or s.episode.get("record", {}).get("success") is True
               for s in sets for _ in s.demos]
    data = robomimic_bytes(merged, env_args(sim, sets), args.valid_fraction, args.seed, success)
    atomic_write_bytes(args.out, data)
    n = sum(len(d) - 1 for d in merged.demos)
    print(f"wrote {len(merged.demos)} demonstrations ({n} samples, robomimic HDF5) to {args.out}")
    return 0
