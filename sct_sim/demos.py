"""Demonstration files (docs/design.md §7.1).

One ``.npz`` file holds a set of demonstrations recorded on one scene. It loads with
``np.load(path, allow_pickle=False)``: metadata is a JSON string stored as a 0-d unicode array,
and every demonstration ``i`` contributes arrays named ``demo{i}.{field}``:

=============== =========== ==========================================================
field           shape       meaning
=============== =========== ==========================================================
``time``        (T,)        sim time of each sample in seconds, strictly increasing
``tcp_pos``     (T, 3)      measured TCP position, world frame, metres
``tcp_quat``    (T, 4)      measured TCP orientation, unit quaternion, MuJoCo order wxyz
``target_pos``  (T, 3)      TCP target sent to the controller at that sample
``target_quat`` (T, 4)      TCP target orientation (wxyz)
``gripper``     (T,)        gripper command, 0 = open, 1 = closed
``opening``     (T,)        measured finger opening in metres
``qpos``        (T, nq)     all joint positions
``object_pose`` (T, 7)      object position and orientation (xyz, wxyz)
``command``     (T, 3)      user joystick command in [-1, 1]^3 (zeros for scripted demos)
``phase``       (T,)        index into ``meta["state_names"]`` (e.g. 0 approach, 1 lift)
``mj_state``    (T, S)      ``Simulation.state()``: MuJoCo's ``mjSTATE_INTEGRATION`` state, the IK
                            configuration (7) and the object's rest height, for exact playback
``site_pos``    (T, 3K)     positions of the K sites named in ``meta["site_names"]`` (e.g. the
                            mouth a drink is carried to), world frame; optional (K = 0)
``correcting``  (T,)        1 where the SCT was in correction mode (the person bent the model
                            instead of driving), else 0; optional (all 0)
=============== =========== ==========================================================

``meta`` holds ``format`` (``"sct_sim.demos"``), ``version``, ``scene``, ``created`` (ISO 8601),
``source`` (``"scripted"``, ``"browser"`` or ``"trial"``), ``state_names``, ``n_demos`` and
optionally ``site_names`` and ``episode`` (a recorded trial's configuration and record, see
:mod:`sct_sim.trials.episodes`). A reader ignores arrays of other names (an episode's tubes).
"""

from __future__ import annotations

import datetime as _dt
import json
import tokenize
import zipfile
import zlib
from dataclasses import dataclass, field, fields
from pathlib import Path

import numpy as np

from sct_sim.errors import FileFormatError, InvalidInputError, one_line
from sct_sim.fileio import FileKind, atomic_savez
from sct_sim.resources import check_is_file

FORMAT = "sct_sim.demos"
VERSION = 1
SOURCES = ("scripted", "browser", "trial")
#: Bound on every recorded value except the MuJoCo state: the quantities are metres, seconds,
#: unit quaternions and commands in [-1, 1], so anything beyond 1e6 is corruption, and the
#: learning code's squares and products of such values stay finite.
MAX_ABS = 1e6
#: Most demonstrations one file may claim to hold (a corrupt count must not loop for hours).
MAX_DEMOS = 100_000


def _holds_demos(path: Path) -> bool:
    """Whether ``path`` is an ``.npz`` (a zip archive) with a ``meta`` record."""
    try:
        with zipfile.ZipFile(path) as z:
            return "meta.npy" in z.namelist()
    except (OSError, EOFError, ValueError, zipfile.BadZipFile):  # not a zip, or a broken one
        return False


#: What a demonstration output may replace (:func:`sct_sim.fileio.check_outputs`).
DEMO_FILE = FileKind("a demonstration .npz file", _holds_demos)

# field -> trailing shape (None: any width, fixed within a demo)
_FIELDS: dict[str, tuple[int | None, ...]] = {
    "time": (),
    "tcp_pos": (3,),
    "tcp_quat": (4,),
    "target_pos": (3,),
    "target_quat": (4,),
    "gripper": (),
    "opening": (),
    "qpos": (None,),
    "object_pose": (7,),
    "command": (3,),
    "phase": (),
    "mj_state": (None,),
    "site_pos": (None,),
    "correcting": (),
}
#: Fields a file may lack (written before they existed): they load empty (width 0) or zero.
_OPTIONAL = ("site_pos", "correcting")


