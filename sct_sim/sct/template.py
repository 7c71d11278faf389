"""Shared Control Templates: states, their learned active constraints, and the SCT file.

An SCT (paper §III-A) is a finite-state machine; each :class:`SctState` has an input mapping
(``v = v_max · u``, a Cartesian translation in the robot base frame), a transition condition,
and an active constraint: a :class:`~sct_sim.constraints.GeneralizedCylinder` derived from a
KMP fitted on the state's reference distribution (§IV-A).

Frames. Everything a state stores is expressed in the *object frame*: the object's position
when the state is entered, with world-aligned axes (the cup and thermos are rotationally
symmetric, so their yaw carries no information). :meth:`SctState.constraint_in_world` moves
the cylinder to where the object is.

Corrections. A correction is the list of null-space actions made during one visit to
correction mode (§IV-B). A state's constraint is always rebuilt from its reference
distribution plus *all* committed corrections, so undo is exact (drop the last list) and the
file keeps the provenance of every change.

File format (JSON, written atomically)::

    {"format": "sct_sim.sct", "version": 1, "name": ..., "object": ..., "scene": ...,
     "created": ..., "source": ..., "input_mapping": {"type": "translation", "v_max": ...},
     "states": [{"name", "gripper": "open"|"closed",
                 "transition": {"type": "user_trigger"} | {"type": "lifted", "height", "hold_s"}
                               (sct_sim.sct.transitions),
                 "kmp": {"kernel": {"type": "matern", "nu", "length_scale"} | {"type": "rbf",
                         "length_scale"}, "lambda1", "lambda2", "alpha"},
                 "reference": {"s": [N], "mu": [N][3], "sigma": [N][3][3]},
                 "cylinder": {"n_points", "n_std"},
                 "orientation": {"convention": "xyzw", "quaternions": [n_points][4]},
                 "decorrelate": true, "anchor": "object"|"entry"|"site:<name>",
                 "corrections": [[{"s_hat", "xi_hat": [3]}, ...], ...]}, ...]}

A state's ``"transition"`` is any condition of :mod:`sct_sim.sct.transitions` in its own file
form (``user_trigger``, ``lifted``, ``reached``, ``tilted``). A learned state's
``"input_mapping"`` is a mapping of :mod:`sct_sim.sct.input_mappings` (``{"type":
"translation"}`` where it is absent). A hand-coded state has a
``"kind"`` (``"tilt"``: :class:`sct_sim.sct.tilt.TiltState`, its own entries) instead of
the learned entries.

A task-parameterised state (sct_sim.learning.taskframes) has, instead of ``"reference"``,
``"frames": [{"type": "object"|"start", "reference": {"s", "mu", "sigma"}}, ...]`` and
``"default_start": [3]`` (where the state is situated until a runtime enters it: the
demonstrations' mean start, object frame). Files without ``"frames"`` are the paper's
object-only states.
"""

from __future__ import annotations

import datetime as _dt
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, cast, get_args

import numpy as np

from sct_sim.constraints import Constraint, GeneralizedCylinder
from sct_sim.errors import (
    FileFormatError,
    InvalidInputError,
    SctSimError,
    check_int,
    did_you_mean,
    one_line,
)
from sct_sim.fileio import atomic_write_text, tagged_json_kind
from sct_sim.learning import KMP, NullSpaceAction
from sct_sim.learning.kmp import check_reference
from sct_sim.learning.taskframes import FRAME_KINDS, FrameKind, FrameReference, fuse_frames
from sct_sim.sct.anchors import check_anchor
from sct_sim.sct.entries import (
    MAX_ABS,
    MAX_N_POINTS,
    MAX_N_STD,
    array,
    choice,
    corrections_from_list,
    entry,
    kernel_from_dict,
    kernel_to_dict,
    kind_of,
    list_entry,
    number,
    reference_from_dict,
    reference_to_dict,
    string,
)
from sct_sim.sct.folds import FOLD_SCALE_M, MAX_TURN_DEG, first_fold
from sct_sim.sct.input_mappings import (
    INPUT_MAPPINGS,
    InputMapping,
    Translation,
    input_mapping_from_dict,
)
from sct_sim.sct.tilt import TiltState
from sct_sim.sct.transitions import Transition, check_transition, transition_from_dict

