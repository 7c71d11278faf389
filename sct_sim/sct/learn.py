"""Learning an SCT from demonstrations (paper §IV-A, §V-A).

Each learned state of the demonstrations' skill (:mod:`sct_sim.sct.skills`): cut each
demonstration to the state's samples, express the TCP path in the state's anchor frame (the
object's position when the state starts, or the anchor site's, e.g. the mouth), align the demos
with DTW, fit a GMM on (s, ξ) and condition it at N inputs (GMR), fit the KMP and derive the
cylinder. The TCP orientation of each reference point is the mean of the aligned demo
orientations there.

With ``frames=("start", "object")`` an object-anchored state is task-parameterised
(:mod:`sct_sim.learning.taskframes`): the path is expressed in both frames, the demos are
aligned on both at once, and each frame gets the aligned demos' own mean and covariance; the KMP
is fitted on their product wherever the state is entered. The paper learns in the object frame
only (``("object",)``).

Degenerate demonstrations are refused or warned about before anything is fitted
(:func:`check_demonstrations`): a state shorter than :data:`MIN_STATE_SAMPLES`, demos whose
aligned paths spread less than :data:`MIN_SPREAD_M` (copies of one demo), a demo whose state
lasts more than :data:`MAX_LENGTH_RATIO` times longer or shorter than the median, exact
duplicates.
"""

from __future__ import annotations

import warnings
from dataclasses import replace
from typing import cast

import numpy as np
from scipy.spatial.transform import Rotation

from sct_sim.demos import DemoSet
from sct_sim.errors import DemoWarning, InvalidInputError
from sct_sim.learning import KMP, align_demos, reference_distribution
from sct_sim.learning.reference import COV_FLOOR, REG_COVAR, sample_reference
from sct_sim.learning.taskframes import FRAME_KINDS, FrameKind, FrameReference, fuse_frames
from sct_sim.sct.anchors import parse_anchor
from sct_sim.sct.quaternions import wxyz_to_xyzw
from sct_sim.sct.skills import LearnedSpec, skill_for
from sct_sim.sct.template import SctState, SharedControlTemplate
from sct_sim.sct.tilt import TiltState

#: Fewest samples one state of a demonstration may have. Demos are recorded at the 100 Hz
#: control rate, so 10 samples are 0.1 s: shorter than a person's reaction time (~0.2 s), so
#: no human movement, and too few to carry the shape an N-point reference is cut from.
MIN_STATE_SAMPLES = 10
#: A demo whose state has more than this factor more or fewer samples than the median demo
#: draws a warning. People's pace varies by about 2× between repetitions (the scripted teacher
#: varies its speed 1.8×); 5× is another movement, or a recording cut short, which DTW would
#: stretch onto the others without complaint.
MAX_LENGTH_RATIO = 5.0
#: Smallest cross-demo spread a state may have, m: the largest (over the path) standard
#: deviation of the aligned demos. A person's repetitions differ by centimetres; below 1 mm
#: the demos are copies of one, and the cylinder would only be the covariance floor wide
#: (5 std of 1 mm, i.e. a tube a pilot can hardly stay inside).
MIN_SPREAD_M = 1e-3
#: Smallest spread of the demos' start relative to the object (the norm of its per-axis
#: standard deviations) for which a start frame is learned, m. The rest pose's jitter and the
#: object's give 1-2 cm at one placement; there the start and object frames carry the same
#: information, and their product would count it twice (a tube narrower than the demos).
MIN_PLACEMENT_SPREAD_M = 0.05
#: Fewest demonstrations a start frame is learned from. Each frame's covariance at an input is
#: estimated from the H demonstrations there, so it has rank H − 1 at most: with fewer than 4
#: the tube is flat in some direction (the covariance floor wide), and 5 is the fewest that
#: leaves one more sample than the three dimensions need.
MIN_TASK_FRAME_DEMOS = 5