@dataclass
class Demo:
    """One recorded demonstration; all arrays share their first dimension T (samples)."""

    time: np.ndarray
    tcp_pos: np.ndarray
    tcp_quat: np.ndarray
    target_pos: np.ndarray
    target_quat: np.ndarray
    gripper: np.ndarray
    opening: np.ndarray
    qpos: np.ndarray
    object_pose: np.ndarray
    command: np.ndarray
    phase: np.ndarray
    mj_state: np.ndarray
    site_pos: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    correcting: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def __post_init__(self) -> None:
        n = np.shape(self.time)[0] if np.ndim(self.time) else 0
        if np.size(self.site_pos) == 0 and np.shape(self.site_pos) != (n, 0):
            self.site_pos = np.zeros((n, 0))  # recorded without sites
        if np.size(self.correcting) == 0:
            self.correcting = np.zeros(n)  # recorded outside correction mode
        for f in fields(self):
            dtype = np.int64 if f.name == "phase" else np.float64
            setattr(self, f.name, np.asarray(getattr(self, f.name), dtype=dtype))

    def site(self, site_names: tuple[str, ...], name: str) -> np.ndarray:
        """(T, 3) positions of one recorded site, given the set's ``site_names``."""
        if name not in site_names:
            raise InvalidInputError(
                f"the demonstrations record no site {name!r} (they record "
                f"{list(site_names) or 'none'})"
            )
        k = site_names.index(name)
        return self.site_pos[:, 3 * k : 3 * k + 3]

    def __len__(self) -> int:
        return int(self.time.shape[0])

    def validate(self, where: str = "demo") -> None:
        """Check shapes and values; raise :class:`InvalidInputError` naming the problem."""
        if self.time.ndim != 1:
            raise InvalidInputError(f"{where}: 'time' has shape {self.time.shape}, expected (T,)")
        n = len(self)
        if n < 2:
            raise InvalidInputError(f"{where}: needs at least 2 samples, got {n}")
        for name, trailing in _FIELDS.items():
            arr = getattr(self, name)
            ok = arr.ndim == 1 + len(trailing) and arr.shape[0] == n
            ok = ok and all(t is None or t == w for t, w in zip(trailing, arr.shape[1:]))
            if not ok:
                want = ", ".join(["T"] + ["*" if t is None else str(t) for t in trailing])
                raise InvalidInputError(
                    f"{where}: '{name}' has shape {arr.shape}, expected ({want}) with T = {n}"
                )
            if not np.all(np.isfinite(arr)):
                raise InvalidInputError(f"{where}: '{name}' contains NaN or inf")
            if name != "mj_state" and arr.size and np.abs(arr).max() > MAX_ABS:
                raise InvalidInputError(f"{where}: '{name}' has a value beyond ±{MAX_ABS:g}")
        if np.any(np.diff(self.time) <= 0):
            raise InvalidInputError(f"{where}: 'time' is not strictly increasing")
        for name in ("tcp_quat", "target_quat"):
            if np.any(np.linalg.norm(getattr(self, name), axis=1) < 1e-6):
                raise InvalidInputError(f"{where}: '{name}' has a zero quaternion")
        if np.any((self.gripper < 0) | (self.gripper > 1)):
            raise InvalidInputError(f"{where}: 'gripper' must lie in [0, 1]")
        if not np.all((self.correcting == 0) | (self.correcting == 1)):
            raise InvalidInputError(f"{where}: 'correcting' must hold 0 or 1")

    def segment(self, phase: int) -> slice:
        """The contiguous sample range of one phase (state) of the demonstration."""
        idx = np.flatnonzero(self.phase == phase)
        if idx.size == 0:
            raise InvalidInputError(f"demo has no samples in phase {phase}")
        if np.any(np.diff(idx) != 1):
            raise InvalidInputError(f"phase {phase} is not one contiguous segment")
        return slice(int(idx[0]), int(idx[-1]) + 1)


