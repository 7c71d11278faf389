"""``sct-sim learn``: demonstrations in, SCT file out (paper §IV-A, §V-A)."""

from __future__ import annotations

import argparse
import sys
import warnings
from typing import TYPE_CHECKING

from sct_sim.commands.argtypes import demo_file, float_in, int_in, name_arg
from sct_sim.errors import DemoWarning, InvalidInputError
from sct_sim.learning.regularisers import COV_FLOOR, REG_COVAR
from sct_sim.sct.bounds import MAX_ABS, MAX_N_POINTS, MAX_N_STD

if TYPE_CHECKING:
    from sct_sim.demos import DemoSet
    from sct_sim.learning.taskframes import FrameKind


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "demos", type=demo_file,
        help="demonstration .npz file (from sct-sim record), or shipped ones by name",
    )
    parser.add_argument("--out", required=True, help="output SCT .json file")
    parser.add_argument("--object", default="cup", type=name_arg,
                        help="object the skill is for")
    parser.add_argument(
        "--components", type=int_in(1, MAX_N_POINTS), default=8, help="GMM components (paper: 2)"
    )
    parser.add_argument(
        "--n-points", type=int_in(2, MAX_N_POINTS), default=100, help="reference points N"
    )
    parser.add_argument(
        "--n-std", type=float_in(0.0, MAX_N_STD), default=5.0, help="cylinder size in std devs"
    )
    parser.add_argument(
        "--v-max", type=float_in(0.0, MAX_ABS), default=0.10, help="TCP speed at full command, m/s"
    )
    # Why these exist and what they do at the grasp: README "Learning an SCT", and
    # sct_sim.learning.reference.
    parser.add_argument(
        "--cov-floor", type=float_in(0.0, 1.0, lo_open=False), default=COV_FLOOR,
        help="diagonal floor added to every reference covariance, m² (keeps the KMP solvable "
             "where the demos coincide; the default is below what demos agree to)",
    )
    parser.add_argument(
        "--reg-covar", type=float_in(0.0, 1.0), default=REG_COVAR,
        help="the GMM fit's diagonal regulariser, m² (scikit-learn's reg_covar)",
    )
    parser.add_argument(
        "--frames", choices=("auto", *FRAME_CHOICES), default="auto",
        help="task frames of the approach: 'object' is the paper's object-only SCT (translated "
             "with the object); 'start,object' also learns it from where the arm starts, which "
             "needs demonstrations at several placements (sct-sim record --placements); 'auto' "
             "takes 'start,object' when the demonstrations have them, else 'object'",
    )
    parser.add_argument(
        "--paper-alpha",
        action="store_true",
        help="keep the paper's alpha = 0.75 instead of calibrating it to the demonstrations",
    )


#: ``--frames`` values and the frames they stand for.
FRAME_CHOICES: dict[str, tuple[FrameKind, ...]] = {
    "object": ("object",), "start,object": ("start", "object")}


def containment(demo_set: DemoSet, sct) -> list[tuple[str, float]]:
    """Fraction of each learned state's demonstration samples inside its cylinder, each demo's
    path in its own anchor frame (a task-parameterised state situated at the demo's start)."""
    import numpy as np

    from sct_sim.sct.learn import anchor_origin

    out = []
    for state in sct.learned_states:
        phase = demo_set.state_names.index(state.name)
        inside = total = 0
        for demo in demo_set.demos:
            seg = demo.segment(phase)
            path = demo.tcp_pos[seg] - anchor_origin(demo_set, demo, seg.start, state.anchor)
            state.situate(path[0])
            inside += int(np.count_nonzero(state.constraint.contains(path)))
            total += len(path)
        if state.frames:
            state.situate(state.default_start)
        out.append((state.name, inside / total))
    return out


def _frames(demo_set: DemoSet, choice: str) -> tuple[FrameKind, ...] | str:
    from sct_sim.sct.learn import MIN_TASK_FRAME_DEMOS, auto_frames
    from sct_sim.sct.skills import skill_for

    if choice != "auto":
        return FRAME_CHOICES[choice]
    for spec in skill_for(demo_set.state_names).learned:
        why = auto_frames(demo_set, spec)[1]
        if why is not None:
            print(
                f"sct-sim learn: note: the demonstrations of state {spec.name!r} {why}: learned "
                f"in the {'anchor' if spec.anchor != 'object' else 'object'} frame only "
                f"(record {MIN_TASK_FRAME_DEMOS} or more at several placements, sct-sim record "
                "--placements, for an SCT that starts where the arm is)"
            )
    return "auto"


def run(args: argparse.Namespace) -> int:
    # Imported here so that ``--help`` and argument errors cost no numpy, SciPy or numba.
    from sct_sim.constraints import GeneralizedCylinder
    from sct_sim.demos import DemoSet
    from sct_sim.fileio import check_outputs
    from sct_sim.learning import KMP
    from sct_sim.sct import learn_sct
    from sct_sim.sct.sct_file import SCT_FILE
    from sct_sim.sct.skills import skill_for

    check_outputs([("--out", args.out, SCT_FILE)], [("demos", args.demos)])
    demo_set = DemoSet.load(args.demos)
    skill_for(demo_set.state_names)  # a one-line error before anything is fitted
    samples = len(demo_set.demos) * args.n_points  # the GMM is fitted on the aligned samples
    if args.components > samples:
        raise InvalidInputError(
            f"--components {args.components} exceeds the {samples} aligned samples "
            f"({len(demo_set.demos)} demos x --n-points {args.n_points})"
        )
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", DemoWarning)
        sct = learn_sct(
            demo_set,
            object_kind=args.object,
            v_max=args.v_max,
            source=str(args.demos),
            n_points=args.n_points,
            n_components=args.components,
            n_std=args.n_std,
            kmp=KMP(),
            calibrate_alpha=not args.paper_alpha,
            cov_floor=args.cov_floor,
            reg_covar=args.reg_covar,
            frames=_frames(demo_set, args.frames),
        )
    for w in caught:
        if issubclass(w.category, DemoWarning):
            print(f"sct-sim learn: warning: {args.demos}: {w.message}", file=sys.stderr)
        else:
            warnings.showwarning(w.message, w.category, w.filename, w.lineno)
    path = sct.save(args.out)
    print(f"learned SCT '{sct.name}' from {len(demo_set.demos)} demonstrations -> {path}")
    print(f"{'state':<10} {'alpha':>7} {'length m':>9} {'semi-axes m (start/end)':>24} inside")
    for (name, frac), state in zip(containment(demo_set, sct), sct.learned_states, strict=True):
        c = state.constraint
        # Semi-axes are a generalized cylinder's (what the learner builds); another
        # constraint a state was given has none to show.
        axes = (f"{c.semi_axes[0, 0]:.3f}/{c.semi_axes[-1, 0]:.3f}"
                if isinstance(c, GeneralizedCylinder) else "-")
        print(f"{name:<10} {state.kmp.alpha:7.2f} {c.length:9.3f} {axes:>24} {frac:6.1%}")
    return 0