def check_demonstrations(demo_set: DemoSet, states: tuple[str, ...] | None = None) -> None:
    """Refuse demonstrations too short to learn from; warn about suspicious ones.

    Raises:
        InvalidInputError: a state of some demo has fewer than :data:`MIN_STATE_SAMPLES`.

    Warns:
        DemoWarning: a demo's state is :data:`MAX_LENGTH_RATIO` times longer or shorter than
            the median's; two demos are exact duplicates.
    """
    states = tuple(s.name for s in skill_for(demo_set.state_names).learned) if states is None \
        else states
    for state in states:
        if state not in demo_set.state_names:
            continue  # learn_state names the missing state
        counts = []
        for i, _, seg in _segments(demo_set, state):
            n = seg.stop - seg.start
            if n < MIN_STATE_SAMPLES:
                raise InvalidInputError(
                    f"demo {i}: state {state!r} has {n} samples, fewer than "
                    f"{MIN_STATE_SAMPLES} (0.1 s at 100 Hz): too short to learn from"
                )
            counts.append(n)
        median = float(np.median(counts))
        for i, n in enumerate(counts):
            ratio = max(n / median, median / n)
            if ratio > MAX_LENGTH_RATIO:
                warnings.warn(
                    f"demo {i}: state {state!r} has {n} samples, {ratio:.0f}x "
                    f"{'fewer' if n < median else 'more'} than the median {median:.0f} "
                    f"(warning above {MAX_LENGTH_RATIO:g}x): is it the same movement?",
                    DemoWarning, stacklevel=2,
                )
    demos = demo_set.demos
    for i in range(len(demos)):
        for j in range(i + 1, len(demos)):
            a, b = demos[i], demos[j]
            if len(a) == len(b) and np.array_equal(a.tcp_pos, b.tcp_pos):
                warnings.warn(
                    f"demos {i} and {j} are identical (a file appended twice?); duplicates "
                    "weigh one demonstration double",
                    DemoWarning, stacklevel=2,
                )


def placement_spread(demo_set: DemoSet, state: str, anchor: str = "object") -> float:
    """How far the demos' starts spread relative to the anchor at ``state``'s start, m: the
    norm of the per-axis standard deviations (0 for a state the demos do not have)."""
    if state not in demo_set.state_names:
        return 0.0
    starts = [demo.tcp_pos[seg.start] - anchor_origin(demo_set, demo, seg.start, anchor)
              for _, demo, seg in _segments(demo_set, state)]
    return float(np.linalg.norm(np.std(starts, axis=0)))


def anchor_origin(demo_set: DemoSet, demo, sample: int, anchor: str) -> np.ndarray:
    """The state frame's origin in one demonstration at ``sample``: the object's position, or
    the anchor site's (an entry-anchored state is learned relative to the object too: only
    its shape matters, the runtime puts its start at the entry)."""
    return parse_anchor(anchor).origin(
        demo.object_pose[sample, :3], lambda site: demo.site(demo_set.site_names, site)[sample]
    )


def auto_frames(demo_set: DemoSet, spec: LearnedSpec) -> tuple[tuple[str, ...], str | None]:
    """The task frames ``frames="auto"`` learns a state in, and why not a start frame (None
    when it has one): a start frame needs demonstrations at several placements
    (:data:`MIN_PLACEMENT_SPREAD_M`) and :data:`MIN_TASK_FRAME_DEMOS` of them."""
    if spec.anchor == "entry":
        return ("object",), None
    if placement_spread(demo_set, spec.name, spec.anchor) < MIN_PLACEMENT_SPREAD_M:
        return ("object",), "were recorded at one placement"
    if len(demo_set.demos) < MIN_TASK_FRAME_DEMOS:
        return ("object",), f"are fewer than {MIN_TASK_FRAME_DEMOS}"
    return ("start", "object"), None


def _segments(demo_set: DemoSet, state: str):
    """(index, demo, slice of ``state``'s samples) per demonstration; a demo whose phases are
    not contiguous is named in the error."""
    phase = demo_set.state_names.index(state)
    for i, demo in enumerate(demo_set.demos):
        try:
            yield i, demo, demo.segment(phase)
        except InvalidInputError as exc:
            raise InvalidInputError(f"demo {i}: {exc}") from None


def calibrated_alpha(kmp: KMP, s: np.ndarray, mu: np.ndarray, sigma: np.ndarray) -> float:
    """The covariance scale α of eq (2) that makes the KMP reproduce the reference spread.

    At a reference input the bracket D1 of eq (2) (α = 1) is never larger than λ2·Σn, so the
    paper's α = 0.75 predicts a sd at least 1/√(0.75·0.25) ≈ 2.3 times narrower than the
    demonstrations, for any N. How much narrower depends on Σn against the kernel's unit
    variance, i.e. on the units of ξ (the calibrated α of the shipped demos is 4.0 in km, 8.3 in
    m, 187 in mm). We pick α so that the predicted covariance matches Σn at the reference
    inputs, in the median over n of tr(D1(s_n)⁻¹ Σn) / D. α enters only the covariance (the
    cylinder), so this is the same tube as the paper's α = 0.75 with n_std·√(α/0.75).
    """
    unit = KMP(kmp.kernel, kmp.lambda1, kmp.lambda2, alpha=1.0).fit(s, mu, sigma)
    d1 = unit.predict(s)[1]
    ratios = np.trace(np.linalg.solve(d1, sigma), axis1=1, axis2=2) / mu.shape[1]
    return float(np.median(ratios))