@dataclass
class DemoSet:
    """Demonstrations recorded on one scene, with their metadata."""

    demos: list[Demo]
    scene: str
    source: str = "scripted"
    state_names: tuple[str, ...] = ("approach", "lift")
    site_names: tuple[str, ...] = ()
    #: A recorded trial's configuration and record (``source == "trial"``), else None.
    episode: dict | None = None
    created: str = field(
        default_factory=lambda: _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")
    )

    def validate(self) -> None:
        if not self.demos:
            raise InvalidInputError("demo set is empty")
        if self.source not in SOURCES:
            raise InvalidInputError(f"source must be one of {SOURCES}, got {self.source!r}")
        widths = None
        for i, demo in enumerate(self.demos):
            demo.validate(f"demo {i}")
            if demo.phase.min() < 0 or demo.phase.max() >= len(self.state_names):
                raise InvalidInputError(
                    f"demo {i}: 'phase' values must index state_names {list(self.state_names)}"
                )
            w = (demo.qpos.shape[1], demo.mj_state.shape[1])
            if widths is not None and w != widths:
                raise InvalidInputError(
                    f"demo {i}: qpos/mj_state widths {w} differ from demo 0's {widths}"
                )
            widths = w
            if demo.site_pos.shape[1] != 3 * len(self.site_names):
                raise InvalidInputError(
                    f"demo {i}: 'site_pos' has {demo.site_pos.shape[1]} columns, expected 3 per "
                    f"site of {list(self.site_names)}"
                )

    def save(self, path: str | Path) -> Path:
        """Validate and write the set atomically as ``.npz``."""
        return atomic_savez(path, self.arrays())

    def arrays(self) -> dict[str, np.ndarray]:
        """Validate; the arrays of the ``.npz`` file, by name (a writer may add its own)."""
        self.validate()
        meta = {
            "format": FORMAT,
            "version": VERSION,
            "scene": self.scene,
            "created": self.created,
            "source": self.source,
            "state_names": list(self.state_names),
            "n_demos": len(self.demos),
            "site_names": list(self.site_names),
        }
        if self.episode is not None:
            meta["episode"] = self.episode
        arrays: dict[str, np.ndarray] = {"meta": np.array(json.dumps(meta))}
        for i, demo in enumerate(self.demos):
            for name in _FIELDS:
                arrays[f"demo{i}.{name}"] = getattr(demo, name)
        return arrays

    @classmethod
    def load(cls, path: str | Path) -> DemoSet:
        """Load and validate a demonstration file.

        Raises:
            FileFormatError: the file is missing, not an npz, truncated, of another format or
                version, or its arrays are inconsistent. The message names the file.
        """
        path = Path(path)
        check_is_file(path, "demos")
        data = _read_npz(path)
        meta_arr = data.get("meta")
        if meta_arr is None or meta_arr.ndim != 0 or meta_arr.dtype.kind != "U":
            raise FileFormatError(f"{path}: missing or unreadable 'meta' record")
        try:
            meta = json.loads(str(meta_arr[()]))
        except (json.JSONDecodeError, RecursionError) as exc:
            raise FileFormatError(f"{path}: missing or unreadable 'meta' record") from exc
        if not isinstance(meta, dict) or meta.get("format") != FORMAT:
            raise FileFormatError(f"{path}: not an sct_sim demonstration file")
        if meta.get("version") != VERSION:
            raise FileFormatError(
                f"{path}: format version {meta.get('version')!r} is not supported "
                f"(this sct_sim reads version {VERSION})"
            )
        try:
            n = meta["n_demos"]
            if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= MAX_DEMOS:
                raise InvalidInputError(
                    f"meta 'n_demos' must be an integer in [1, {MAX_DEMOS}], got {n!r}"
                )
            text = {k: meta[k] for k in ("scene", "source", "created")}
            names = meta["state_names"]
            sites = meta.get("site_names", [])
            episode = meta.get("episode")
            if episode is not None and not isinstance(episode, dict):
                raise InvalidInputError(f"meta 'episode' must be a record, got {episode!r:.40}")
            if not isinstance(sites, list) or not all(isinstance(s, str) for s in sites):
                raise InvalidInputError(f"meta 'site_names' must be a list of names, got "
                                        f"{sites!r:.40}")
            for key, value in [*text.items(), *(("state_names", v) for v in
                                                  (names if isinstance(names, list) else [0]))]:
                if not isinstance(value, str):
                    raise InvalidInputError(f"meta {key!r} must hold text, got {value!r:.40}")
            demos = []
            for i in range(n):
                arrays = {}
                for name in _FIELDS:
                    key = f"demo{i}.{name}"
                    if name in _OPTIONAL and key not in data:
                        continue
                    arr = data[key]
                    kinds = "iu" if name == "phase" else "iuf"
                    if arr.dtype.kind not in kinds:
                        what = "integers" if name == "phase" else "numbers"
                        raise InvalidInputError(
                            f"demo {i}: '{name}' must hold {what}, got dtype {arr.dtype}"
                        )
                    arrays[name] = arr
                demos.append(Demo(**arrays))
            out = cls(
                demos=demos,
                scene=text["scene"],
                source=text["source"],
                state_names=tuple(names),
                site_names=tuple(sites),
                episode=episode,
                created=text["created"],
            )
            out.validate()
        except KeyError as exc:
            raise FileFormatError(f"{path}: missing entry {exc}") from exc
        except InvalidInputError as exc:
            raise FileFormatError(f"{path}: {exc}") from exc
        return out


def _read_npz(path: Path) -> dict[str, np.ndarray]:
    """Every array of an ``.npz`` file, read without ever unpickling anything."""
    # np.load reads a non-zip file as .npy or as a pickle, and its error then suggests
    # allow_pickle=True; a demo file is always a zip archive, so say so instead.
    try:
        with path.open("rb") as f:
            magic = f.read(4)
    except OSError as exc:
        raise FileFormatError(f"{path}: cannot read ({exc.strerror})") from exc
    if magic != b"PK\x03\x04" or not zipfile.is_zipfile(path):  # np.load's test, and the end
        raise FileFormatError(
            f"{path}: not an .npz demonstration file (not a zip archive; truncated?)"
        )
    data = {}
    try:
        with np.load(path, allow_pickle=False) as npz:
            for key in npz.files:
                try:
                    data[key] = npz[key]
                except ValueError as exc:
                    if "allow_pickle" not in str(exc):
                        raise
                    raise FileFormatError(
                        f"{path}: array {key!r} holds Python objects, which sct_sim never "
                        "loads (they could run code); not a demonstration file"
                    ) from None
    # numpy parses each array's header with ast.literal_eval: a damaged header raises
    # SyntaxError, tokenize.TokenError or TypeError.
    except (OSError, ValueError, EOFError, SyntaxError, TypeError, tokenize.TokenError,
            zipfile.BadZipFile, zlib.error) as exc:
        reason = one_line(exc)
        raise FileFormatError(
            f"{path}: not a readable .npz demonstration file ({reason})"
        ) from exc
    return data
