"""The SCT file (JSON, written atomically): its format, and the reading that checks every value
of it (errors name the entry: ``states[0].reference.s``) and the writing of
:class:`~sct_sim.sct.template.SharedControlTemplate` and its states.

The format::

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

import json
from pathlib import Path
from typing import Any, cast

import numpy as np

from sct_sim.errors import FileFormatError, InvalidInputError, SctSimError, one_line
from sct_sim.fileio import tagged_json_kind
from sct_sim.learning import KMP
from sct_sim.learning.taskframes import FRAME_KINDS, FrameKind, FrameReference
from sct_sim.sct.bounds import MAX_N_POINTS, MAX_N_STD
from sct_sim.sct.entries import (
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
from sct_sim.sct.input_mappings import INPUT_MAPPINGS, Translation, input_mapping_from_dict
from sct_sim.sct.template import GRIPPER_MODES, GripperMode, SctState, SharedControlTemplate
from sct_sim.sct.tilt import TiltState
from sct_sim.sct.transitions import transition_from_dict

FORMAT = "sct_sim.sct"
#: What an SCT output may replace (:func:`sct_sim.fileio.check_outputs`).
SCT_FILE = tagged_json_kind("an SCT file", FORMAT)
VERSION = 1


def state_to_dict(state: SctState) -> dict[str, Any]:
    """A learned state's entry in the file."""
    return {
        "name": state.name,
        "gripper": state.gripper,
        "transition": state.transition.to_dict(),
        # The paper's translation is the default and is left out, so that files written
        # before mappings were named load and save byte for byte.
        **({} if state.input_mapping.to_dict() == Translation().to_dict()
           else {"input_mapping": state.input_mapping.to_dict()}),
        "kmp": {
            "kernel": kernel_to_dict(state.kmp.kernel),
            "lambda1": state.kmp.lambda1,
            "lambda2": state.kmp.lambda2,
            "alpha": state.kmp.alpha,
        },
        **_reference_dict(state),
        "cylinder": {"n_points": state.n_points, "n_std": state.n_std},
        "orientation": {"convention": "xyzw", "quaternions": state.orientations.tolist()},
        "decorrelate": state.decorrelate,
        "anchor": state.anchor,
        "corrections": [
            [{"s_hat": a.s_hat, "xi_hat": a.xi_hat.tolist()} for a in c]
            for c in state.corrections
        ],
        "correction_records": [dict(r) for r in state.correction_records],
    }


def _reference_dict(state: SctState) -> dict[str, Any]:
    if not state.frames:
        return {"reference": reference_to_dict(state.s, state.mu, state.sigma)}
    assert state.default_start is not None  # checked in __post_init__
    return {
        "frames": [{"type": f.kind, "reference": reference_to_dict(f.s, f.mu, f.sigma)}
                   for f in state.frames],
        "default_start": np.asarray(state.default_start, dtype=float).tolist(),
    }


def learned_state_from_dict(d: Any, where: str = "state") -> SctState:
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
    return SctState(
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


def state_from_dict(d: Any, where: str) -> SctState | TiltState:
    """One state of the file, learned or hand-coded (by its ``"kind"``), checked; errors name
    it by ``where``."""
    kind = d.get("kind", "learned") if isinstance(d, dict) else "learned"
    if kind == "learned":
        state = learned_state_from_dict(d, where)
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


def sct_to_dict(sct: SharedControlTemplate) -> dict[str, Any]:
    """The whole file's content."""
    return {
        "format": FORMAT,
        "version": VERSION,
        "name": sct.name,
        "object": sct.object_kind,
        "scene": sct.scene,
        "created": sct.created,
        "source": sct.source,
        "input_mapping": {"type": "translation", "v_max": sct.v_max},
        "states": [s.to_dict() for s in sct.states],
    }


def sct_from_dict(d: Any) -> SharedControlTemplate:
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
    return SharedControlTemplate(
        name=string(d, "name", ""),
        object_kind=string(d, "object", ""),
        states=[state_from_dict(s, f"states[{i}]") for i, s in enumerate(states)],
        v_max=number(mapping, "v_max", "input_mapping", 0.0, lo_open=True),
        scene=string(d, "scene", ""),
        source=string(d, "source", ""),
        created=string(d, "created", ""),
    )


def load_sct(path: str | Path) -> SharedControlTemplate:
    """Read and validate an SCT file.

    Raises:
        FileFormatError: one line naming the file and the problem (missing, not JSON,
            truncated, wrong format or version, missing entries, bad values).
    """
    from sct_sim.resources import check_is_file

    path = Path(path)
    check_is_file(path, "sct")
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
        return sct_from_dict(data)
    except SctSimError as exc:
        raise FileFormatError(f"{path}: {one_line(exc)}") from exc
    except (ArithmeticError, np.linalg.LinAlgError) as exc:
        # Values that pass every range check but make the KMP singular or overflow.
        raise FileFormatError(
            f"{path}: its reference distribution cannot be fitted ({one_line(exc)})"
        ) from exc