def learn_state(
    demo_set: DemoSet,
    state: str,
    *,
    n_points: int = 100,
    n_components: int = 8,
    n_std: float = 5.0,
    kmp: KMP | None = None,
    calibrate_alpha: bool = True,
    cov_floor: float = COV_FLOOR,
    reg_covar: float = REG_COVAR,
    frames: tuple[FrameKind, ...] = ("object",),
    spec: LearnedSpec | None = None,
) -> SctState:
    """Learn one state's reference distribution, KMP, cylinder and orientation table.

    Args:
        demo_set: Demonstrations whose ``phase`` labels include ``state``.
        state: State name; its gripper mode, transition and anchor come from ``spec``, by
            default the learned state of that name of the demonstrations' skill
            (:func:`~sct_sim.sct.skills.skill_for`).
        n_points: N reference points (and directrix points).
        n_components: GMM components of an object-frame state's reference (a task-parameterised
            state takes its frames' references from the aligned demos). The paper uses 2; our
            demonstrations rise steeply and then run level to the object, and two
            linear-Gaussian pieces misplace that corner by up to 5 cm, so the default is 8
            (docs/notes.md, "Learning", has the measurements).
        n_std: Cylinder size c in standard deviations (paper: 5).
        kmp: Hyper-parameters (paper's defaults if None).
        calibrate_alpha: Replace the KMP's α by :func:`calibrated_alpha`, so that the
            cylinder's n_std is measured in standard deviations of the demonstrations.
        cov_floor: Diagonal floor added to every Σn, m².
        reg_covar: The GMM fit's diagonal regulariser, m² (see
            :func:`~sct_sim.learning.reference_distribution` for both and why they exist).
        frames: Task frames of an object-anchored state: ``("object",)`` (the paper) or
            ``("start", "object")`` (task-parameterised; needs demonstrations at several
            placements). A state anchored at its entry ignores them. "object" is the state's
            anchor frame: the object's, or the anchor site's.
        spec: The state's definition (see ``state``).

    Raises:
        InvalidInputError: ... or a start frame asked of demonstrations from one placement.
    """
    if spec is None:
        found = skill_for(demo_set.state_names).spec(state)
        if not isinstance(found, LearnedSpec):
            raise InvalidInputError(f"state {state!r} is hand-coded: there is nothing to learn")
        spec = found
    if state not in demo_set.state_names:
        raise InvalidInputError(
            f"the demonstrations have no state {state!r} (they have {list(demo_set.state_names)})"
        )
    if len(demo_set.demos) < 2:
        raise InvalidInputError(
            f"learning needs at least 2 demonstrations, got {len(demo_set.demos)}"
        )
    anchor = spec.anchor
    frames = _check_frames(frames) if anchor != "entry" else ("object",)
    paths, starts, quats = [], [], []
    for i, demo, seg in _segments(demo_set, state):
        if seg.stop - seg.start < MIN_STATE_SAMPLES:
            raise InvalidInputError(
                f"demo {i}: state {state!r} has {seg.stop - seg.start} samples, fewer than "
                f"{MIN_STATE_SAMPLES} (0.1 s at 100 Hz): too short to learn from"
            )
        origin = anchor_origin(demo_set, demo, seg.start, anchor)
        paths.append(demo.tcp_pos[seg] - origin)
        starts.append(demo.tcp_pos[seg.start] - origin)
        quats.append(wxyz_to_xyzw(demo.tcp_quat[seg]))
    tp = "start" in frames
    if tp:
        spread_m = placement_spread(demo_set, state, anchor)
        if spread_m < MIN_PLACEMENT_SPREAD_M:
            raise InvalidInputError(
                f"state {state!r}: the demonstrations start within {100 * spread_m:.1f} "
                f"cm of one another relative to the object (a start frame needs "
                f"{100 * MIN_PLACEMENT_SPREAD_M:g} cm or more): recorded at one placement, a "
                "start frame has nothing to learn; record at several (sct-sim record "
                "--placements) or learn in the object frame only (--frames object)"
            )
        if len(demo_set.demos) < MIN_TASK_FRAME_DEMOS:
            raise InvalidInputError(
                f"state {state!r}: a start frame needs at least {MIN_TASK_FRAME_DEMOS} "
                f"demonstrations (each frame's covariance is estimated from them at every "
                f"input), got {len(demo_set.demos)}; record more or learn in the object frame "
                "only (--frames object)"
            )
        # Aligned on both frames at once: in the object frame alone the demos from far
        # placements differ most at the start, in the start frame alone at the end.
        both = [np.hstack([p, p - st]) for p, st in zip(paths, starts, strict=True)]
        aligned = align_demos(both, n_samples=n_points)
        positions = aligned.positions[..., :3]
    else:
        aligned = align_demos(paths, n_samples=n_points)
        positions = aligned.positions
    spread = float(np.linalg.norm(positions.std(axis=0), axis=-1).max())
    if spread < MIN_SPREAD_M:
        raise InvalidInputError(
            f"the {len(paths)} demonstrations of state {state!r} are copies of one another "
            f"(largest spread across them {1e3 * spread:.2f} mm, below {1e3 * MIN_SPREAD_M:g} "
            "mm): the cylinder would be only the covariance floor wide; record demonstrations "
            "that vary the way a person's do"
        )
    frame_refs: tuple[FrameReference, ...] = ()
    default_start = None
    if tp:
        in_frame = {"object": positions, "start": aligned.positions[..., 3:]}
        # Each frame's reference is the aligned demonstrations' own statistics, not a GMR:
        # across placements a frame's spread falls from 15 cm to nothing within a tenth of s,
        # which eight linear-Gaussian components blur into a 2 cm wide end (docs/design.md
        # §9.14).
        frame_refs = tuple(
            FrameReference(k, *sample_reference(in_frame[k], cov_floor=cov_floor))
            for k in frames
        )
        default_start = np.mean(starts, axis=0)
        s, mu, sigma = fuse_frames(frame_refs, {"object": np.zeros(3), "start": default_start})
    else:
        s, mu, sigma = reference_distribution(
            aligned.s, positions, n_points=n_points, n_components=n_components,
            cov_floor=cov_floor, reg_covar=reg_covar,
        )
    warped = np.stack([aligned.warp(h, q, interpolate=False) for h, q in enumerate(quats)])
    orientations = np.stack(
        [Rotation.from_quat(warped[:, m]).mean().as_quat() for m in range(n_points)]
    )
    kmp = KMP() if kmp is None else kmp
    if calibrate_alpha:
        kmp = KMP(kmp.kernel, kmp.lambda1, kmp.lambda2, calibrated_alpha(kmp, s, mu, sigma))
    return SctState(
        name=state,
        gripper=spec.gripper,
        transition=spec.transition,
        s=s,
        mu=mu,
        sigma=sigma,
        orientations=orientations,
        kmp=kmp,
        n_points=n_points,
        n_std=n_std,
        anchor=anchor,
        frames=frame_refs,
        default_start=default_start,
    )