FORMAT = "sct_sim.sct"
#: What an SCT output may replace (:func:`sct_sim.fileio.check_outputs`).
SCT_FILE = tagged_json_kind("an SCT file", FORMAT)
VERSION = 1
#: The gripper command a state holds.
GripperMode = Literal["open", "closed"]
#: Where a state's frame is put when it is entered (see :class:`SctState`), in its file form:
#: ``"object"``, ``"entry"`` or ``"site:<name>"`` (:mod:`sct_sim.sct.anchors`).
Anchor = str
GRIPPER_MODES: tuple[GripperMode, ...] = get_args(GripperMode)


@dataclass
class SctState:
    """One state of an SCT with its learned active constraint.

    Attributes:
        name: State name (``"approach"``, ``"lift"``).
        gripper: Gripper command held in this state, ``"open"`` or ``"closed"``.
        transition: :class:`~sct_sim.sct.transitions.UserTrigger` (the user's grasp / next
            button) or :class:`~sct_sim.sct.transitions.LiftedAndHeld` (the object held up).
        s, mu, sigma: Reference distribution {s_n, μn, Σn} in the object frame.
        kmp: The (unfitted) KMP carrying the hyper-parameters; fitted copies are built here.
        n_points, n_std: Cylinder resolution N and c (paper: 100 and 5).
        orientations: (n_points, 4) TCP orientation per directrix point, scalar-last xyzw,
            object frame (= world axes).
        decorrelate: Apply the corrections with eq (5)/(7) (True) or (3)/(6).
        corrections: Committed corrections, each a tuple of null-space actions.
        correction_records: One record per correction (same order; what the correction took:
            modulation time, strokes, ...; ``{}`` if unknown), saved with it.
        anchor: Where the object frame's origin is put when the state is entered:
            ``"object"``, the object's position (approach); ``"entry"``, so that the
            directrix starts at the TCP target the previous state ended with (lift: the
            motion is learned relative to the grasp, so a grasp made higher on a taller
            object lifts just as far); or ``"site:<name>"``, a site of the scene (the carry
            to the mouth: ``"site:mouth"``). "Object frame" below means this anchor's frame.
        frames: For a task-parameterised state, its references in each task frame; ``s``,
            ``mu`` and ``sigma`` are then their product where the state is situated
            (:meth:`situate`), expressed in the object frame, and whatever is passed for them
            is replaced. Empty for the paper's object-only state.
        default_start: Where a task-parameterised state is situated until :meth:`situate` is
            called: the TCP's start in the object frame (the demonstrations' mean).
        input_mapping: How the joystick moves the target (:mod:`sct_sim.sct.input_mappings`;
            the paper's translation by default).
    """

    name: str
    gripper: GripperMode
    transition: Transition
    s: np.ndarray
    mu: np.ndarray
    sigma: np.ndarray
    orientations: np.ndarray
    kmp: KMP = field(default_factory=KMP)
    n_points: int = 100
    n_std: float = 5.0
    decorrelate: bool = True
    corrections: list[tuple[NullSpaceAction, ...]] = field(default_factory=list)
    anchor: Anchor = "object"
    correction_records: list[dict[str, Any]] = field(default_factory=list)
    frames: tuple[FrameReference, ...] = ()
    default_start: np.ndarray | None = None
    input_mapping: InputMapping = field(default_factory=Translation)

    def __post_init__(self) -> None:
        self.n_points = check_int(f"state {self.name!r}: n_points", self.n_points, 2,
                                  MAX_N_POINTS)
        if not (math.isfinite(self.n_std) and 0.0 < self.n_std <= MAX_N_STD):
            raise InvalidInputError(
                f"state {self.name!r}: n_std must be a number in (0, {MAX_N_STD:g}], "
                f"got {self.n_std!r}"
            )
        check_anchor(self.name, self.anchor)
        if self.gripper not in GRIPPER_MODES:
            raise InvalidInputError(
                f"state {self.name!r}: gripper must be one of {GRIPPER_MODES}, got "
                f"{self.gripper!r}"
            )
        check_transition(self.name, self.transition)
        self.orientations = np.asarray(self.orientations, dtype=float)
        if self.orientations.shape != (self.n_points, 4):
            raise InvalidInputError(
                f"state {self.name!r}: orientations must have shape ({self.n_points}, 4) "
                f"(one quaternion per directrix point), got {self.orientations.shape}"
            )
        bad = np.flatnonzero(~np.all(np.isfinite(self.orientations), axis=1))
        if bad.size:
            raise InvalidInputError(
                f"state {self.name!r}: orientation quaternion {bad[0]} contains NaN or inf"
            )
        norms = np.linalg.norm(self.orientations, axis=1)
        if np.any(norms < 1e-6) or np.any(norms > MAX_ABS):
            raise InvalidInputError(
                f"state {self.name!r}: orientation quaternion "
                f"{int(np.flatnonzero((norms < 1e-6) | (norms > MAX_ABS))[0])} is zero or "
                "out of range"
            )
        self.frames = tuple(self.frames)
        if self.frames:
            self._check_frames()
            self._situation = np.array(self.default_start, dtype=float)
            self.s, self.mu, self.sigma = self._fused(self._situation)
        self._fit(self.s, self.mu, self.sigma)
        self.corrections = [tuple(c) for c in self.corrections]
        self.correction_records = [dict(r) for r in self.correction_records]
        self.correction_records += [{}] * (len(self.corrections) - len(self.correction_records))
        if len(self.correction_records) != len(self.corrections):
            raise InvalidInputError(
                f"state {self.name!r}: {len(self.correction_records)} correction records for "
                f"{len(self.corrections)} corrections"
            )
        self.rebuild()

    def _check_frames(self) -> None:
        kinds = [f.kind for f in self.frames]
        if len(set(kinds)) != len(kinds):
            raise InvalidInputError(f"state {self.name!r}: frames repeat a kind: {kinds}")
        if self.anchor == "entry":
            raise InvalidInputError(
                f"state {self.name!r}: a task-parameterised state is anchored at the object or "
                f"a site, got anchor {self.anchor!r}"
            )
        start = np.asarray(self.default_start if self.default_start is not None else [],
                           dtype=float)
        if start.shape != (3,) or not np.all(np.abs(start) <= MAX_ABS):
            raise InvalidInputError(
                f"state {self.name!r}: default_start must be 3 finite numbers, got "
                f"{self.default_start!r}"
            )
        for f in self.frames:
            check_reference(f.s, f.mu, f.sigma)
            if f.mu.shape[1] != 3 or f.s.shape != self.frames[0].s.shape:
                raise InvalidInputError(
                    f"state {self.name!r}: the {f.kind!r} frame's reference has shape "
                    f"{f.mu.shape}, the others {self.frames[0].mu.shape}"
                )

    def _fused(self, start_offset: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return fuse_frames(self.frames, {"object": np.zeros(3), "start": start_offset})

    def _fit(self, s: np.ndarray, mu: np.ndarray, sigma: np.ndarray) -> None:
        k = self.kmp
        previous: KMP | None = getattr(self, "_fitted", None)
        if (previous is not None
                and (previous.kernel, previous.lambda1, previous.lambda2, previous.alpha)
                == (k.kernel, k.lambda1, k.lambda2, k.alpha)
                and np.array_equal(s, previous.s_) and np.array_equal(sigma, previous.sigma_)):
            # Situating moves the fused μ only (see situate): the factors of K + λΣ stay.
            self._fitted = previous.with_means(mu)
        else:
            self._fitted = KMP(k.kernel, k.lambda1, k.lambda2, k.alpha).fit(s, mu, sigma)
        self.s, self.mu, self.sigma = self._fitted.s_, self._fitted.mu_, self._fitted.sigma_
        self._original_length: float | None = None

    def situate(self, start_offset: np.ndarray) -> None:
        """Place a task-parameterised state for a TCP starting at ``start_offset`` from the
        object (object frame): the frames' product there becomes the reference, the KMP is
        refitted and the corrections, kept in the object frame, are applied to it again. The
        frames keep the world's axes, so moving them changes the fused μ but not the fused Σ,
        hence not the projector of eq (3): a correction's actions (ŝ, ξ̂) bend the path by the
        same displacement, in the object frame, wherever the state is situated. Does nothing
        for an object-only state, or where the state already is."""
        if not self.frames:
            return
        offset = np.asarray(start_offset, dtype=float)
        if offset.shape != (3,) or not np.all(np.isfinite(offset)):
            raise InvalidInputError(f"start offset must be 3 finite numbers, got {start_offset!r}")
        if np.array_equal(offset, self._situation):
            return
        self._situation = offset.copy()
        self._fit(*self._fused(offset))
        self.rebuild()

    @property
    def situation(self) -> np.ndarray | None:
        """Where a task-parameterised state is situated (start offset, object frame)."""
        return self._situation.copy() if self.frames else None

    # ------------------------------------------------------------------ the model
    @property
    def fitted_kmp(self) -> KMP:
        """The KMP fitted on this state's reference distribution (without corrections)."""
        return self._fitted

    @property
    def actions(self) -> tuple[NullSpaceAction, ...]:
        """All committed null-space actions, oldest first."""
        return tuple(a for c in self.corrections for a in c)

    @property
    def inputs(self) -> np.ndarray:
        """The N equally spaced inputs the directrix is sampled at."""
        return np.linspace(0.0, 1.0, self.n_points)

    def rebuild(self, extra: Sequence[NullSpaceAction] = ()) -> GeneralizedCylinder:
        """Recompute the constraint from the reference, the corrections and ``extra`` actions.

        Returns the cylinder (object frame); with no ``extra`` it also becomes
        :attr:`constraint`. The covariance never changes under actions (eq 3), so the
        cylinder sections are cut from the same Σ*_i while the directrix bends.
        """
        cyl = GeneralizedCylinder.from_kmp(
            self._fitted,
            n_points=self.n_points,
            n_std=self.n_std,
            actions=(*self.actions, *extra),
            decorrelate=self.decorrelate,
        )
        if not extra:
            self.constraint: Constraint = cyl
        return cyl

    @property
    def original_length(self) -> float:
        """Directrix length of the learned constraint without any correction (cached)."""
        if self._original_length is None:
            self._original_length = GeneralizedCylinder.from_kmp(
                self._fitted, n_points=self.n_points, n_std=self.n_std
            ).length
        return self._original_length

    def commit(
        self, actions: Sequence[NullSpaceAction], record: dict[str, Any] | None = None
    ) -> None:
        """Add one correction (the actions of one correction-mode visit) with its record
        (kept by reference, so the caller may complete it) and rebuild."""
        if actions:
            self.corrections.append(tuple(actions))
            self.correction_records.append({} if record is None else record)
            self.rebuild()

    def undo(self) -> bool:
        """Drop the last correction; False if there was none."""
        if not self.corrections:
            return False
        self.corrections.pop()
        self.correction_records.pop()
        self.rebuild()
        return True

    def constraint_in_world(self, object_pos: np.ndarray) -> Constraint:
        """The constraint placed at the object (object frame → world: a translation)."""
        return self.constraint.transformed(np.eye(3), np.asarray(object_pos, dtype=float))

    # ------------------------------------------------------------------ serialization
    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "gripper": self.gripper,
            "transition": self.transition.to_dict(),
            # The paper's translation is the default and is left out, so that files written
            # before mappings were named load and save byte for byte.
            **({} if self.input_mapping.to_dict() == Translation().to_dict()
               else {"input_mapping": self.input_mapping.to_dict()}),
            "kmp": {
                "kernel": kernel_to_dict(self.kmp.kernel),
                "lambda1": self.kmp.lambda1,
                "lambda2": self.kmp.lambda2,
                "alpha": self.kmp.alpha,
            },
            **self._reference_dict(),
            "cylinder": {"n_points": self.n_points, "n_std": self.n_std},
            "orientation": {"convention": "xyzw", "quaternions": self.orientations.tolist()},
            "decorrelate": self.decorrelate,
            "anchor": self.anchor,
            "corrections": [
                [{"s_hat": a.s_hat, "xi_hat": a.xi_hat.tolist()} for a in c]
                for c in self.corrections
            ],
            "correction_records": [dict(r) for r in self.correction_records],
        }

    def _reference_dict(self) -> dict[str, Any]:
        if not self.frames:
            return {"reference": reference_to_dict(self.s, self.mu, self.sigma)}
        assert self.default_start is not None  # checked in __post_init__
        return {
            "frames": [{"type": f.kind, "reference": reference_to_dict(f.s, f.mu, f.sigma)}
                       for f in self.frames],
            "default_start": np.asarray(self.default_start, dtype=float).tolist(),
        }

    @classmethod
    def from_dict(cls, d: Any, where: str = "state") -> SctState:
        """Read one state; every value is checked, and errors name it by ``where``."""
        k = entry(d, "kmp", where)
        kw, cw = f"{where}.kmp", f"{where}.cylinder"
        ow = f"{where}.orientation"
        default = Translation().to_dict()
        mapping = input_mapping_from_dict(
            d.get("input_mapping", default) if isinstance(d, dict) else None,
            f"{where}.input_mapping")
        orientation = entry(d, "orientation", where)
        if entry(orientation, "convention", ow) != "xyzw":
            raise InvalidInputError(
                f"{ow}.convention must be 'xyzw', got {orientation['convention']!r}"
            )
        cylinder = entry(d, "cylinder", where)
        n_points = int(number(cylinder, "n_points", cw, 2, MAX_N_POINTS, integer=True))
        frames: list[FrameReference] = []
        default_start = None
        if isinstance(d, dict) and "frames" in d:
            for i, f in enumerate(list_entry(d, "frames", where)):
                fw = f"{where}.frames[{i}]"
                kind = cast(FrameKind, choice(f, "type", fw, FRAME_KINDS))
                frames.append(FrameReference(kind, *reference_from_dict(f, fw)))
            if not frames:
                raise InvalidInputError(f"{where}.frames: expected at least one frame, got none")
            default_start = array(d, "default_start", where, (3,))
            s, mu, sigma = frames[0].s, frames[0].mu, frames[0].sigma  # replaced by the product
        else:
            s, mu, sigma = reference_from_dict(d, where)
        decorrelate = entry(d, "decorrelate", where)
        if not isinstance(decorrelate, bool):
            raise InvalidInputError(f"{where}.decorrelate: expected true or false, got "
                                    f"{kind_of(decorrelate)}")
        # Optional (files from before records were kept have none): a list of JSON objects.
        records = d.get("correction_records", [])
        if not isinstance(records, list) or not all(isinstance(r, dict) for r in records):
            raise InvalidInputError(
                f"{where}.correction_records: expected a list of records, got {kind_of(records)}"
            )
        return cls(
            name=string(d, "name", where),
            gripper=cast(GripperMode, choice(d, "gripper", where, GRIPPER_MODES)),
            transition=transition_from_dict(entry(d, "transition", where),
                                            f"{where}.transition"),
            s=s,
            mu=mu,
            sigma=sigma,
            orientations=array(orientation, "quaternions", ow, (n_points, 4)),
            kmp=KMP(
                kernel_from_dict(entry(k, "kernel", kw), f"{kw}.kernel"),
                number(k, "lambda1", kw, 0.0, lo_open=True),
                number(k, "lambda2", kw, 0.0, lo_open=True),
                number(k, "alpha", kw, 0.0, lo_open=True),
            ),
            n_points=n_points,
            n_std=number(cylinder, "n_std", cw, 0.0, MAX_N_STD, lo_open=True),
            decorrelate=decorrelate,
            anchor=string(d, "anchor", where),
            corrections=corrections_from_list(d, where),
            correction_records=records,
            frames=tuple(frames),
            default_start=default_start,
            input_mapping=mapping,
        )



