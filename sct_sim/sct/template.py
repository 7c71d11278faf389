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
                 "transition": {"type": "user_trigger"} | {"type": "lifted", "height", "hold_s"},
                 "kmp": {"kernel": {"type": "matern", "nu", "length_scale"} | {"type": "rbf",
                         "length_scale"}, "lambda1", "lambda2", "alpha"},
                 "reference": {"s": [N], "mu": [N][3], "sigma": [N][3][3]},
                 "cylinder": {"n_points", "n_std"},
                 "orientation": {"convention": "xyzw", "quaternions": [n_points][4]},
                 "decorrelate": true, "anchor": "object"|"entry",
                 "corrections": [[{"s_hat", "xi_hat": [3]}, ...], ...]}, ...]}
"""

from __future__ import annotations

import datetime as _dt
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from sct_sim.constraints import GeneralizedCylinder
from sct_sim.errors import FileFormatError, InvalidInputError, SctSimError
from sct_sim.fileio import atomic_write_text
from sct_sim.learning import KMP, RBF, Matern, NullSpaceAction

FORMAT = "sct_sim.sct"
VERSION = 1
GRIPPER_MODES = ("open", "closed")
ANCHORS = ("object", "entry")
TRANSITIONS = ("user_trigger", "lifted")


def _kernel_to_dict(kernel: Matern | RBF) -> dict[str, Any]:
    if isinstance(kernel, Matern):
        return {"type": "matern", "nu": kernel.nu, "length_scale": kernel.length_scale}
    if isinstance(kernel, RBF):
        return {"type": "rbf", "length_scale": kernel.length_scale}
    raise InvalidInputError(f"kernel: expected Matern or RBF, got {type(kernel).__name__}")


def _kernel_from_dict(d: dict[str, Any]) -> Matern | RBF:
    kind = d.get("type")
    if kind == "matern":
        return Matern(nu=float(d["nu"]), length_scale=float(d["length_scale"]))
    if kind == "rbf":
        return RBF(length_scale=float(d["length_scale"]))
    raise InvalidInputError(f"kernel type must be 'matern' or 'rbf', got {kind!r}")


@dataclass
class SctState:
    """One state of an SCT with its learned active constraint.

    Attributes:
        name: State name (``"approach"``, ``"lift"``).
        gripper: Gripper command held in this state, ``"open"`` or ``"closed"``.
        transition: ``{"type": "user_trigger"}`` (the user's grasp / next button) or
            ``{"type": "lifted", "height": m, "hold_s": s}`` (the object held up).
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
            ``"object"``, the object's position (approach), or ``"entry"``, so that the
            directrix starts at the TCP target the previous state ended with (lift: the
            motion is learned relative to the grasp, so a grasp made higher on a taller
            object lifts just as far).
    """

    name: str
    gripper: str
    transition: dict[str, Any]
    s: np.ndarray
    mu: np.ndarray
    sigma: np.ndarray
    orientations: np.ndarray
    kmp: KMP = field(default_factory=KMP)
    n_points: int = 100
    n_std: float = 5.0
    decorrelate: bool = True
    corrections: list[tuple[NullSpaceAction, ...]] = field(default_factory=list)
    anchor: str = "object"
    correction_records: list[dict[str, Any]] = field(default_factory=list)

    def __post_init__(self) -> None:
        if self.anchor not in ANCHORS:
            raise InvalidInputError(
                f"state {self.name!r}: anchor must be one of {ANCHORS}, got {self.anchor!r}"
            )
        if self.gripper not in GRIPPER_MODES:
            raise InvalidInputError(
                f"state {self.name!r}: gripper must be one of {GRIPPER_MODES}, got "
                f"{self.gripper!r}"
            )
        if not isinstance(self.transition, dict):
            raise InvalidInputError(f"state {self.name!r}: transition must be an object")
        kind = self.transition.get("type")
        if kind not in TRANSITIONS:
            raise InvalidInputError(
                f"state {self.name!r}: transition type must be one of {TRANSITIONS}, got {kind!r}"
            )
        if kind == "lifted":
            h, hold = self.transition.get("height"), self.transition.get("hold_s")
            ok = all(isinstance(v, int | float) and math.isfinite(v) for v in (h, hold))
            if not (ok and h > 0 and hold >= 0):
                raise InvalidInputError(
                    f"state {self.name!r}: a 'lifted' transition needs a finite height > 0 and "
                    f"hold_s >= 0, got height={h!r}, hold_s={hold!r}"
                )
        self.orientations = np.asarray(self.orientations, dtype=float)
        if self.orientations.shape != (self.n_points, 4) or not np.all(
            np.isfinite(self.orientations)
        ):
            raise InvalidInputError(
                f"state {self.name!r}: orientations must be finite with shape "
                f"({self.n_points}, 4), got {self.orientations.shape}"
            )
        if np.any(np.linalg.norm(self.orientations, axis=1) < 1e-6):
            raise InvalidInputError(f"state {self.name!r}: an orientation quaternion is zero")
        self._fitted = KMP(self.kmp.kernel, self.kmp.lambda1, self.kmp.lambda2, self.kmp.alpha)
        self._fitted.fit(self.s, self.mu, self.sigma)
        self.s, self.mu, self.sigma = self._fitted.s_, self._fitted.mu_, self._fitted.sigma_
        self.corrections = [tuple(c) for c in self.corrections]
        self.correction_records = [dict(r) for r in self.correction_records]
        self.correction_records += [{}] * (len(self.corrections) - len(self.correction_records))
        if len(self.correction_records) != len(self.corrections):
            raise InvalidInputError(
                f"state {self.name!r}: {len(self.correction_records)} correction records for "
                f"{len(self.corrections)} corrections"
            )
        self.rebuild()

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
            self.constraint = cyl
        return cyl

    @property
    def original_length(self) -> float:
        """Directrix length of the learned constraint without any correction (cached)."""
        if getattr(self, "_original_length", None) is None:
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

    def constraint_in_world(self, object_pos: np.ndarray) -> GeneralizedCylinder:
        """The constraint placed at the object (object frame → world: a translation)."""
        return self.constraint.transformed(np.eye(3), np.asarray(object_pos, dtype=float))

    # ------------------------------------------------------------------ serialization
    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "gripper": self.gripper,
            "transition": dict(self.transition),
            "kmp": {
                "kernel": _kernel_to_dict(self.kmp.kernel),
                "lambda1": self.kmp.lambda1,
                "lambda2": self.kmp.lambda2,
                "alpha": self.kmp.alpha,
            },
            "reference": {
                "s": self.s.tolist(),
                "mu": self.mu.tolist(),
                "sigma": self.sigma.tolist(),
            },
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

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> SctState:
        k = d["kmp"]
        orientation = d["orientation"]
        if orientation.get("convention") != "xyzw":
            raise InvalidInputError(
                f"orientation convention must be 'xyzw', got {orientation.get('convention')!r}"
            )
        return cls(
            name=str(d["name"]),
            gripper=str(d["gripper"]),
            transition=dict(d["transition"]),
            s=np.asarray(d["reference"]["s"], dtype=float),
            mu=np.asarray(d["reference"]["mu"], dtype=float),
            sigma=np.asarray(d["reference"]["sigma"], dtype=float),
            orientations=np.asarray(orientation["quaternions"], dtype=float),
            kmp=KMP(
                _kernel_from_dict(k["kernel"]),
                float(k["lambda1"]),
                float(k["lambda2"]),
                float(k["alpha"]),
            ),
            n_points=int(d["cylinder"]["n_points"]),
            n_std=float(d["cylinder"]["n_std"]),
            decorrelate=bool(d["decorrelate"]),
            anchor=str(d["anchor"]),
            corrections=[
                tuple(NullSpaceAction(a["s_hat"], a["xi_hat"]) for a in c)
                for c in d["corrections"]
            ],
            correction_records=list(d.get("correction_records", [])),
        )


@dataclass
class SharedControlTemplate:
    """A learned SCT: an ordered list of states and the input mapping they share.

    Attributes:
        name: Skill name, e.g. ``"pick"``.
        object_kind: The object the skill is for (``"cup"``, ``"thermos"``).
        states: The states in execution order.
        v_max: Input mapping gain, m/s of TCP speed at full joystick deflection.
        scene: Scenario the demonstrations were recorded on.
        source: Where the SCT came from (demo file, or the SCT it was adapted from).
        created: ISO 8601 creation time.
    """

    name: str
    object_kind: str
    states: list[SctState]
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

    def state(self, name: str) -> SctState:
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
    def from_dict(cls, d: dict[str, Any]) -> SharedControlTemplate:
        if not isinstance(d, dict) or d.get("format") != FORMAT:
            raise InvalidInputError("not an sct_sim SCT file (no 'format': 'sct_sim.sct')")
        if d.get("version") != VERSION:
            raise InvalidInputError(
                f"format version {d.get('version')!r} is not supported "
                f"(this sct_sim reads version {VERSION})"
            )
        mapping = d["input_mapping"]
        if mapping.get("type") != "translation":
            raise InvalidInputError(f"input mapping {mapping.get('type')!r} is not supported")
        return cls(
            name=str(d["name"]),
            object_kind=str(d["object"]),
            states=[SctState.from_dict(s) for s in d["states"]],
            v_max=float(mapping["v_max"]),
            scene=str(d["scene"]),
            source=str(d["source"]),
            created=str(d["created"]),
        )

    def save(self, path: str | Path) -> Path:
        """Write the SCT as JSON, atomically (a temporary file, then a rename)."""
        return atomic_write_text(path, json.dumps(self.to_dict(), indent=1) + "\n")

    @classmethod
    def load(cls, path: str | Path) -> SharedControlTemplate:
        """Read and validate an SCT file.

        Raises:
            FileFormatError: one line naming the file and the problem (missing, not JSON,
                truncated, wrong format or version, missing entries, bad values).
        """
        path = Path(path)
        if not path.is_file():
            raise FileFormatError(f"{path}: no such SCT file")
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
        try:
            return cls.from_dict(data)
        except KeyError as exc:
            raise FileFormatError(f"{path}: missing entry {exc}") from exc
        except (TypeError, ValueError, AttributeError, IndexError, SctSimError) as exc:
            raise FileFormatError(f"{path}: malformed entry ({exc})") from exc