def _check_frames(frames: tuple[str, ...]) -> tuple[FrameKind, ...]:
    if not frames or len(set(frames)) != len(frames) or "object" not in frames or any(
        f not in FRAME_KINDS for f in frames
    ):
        raise InvalidInputError(
            f"frames: expected 'object' alone or with 'start' ({FRAME_KINDS}), got {frames!r}"
        )
    return cast(tuple[FrameKind, ...], tuple(sorted(frames, key=FRAME_KINDS.index)))


def learn_sct(
    demo_set: DemoSet,
    *,
    object_kind: str = "cup",
    v_max: float = 0.10,
    source: str = "",
    frames: tuple[FrameKind, ...] | str = "auto",
    **kwargs,
) -> SharedControlTemplate:
    """Learn the SCT of the skill the demonstrations' phases name
    (:data:`~sct_sim.sct.skills.SKILLS`: pick = approach, lift; drink = approach, lift, carry,
    tilt, return): each learned state from its samples, each hand-coded state as the skill
    defines it.

    Args:
        demo_set: Labelled demonstrations.
        object_kind: Object the skill is for.
        v_max: Input mapping gain, m/s at full deflection.
        source: Provenance string stored in the file (e.g. the demo file path).
        frames: Task frames of every state anchored at the object or a site, or ``"auto"``:
            a start frame for each such state whose demonstrations allow one
            (:func:`auto_frames`).
        **kwargs: Passed to :func:`learn_state`.
    """
    demo_set.validate()
    skill = skill_for(demo_set.state_names)
    check_demonstrations(demo_set)
    states: list[SctState | TiltState] = []
    for spec in skill.states:
        if not isinstance(spec, LearnedSpec):
            states.append(replace(spec))  # the SCT owns its copy
            continue
        chosen = auto_frames(demo_set, spec)[0] if frames == "auto" else frames
        states.append(learn_state(demo_set, spec.name, spec=spec,
                                  frames=cast(tuple[FrameKind, ...], chosen), **kwargs))
    return SharedControlTemplate(
        name=skill.name,
        object_kind=object_kind,
        states=states,
        v_max=v_max,
        scene=demo_set.scene,
        source=source,
    )