#: Hand-coded state classes by their file ``"kind"``.
HAND_CODED: dict[str, type[TiltState]] = {TiltState.kind: TiltState}


def _state_from_dict(d: Any, where: str) -> SctState | TiltState:
    kind = d.get("kind", "learned") if isinstance(d, dict) else "learned"
    if kind == "learned":
        state = SctState.from_dict(d, where)
        fold = first_fold(state.fitted_kmp, state.inputs, state.corrections, state.decorrelate)
        if fold is not None:
            raise InvalidInputError(
                f"{where}.corrections[{fold.correction}]: folds the path back at s = "
                f"{fold.s:.2f} (a {FOLD_SCALE_M * 100:g} cm stretch turned {fold.turn_deg:.0f}"
                f" deg from its learned direction, at most {MAX_TURN_DEG:g}): correction mode "
                "refuses such a bend"
            )
        return state
    if not isinstance(kind, str) or kind not in HAND_CODED:
        raise InvalidInputError(
            f"{where}.kind: must be 'learned' or one of {tuple(HAND_CODED)}, got {kind!r:.40}"
        )
    transition = transition_from_dict(entry(d, "transition", where), f"{where}.transition")
    string(d, "name", where)
    return HAND_CODED[kind].from_dict(d, where, transition)


@dataclass
class SharedControlTemplate:
    """A learned SCT: an ordered list of states and the input mapping they share.

    Attributes:
        name: Skill name, e.g. ``"pick"``.
        object_kind: The object the skill is for (``"cup"``, ``"thermos"``).
        states: The states in execution order: learned (:class:`SctState`) or hand-coded
            (:class:`~sct_sim.sct.tilt.TiltState`).
        v_max: Input mapping gain, m/s of TCP speed at full joystick deflection.
        scene: Scenario the demonstrations were recorded on.
        source: Where the SCT came from (demo file, or the SCT it was adapted from).
        created: ISO 8601 creation time.
    """

    name: str
    object_kind: str
    states: list[SctState | TiltState]
    v_max: float = 0.10
    scene: str = ""
    source: str = ""
    created: str = field(
        default_factory=lambda: _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")
    )

    def __post_init__(self) -> None:
        if not self.states:
            raise InvalidInputError("an SCT needs at least one state")
        names = [s.name for s in self.states]
        if len(set(names)) != len(names):
            raise InvalidInputError(f"state names must be unique, got {names}")
        if not (math.isfinite(self.v_max) and self.v_max > 0):
            raise InvalidInputError(f"v_max must be a finite speed > 0, got {self.v_max!r}")

    @property
    def learned_states(self) -> list[SctState]:
        """The states with a learned constraint, in order."""
        return [s for s in self.states if isinstance(s, SctState)]

    def state(self, name: str) -> SctState | TiltState:
        """Look a state up by name."""
        for st in self.states:
            if st.name == name:
                return st
        raise InvalidInputError(f"no state {name!r}; states: {[s.name for s in self.states]}")

    def to_dict(self) -> dict[str, Any]:
        return {
            "format": FORMAT,
            "version": VERSION,
            "name": self.name,
            "object": self.object_kind,
            "scene": self.scene,
            "created": self.created,
            "source": self.source,
            "input_mapping": {"type": "translation", "v_max": self.v_max},
            "states": [s.to_dict() for s in self.states],
        }

    @classmethod
    def from_dict(cls, d: Any) -> SharedControlTemplate:
        """Read a whole SCT; unknown extra entries are ignored (they carry no meaning here)."""
        if not isinstance(d, dict) or d.get("format") != FORMAT:
            raise InvalidInputError("not an sct_sim SCT file (no 'format': 'sct_sim.sct')")
        if d.get("version") != VERSION:
            raise InvalidInputError(
                f"format version {d.get('version')!r} is not supported "
                f"(this sct_sim reads version {VERSION})"
            )
        mapping = entry(d, "input_mapping", "")
        try:  # the mappings' family; each state's own "input_mapping" says which one it uses
            INPUT_MAPPINGS[entry(mapping, "type", "input_mapping")]
        except InvalidInputError as exc:
            raise InvalidInputError(f"input_mapping.type: {exc}") from None
        states = list_entry(d, "states", "")
        return cls(
            name=string(d, "name", ""),
            object_kind=string(d, "object", ""),
            states=[_state_from_dict(s, f"states[{i}]") for i, s in enumerate(states)],
            v_max=number(mapping, "v_max", "input_mapping", 0.0, lo_open=True),
            scene=string(d, "scene", ""),
            source=string(d, "source", ""),
            created=string(d, "created", ""),
        )

    def to_json(self) -> str:
        """The SCT file's text."""
        return json.dumps(self.to_dict(), indent=1) + "\n"

    def save(self, path: str | Path) -> Path:
        """Write the SCT as JSON, atomically (a temporary file, then a rename)."""
        return atomic_write_text(path, self.to_json())

    @classmethod
    def load(cls, path: str | Path) -> SharedControlTemplate:
        """Read and validate an SCT file.

        Raises:
            FileFormatError: one line naming the file and the problem (missing, not JSON,
                truncated, wrong format or version, missing entries, bad values).
        """
        path = Path(path)
        if path.is_dir():
            raise FileFormatError(f"{path}: is a directory, not an SCT file")
        if not path.is_file():
            from sct_sim.resources import shipped_names

            names = shipped_names("sct")
            raise FileFormatError(
                f"{path}: no such SCT file{did_you_mean(path.stem, names)} (shipped SCTs, by "
                f"name: {', '.join(names)})"
            )
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
        except OSError as exc:
            raise FileFormatError(f"{path}: cannot read ({exc.strerror})") from exc
        except UnicodeDecodeError as exc:
            raise FileFormatError(f"{path}: not a text file ({exc.reason})") from exc
        except json.JSONDecodeError as exc:
            raise FileFormatError(
                f"{path}: not valid JSON (line {exc.lineno}, column {exc.colno}: {exc.msg}); "
                "is the file truncated?"
            ) from exc
        except RecursionError:
            raise FileFormatError(f"{path}: JSON nested too deeply to be an SCT file") from None
        try:
            return cls.from_dict(data)
        except SctSimError as exc:
            raise FileFormatError(f"{path}: {one_line(exc)}") from exc
        except (ArithmeticError, np.linalg.LinAlgError) as exc:
            # Values that pass every range check but make the KMP singular or overflow.
            raise FileFormatError(
                f"{path}: its reference distribution cannot be fitted ({one_line(exc)})"
            ) from exc

