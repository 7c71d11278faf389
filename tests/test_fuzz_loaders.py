"""Fuzzed loaders: mutated real SCT and demonstration files only ever give the project's error.

Every mutation starts from a shipped file (assets/sct/pick_cup_object.json,
assets/demos/pick_cup.npz) and changes it the way corruption, hand edits or another program
would: truncation, a value of another type, huge and non-finite numbers, deep nesting, missing
and extra keys, object
arrays. The property: loading either succeeds or raises :class:`FileFormatError` with one line
naming the file; nothing else (no OverflowError, RecursionError, numpy warning) comes out.
The concrete cases of issue #14 follow the properties.
"""

import io
import json
import math
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from sct_sim.demos import DemoSet
from sct_sim.errors import FileFormatError
from sct_sim.sct import SharedControlTemplate

ASSETS = Path(__file__).resolve().parents[1] / "assets"
SCT_FILE = ASSETS / "sct" / "pick_cup_object.json"
DEMO_FILE = ASSETS / "demos" / "pick_cup.npz"
SCT_TEXT = SCT_FILE.read_text()
SCT_DATA = json.loads(SCT_TEXT)
with np.load(DEMO_FILE, allow_pickle=False) as _npz:
    DEMO_ARRAYS = {k: _npz[k] for k in _npz.files}
DEMO_META = json.loads(str(DEMO_ARRAYS["meta"][()]))

FUZZ = settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)

#: Values that replace a node: other types, huge, tiny and non-finite numbers, nesting.
VALUES = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(10**6), 10**6),
    st.sampled_from([10**400, -(10**400), 1e300, -1e300, 1e-300, 0.0, -0.0, 1e999, -1e999,
                     math.nan, 2**63, 0.5]),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=8),
    st.lists(st.floats(allow_nan=True), max_size=5),
    st.dictionaries(st.text(max_size=4), st.integers(), max_size=3),
    st.integers(1, 300).map(lambda n: json.loads("[" * n + "]" * n)),
)


