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

The file (JSON, written atomically) is :mod:`sct_sim.sct.sct_file`: its format, its checked
reading and its writing.
"""

from __future__ import annotations

import datetime as _dt
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, get_args

import numpy as np

from sct_sim.constraints import Constraint, GeneralizedCylinder
from sct_sim.errors import InvalidInputError, check_int
from sct_sim.fileio import atomic_write_text
from sct_sim.learning import KMP, NullSpaceAction
from sct_sim.learning.kmp import check_reference
from sct_sim.learning.taskframes import FrameReference, fuse_frames
from sct_sim.sct.anchors import check_anchor
from sct_sim.sct.bounds import MAX_ABS, MAX_N_POINTS, MAX_N_STD
from sct_sim.sct.input_mappings import InputMapping, Translation
from sct_sim.sct.tilt import TiltState
from sct_sim.sct.transitions import Transition, check_transition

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
        """The state's entry in the SCT file (:func:`sct_sim.sct.sct_file.state_to_dict`)."""
        from sct_sim.sct.sct_file import state_to_dict

        return state_to_dict(self)

    @classmethod
    def from_dict(cls, d: Any, where: str = "state") -> SctState:
        """Read one state; every value is checked, and errors name it by ``where``."""
        from sct_sim.sct.sct_file import learned_state_from_dict

        return learned_state_from_dict(d, where)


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
        """The SCT file's content (:func:`sct_sim.sct.sct_file.sct_to_dict`)."""
        from sct_sim.sct.sct_file import sct_to_dict

        return sct_to_dict(self)

    @classmethod
    def from_dict(cls, d: Any) -> SharedControlTemplate:
        """Read a whole SCT; unknown extra entries are ignored (they carry no meaning here)."""
        from sct_sim.sct.sct_file import sct_from_dict

        return sct_from_dict(d)

    def to_json(self) -> str:
        """The SCT file's text."""
        return json.dumps(self.to_dict(), indent=1) + "\n"

    def save(self, path: str | Path) -> Path:
        """Write the SCT as JSON, atomically (a temporary file, then a rename)."""
        return atomic_write_text(path, self.to_json())

    @classmethod
    def load(cls, path: str | Path) -> SharedControlTemplate:
        """Read and validate an SCT file (:func:`sct_sim.sct.sct_file.load_sct`).

        Raises:
            FileFormatError: one line naming the file and the problem (missing, not JSON,
                truncated, wrong format or version, missing entries, bad values).
        """
        from sct_sim.sct.sct_file import load_sct

        return load_sct(path)