def assert_one_clean_error(load, path: Path):
    """``load(path)`` succeeds or raises FileFormatError with one line naming ``path``."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a numpy overflow warning counts as a failure too
        try:
            load(path)
        except FileFormatError as exc:
            msg = str(exc)
            assert "\n" not in msg, msg
            assert str(path) in msg, msg
            assert "allow_pickle" not in msg, msg


# ------------------------------------------------------------------------ the SCT file
def _nodes(node):
    """Every (container, key) in a JSON tree, with the reference list trimmed for speed."""
    items = node.items() if isinstance(node, dict) else enumerate(node)
    for key, child in items:
        yield node, key
        if isinstance(child, dict | list) and len(child) < 20:  # skip the long number tables
            yield from _nodes(child)
        elif isinstance(child, list):  # but visit a few of their entries
            for k in (0, len(child) // 2, len(child) - 1):
                yield child, k
                if isinstance(child[k], list):
                    yield from _nodes(child[k])


@st.composite
def mutated_sct(draw):
    data = json.loads(SCT_TEXT)
    for _ in range(draw(st.integers(1, 3))):
        nodes = list(_nodes(data))
        if not nodes:
            break
        node, key = draw(st.sampled_from(nodes))
        op = draw(st.sampled_from(["replace", "delete", "extra", "wrap"]))
        if op == "replace":
            node[key] = draw(VALUES)
        elif op == "delete":
            del node[key]
        elif op == "extra" and isinstance(node, dict):
            node[draw(st.text(min_size=1, max_size=6))] = draw(VALUES)
        else:
            node[key] = [node[key]]
    return json.dumps(data)


@pytest.mark.slow
@FUZZ
@given(text=mutated_sct())
def test_mutated_sct_gives_only_a_one_line_error(tmp_path, text):
    path = tmp_path / "fuzz.json"
    path.write_text(text)
    assert_one_clean_error(SharedControlTemplate.load, path)


@FUZZ
@given(
    cut=st.integers(0, len(SCT_TEXT) - 1),
    token=st.sampled_from(["", "1e999", "-1e999", "NaN", "Infinity", "1e300", "true", "null",
                           '"x"', "[]", "{}", "[[[[", "}", "9" * 400]),
)
def test_sct_text_cut_or_spliced_gives_only_a_one_line_error(tmp_path, cut, token):
    """Truncate at any byte, or splice a token where a number was."""
    path = tmp_path / "fuzz.json"
    path.write_text(SCT_TEXT[:cut] + token)
    assert_one_clean_error(SharedControlTemplate.load, path)
    # the token in place of the number that starts at or after the cut
    j = next((i for i in range(cut, len(SCT_TEXT)) if SCT_TEXT[i] in "-0123456789"), None)
    if j is not None:
        k = j
        while k < len(SCT_TEXT) and SCT_TEXT[k] in "-+.eE0123456789":
            k += 1
        path.write_text(SCT_TEXT[:j] + (token or "1e999") + SCT_TEXT[k:])
        assert_one_clean_error(SharedControlTemplate.load, path)


# ------------------------------------------------------------------------ the demo file
FIELDS = sorted(k for k in DEMO_ARRAYS if k != "meta")


def _save_npz(path: Path, arrays: dict, allow_pickle: bool = False) -> None:
    buf = io.BytesIO()
    np.savez(buf, allow_pickle=allow_pickle, **arrays)
    path.write_bytes(buf.getvalue())


@st.composite
def mutated_arrays(draw):
    arrays = dict(DEMO_ARRAYS)
    meta = json.loads(json.dumps(DEMO_META))
    for _ in range(draw(st.integers(1, 3))):
        op = draw(st.sampled_from(["value", "dtype", "shape", "delete", "extra", "meta",
                                   "object"]))
        key = draw(st.sampled_from(sorted(k for k in arrays if k != "meta")))
        arr = np.array(arrays[key])
        if op in ("value", "dtype") and (arr.dtype.kind not in "iufb" or arr.size == 0):
            op = "delete"  # an earlier round made it text or objects
        if op == "shape" and (arr.ndim == 0 or arr.size == 0):
            op = "delete"  # an earlier round made it a scalar or empty: no rows to cut
        if op == "value":
            flat = arr.reshape(-1).astype(float)
            i = draw(st.integers(0, flat.size - 1))
            flat[i] = draw(st.sampled_from([np.nan, np.inf, -np.inf, 1e300, -1e300, 1e-300]))
            arrays[key] = flat.reshape(arr.shape)
        elif op == "dtype":
            kind = draw(st.sampled_from(["U", "S", "c16", "bool", "f4", "i1"]))
            if kind in ("U", "S"):
                arrays[key] = arr.astype(str).astype(kind)
            else:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    arrays[key] = arr.astype(kind)
        elif op == "shape":
            how = draw(st.sampled_from(["rows", "flat", "extra_dim", "empty", "scalar"]))
            if how == "rows":
                arrays[key] = arr[: draw(st.integers(0, max(0, len(arr) - 1)))]
            elif how == "flat":
                arrays[key] = arr.reshape(-1)
            elif how == "extra_dim":
                arrays[key] = arr[..., None]
            elif how == "empty":
                arrays[key] = arr[:0]
            else:
                arrays[key] = arr.reshape(-1)[0]
        elif op == "delete":
            arrays.pop(key, None)
        elif op == "extra":
            arrays[draw(st.text("abcdefgh.", min_size=1, max_size=8))] = np.zeros(3)
        elif op == "object":
            arrays[key] = np.array([{"a": 1}, None], dtype=object)
        else:
            mkey = draw(st.sampled_from(sorted(meta)))
            if draw(st.booleans()):
                meta[mkey] = draw(VALUES)
            else:
                del meta[mkey]
    arrays["meta"] = np.array(json.dumps(meta))
    return arrays


@settings(max_examples=60, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@pytest.mark.slow
@given(arrays=mutated_arrays())
def test_mutated_demo_file_gives_only_a_one_line_error(tmp_path, arrays):
    path = tmp_path / "fuzz.npz"
    _save_npz(path, arrays, allow_pickle=True)
    assert_one_clean_error(DemoSet.load, path)


DEMO_BYTES = DEMO_FILE.read_bytes()


@FUZZ
@given(cut=st.integers(0, len(DEMO_BYTES) - 1), flip=st.integers(0, len(DEMO_BYTES) - 1))
@example(cut=0, flip=550)  # a flipped .npy header byte: numpy raised SyntaxError (CI)
def test_demo_bytes_cut_or_flipped_give_only_a_one_line_error(tmp_path, cut, flip):
    path = tmp_path / "fuzz.npz"
    path.write_bytes(DEMO_BYTES[:cut])
    assert_one_clean_error(DemoSet.load, path)
    data = bytearray(DEMO_BYTES)
    data[flip] ^= 0xFF
    path.write_bytes(bytes(data))
    assert_one_clean_error(DemoSet.load, path)


# ------------------------------------------------------------------------ issue #14's cases
def _sct_with(tmp_path, edit) -> Path:
    data = json.loads(SCT_TEXT)
    edit(data)
    path = tmp_path / "case.json"
    path.write_text(json.dumps(data))
    return path


def _load_error(load, path) -> str:
    with pytest.raises(FileFormatError) as info:
        load(path)
    msg = str(info.value)
    assert "\n" not in msg and str(path) in msg
    return msg


def test_n_std_1e300_is_one_line(tmp_path):
    path = _sct_with(tmp_path, lambda d: d["states"][0]["cylinder"].update(n_std=1e300))
    msg = _load_error(SharedControlTemplate.load, path)
    assert "states[0].cylinder.n_std" in msg and "(0, 1000]" in msg


def test_n_points_1e999_is_one_line(tmp_path):
    path = tmp_path / "case.json"
    path.write_text(SCT_TEXT.replace('"n_points": 100', '"n_points": 1e999', 1))
    msg = _load_error(SharedControlTemplate.load, path)
    assert "states[0].cylinder.n_points" in msg and "inf" in msg


def test_nesting_200000_levels_is_one_line(tmp_path):
    path = tmp_path / "case.json"
    path.write_text("[" * 200_000 + "]" * 200_000)
    assert "nested too deeply" in _load_error(SharedControlTemplate.load, path)
    deep = {"format": "sct_sim.sct", "version": 1}
    path.write_text(json.dumps(deep)[:-1] + ', "states": ' + "[" * 200_000 + "]" * 200_000 + "}")
    assert "nested too deeply" in _load_error(SharedControlTemplate.load, path)


def test_nan_quaternion_says_nan(tmp_path):
    def edit(d):
        d["states"][0]["orientation"]["quaternions"][3][0] = math.nan
    msg = _load_error(SharedControlTemplate.load, _sct_with(tmp_path, edit))
    assert "NaN" in msg and "quaternions" in msg and "got (100, 4)" not in msg


def test_a_directory_is_said_to_be_one(tmp_path):
    assert "is a directory" in _load_error(SharedControlTemplate.load, tmp_path)
    assert "is a directory" in _load_error(DemoSet.load, tmp_path)


def test_a_non_npz_demo_file_gets_no_allow_pickle_hint(tmp_path):
    path = tmp_path / "demos.npz"
    for content in (b"hello", json.dumps(SCT_DATA).encode(), b"\x80\x04K\x01."):  # pickle too
        path.write_bytes(content)
        msg = _load_error(DemoSet.load, path)
        assert "allow_pickle" not in msg and "not an .npz" in msg


def test_an_object_array_in_a_demo_file_is_refused_without_unpickling(tmp_path):
    arrays = dict(DEMO_ARRAYS)
    arrays["demo0.time"] = np.array([object()], dtype=object)
    path = tmp_path / "demos.npz"
    _save_npz(path, arrays, allow_pickle=True)
    msg = _load_error(DemoSet.load, path)
    assert "'demo0.time' holds Python objects" in msg and "allow_pickle" not in msg


def test_huge_demo_values_are_refused(tmp_path):
    arrays = dict(DEMO_ARRAYS)
    pos = arrays["demo1.tcp_pos"].copy()
    pos[10, 2] = 1e300
    arrays["demo1.tcp_pos"] = pos
    path = tmp_path / "demos.npz"
    _save_npz(path, arrays)
    assert "demo 1: 'tcp_pos' has a value beyond" in _load_error(DemoSet.load, path)
