"""The page's own input channel: held keys, held hold buttons and the browser's gamepad, per
browser, paired with the viser client they belong to (docs/design.md §8).

viser's hotkeys send no key-up, its hold buttons' release comes late on a busy page, and it has
no gamepad, so the page carries a small script of its own (``sct_sim/ui/input.js``, inserted by
the gateway) that sends the browser's input state over a websocket of its own. This module is
the session's side of it:

- **Pairing.** Each viser client is given a random :data:`CODE_BYTES`-byte code
  (:meth:`InputChannels.code_for`), shown only to that browser (hidden in its panel). The
  script reads it from the page and sends it as its channel's first message; a channel whose
  first message names no current code is closed. So a channel speaks for exactly one client and
  the pilot/watcher rule applies to it as to the knob.
- **State.** Every later message is the whole state: ``{"seq": n, "t": ms, "keys": [x, y, z],
  "pad": {"axes": [...], "buttons": [...]} | null}`` (``t`` on the page's clock, see
  :class:`HeldTime`; the held keys' and hold buttons' axes
  in [−1, 1] (the buttons found in the panel by the labels the panel gives,
  :func:`~sct_sim.ui.panel.hold_buttons_json`), the
  standard-layout gamepad's ``axes`` and buttons' ``pressed``, seq increasing). It replaces the
  client's :class:`~sct_sim.devices.RemoteDevice` state, so a release (all zero) stops the arm
  on the next control tick. A channel silent for more than
  :data:`~sct_sim.devices.STALE_AFTER_S` while something is held counts as zero (the script
  repeats such a state every frame, at most every :data:`PROOF_S`, or every
  :data:`HEARTBEAT_S` when no frame is drawn; one holding nothing only once). A closed
  channel counts as released.
- **Held time.** A deflection moves the arm for at most as long as the page has seen it held
  (:class:`HeldTime`): the page's clock between the messages that say so, not the time its
  messages took to arrive. A page that runs its release's handler late (a slow frame) has not
  vouched for the time in between, so a 0.1 s tap moves at most 0.1 s however late its release
  arrives (as long as the page runs an input event before its next check once 50 ms old).
- **Bad input.** A message that is not such a state (not JSON, wrong fields, out of range, too
  long, an old seq) is dropped and counted in :attr:`InputChannels.malformed`; the state stays.
"""

from __future__ import annotations

import json
import math
import secrets
import threading
import time
from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np

from sct_sim.devices import Button, RemoteDevice
from sct_sim.devices.device import STALE_AFTER_S, is_stale
from sct_sim.devices.gamepad import standard_gamepad
from sct_sim.errors import InvalidInputError

#: Random bytes of a pairing code (its text is twice as many hex digits).
CODE_BYTES = 16
#: Longest message the channel reads, characters: a state is under 200.
MAX_INPUT_CHARS = 1024
#: Most axes and buttons a gamepad's state may have (the standard layout has 4 and 17).
MAX_PAD_AXES = 16
MAX_PAD_BUTTONS = 32
#: How often the script repeats a state with something held, s, when the page draws no frame
#: (it repeats it every frame otherwise, at most every PROOF_S).
HEARTBEAT_S = 0.1
#: Shortest interval between the script's repeats of a held state, s.
PROOF_S = 0.015


class HeldTime:
    """How long the page has seen its current deflection held, and how long the session has
    moved for it: the session moves a tick only while the page has vouched for that tick.

    Each state message says, on the page's clock, until when the page knows its state held (an
    event's time stamp; a repeat, the page's previous check or 50 ms ago, whichever is later, by
    when every earlier input event has run: a release during a slow frame reaches the session
    before a repeat that would vouch for the time after it). A deflection held from one message
    to the next was held for the time between them, however long the page took to say so; what
    the session has not moved yet is kept for at most :data:`~sct_sim.devices.STALE_AFTER_S`
    (held time older than that counts as zero, as any device's stale state). So a press moves
    nothing until the page says it is still held (a frame or two later), and a release stops the
    arm and forgets what was not moved: the arm lags the hand by a frame or two and never moves
    longer than the hand held. Messages from different pages (a reload) are not
    compared: the first of a page starts its count afresh.
    """

    def __init__(self) -> None:
        self.seen = 0.0  # s of the current deflection the page vouched for
        self.moved = 0.0  # s the session moved for it
        self._page: object = None
        self._last_t = 0.0
        self._held = False

    def message(self, page: object, t: float, held: bool) -> None:
        """A state from ``page`` that held until ``t`` (the page's clock, s) holds a deflection
        from then on or not."""
        if page is not self._page:
            self.seen = self.moved = 0.0
            self._page, self._last_t = page, t
        if self._held:  # held from the last message to this one
            self.seen = min(self.seen + max(t - self._last_t, 0.0),
                            self.moved + STALE_AFTER_S)
        if not held:
            self.seen = self.moved = 0.0
        self._last_t = max(t, self._last_t)
        self._held = held

    def spend(self, dt: float) -> bool:
        """Whether the session may move one more tick of ``dt`` s for the deflection (and count
        it as moved)."""
        if self.moved + dt > self.seen + 1e-9:
            return False
        self.moved += dt
        return True


class InputChannels:
    """Pairing codes and the channels' states, by viser client id. Thread-safe: codes are made
    in viser's threads, messages arrive on the gateway's, reads come from the sim thread.

    Args:
        steers: Whether a client steers now (the session's ``is_pilot``, which counts a watcher's
            input it refuses); asked of every state that holds something.
        clock: The session's clock.

    Attributes:
        malformed: Messages dropped as not a valid state.
        unpaired: Channels closed because their first message named no current code.
    """

    def __init__(self, steers: Callable[[int], bool] | None = None,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self._steers = steers
        self._clock = clock
        self._lock = threading.Lock()
        self._codes: dict[str, int] = {}
        self._devices: dict[int, RemoteDevice] = {}
        self._up_seen: dict[int, frozenset[Button]] = {}
        self._open: dict[int, int] = {}  # client -> its open, paired channels
        self._taker: int | None = None  # the client the last take was for (the pilot)
        self._latched: set[int] = set()  # took over holding something: zero until released
        self._sticks: dict[int, np.ndarray] = {}  # client -> its pad's sticks (calibration)
        self._held_time: dict[int, HeldTime] = {}
        self.malformed = 0
        self.unpaired = 0

    def code_for(self, client: int) -> str:
        """A new pairing code for ``client`` (replacing any earlier one)."""
        code = secrets.token_hex(CODE_BYTES)
        with self._lock:
            self._codes = {c: k for c, k in self._codes.items() if k != client}
            self._codes[code] = client
        return code

    def forget(self, client: int) -> None:
        """``client`` left: its code no longer pairs and its state is gone."""
        with self._lock:
            self._codes = {c: k for c, k in self._codes.items() if k != client}
            device = self._devices.pop(client, None)
            self._sticks.pop(client, None)
            self._held_time.pop(client, None)
            self._up_seen.pop(client, None)
            self._open.pop(client, None)
            self._latched.discard(client)
        if device is not None:
            device.close()

    def open(self) -> Channel:
        """A channel for one new websocket (unpaired until its first message)."""
        return Channel(self)

    def paired(self, client: int | None) -> bool:
        """True while ``client`` has an open, paired channel: its keys then come with key-up,
        and viser's leased hotkeys must not move the arm as well."""
        with self._lock:
            return self._open.get(client, 0) > 0 if client is not None else False

    def sticks(self, client: int | None) -> np.ndarray | None:
        """``client``'s gamepad sticks as its last state gave them (3,), before any profile and
        without its held keys and buttons (what calibration measures); None while it has no
        open channel or its page sees no gamepad."""
        with self._lock:
            if client is None or self._open.get(client, 0) == 0:
                return None
            sticks = self._sticks.get(client)
            return None if sticks is None else sticks.copy()

    def holds(self, client: int | None) -> bool:
        """True while ``client``'s channel holds a deflection that is not stale."""
        with self._lock:
            device = self._devices.get(client) if client is not None else None
            if device is None:
                return False
            reading = device.read()
            return bool(np.any(reading.command)) and not is_stale(reading, self._clock())

    def take(self, client: int | None, dt: float) -> tuple[np.ndarray, frozenset[Button]]:
        """``client``'s command for the next ``dt`` s (zero when it has none, it is stale or the
        page has not yet seen it held that long, :class:`HeldTime`) and the buttons that went
        down since the last take (each press once; a button held when the channel opened or
        through a stall fires only after a release). The first take for a new ``client``
        (control handed over) gives zero until whatever it held is let go."""
        with self._lock:
            device = self._devices.get(client) if client is not None else None
            if device is None or client is None:
                return np.zeros(3), frozenset()
            reading = device.read()
            # The script repeats only a state that holds something: an old one holding nothing
            # is the current one, an old one holding something is a stall.
            held = bool(np.any(reading.command) or reading.buttons)
            if client != self._taker:
                # A new pilot: what it held while it watched moves nothing until let go (it
                # was not steering when it pressed), and its held buttons fire only after a
                # release.
                if self._taker is not None:
                    self._up_seen[client] = frozenset()
                    if held:
                        self._latched.add(client)
                self._taker = client
            if client in self._latched:
                if held:
                    self._up_seen[client] = frozenset(Button) - reading.buttons
                    return np.zeros(3), frozenset()
                self._latched.discard(client)
            if held and is_stale(reading, self._clock()):
                self._up_seen[client] = frozenset()
                return np.zeros(3), frozenset()
            pressed = reading.buttons & self._up_seen.get(client, frozenset())
            self._up_seen[client] = frozenset(Button) - reading.buttons
            held_time = self._held_time.get(client)
            if not np.any(reading.command) or (held_time is not None and held_time.spend(dt)):
                return reading.command, pressed
            return np.zeros(3), pressed

    # ------------------------------------------------------------------ for Channel
    def _pair(self, code: str) -> tuple[int, RemoteDevice] | None:
        with self._lock:
            client = self._codes.get(code)
            if client is None:
                self.unpaired += 1
                return None
            device = self._devices.get(client)
            if device is None:
                device = self._devices[client] = RemoteDevice(
                    f"browser input {client}", self._clock)
                self._up_seen[client] = frozenset()
            self._open[client] = self._open.get(client, 0) + 1
            return client, device

    def _closed(self, client: int, channel: Channel) -> None:
        with self._lock:
            self._set_sticks(client, None)
            self._held_time.setdefault(client, HeldTime()).message(channel, 0.0, False)
            if self._open.get(client, 0) > 1:
                self._open[client] -= 1
            else:
                self._open.pop(client, None)

    def _ask_steers(self, client: int) -> None:
        if self._steers is not None:
            self._steers(client)

    def _received(self, client: int, channel: Channel, device: RemoteDevice, state: State,
                  held: bool) -> None:
        with self._lock:  # the state and its held time change together for take()
            device.push(state.command, state.buttons)  # (checked already: cannot raise)
            self._held_time.setdefault(client, HeldTime()).message(channel, state.t, held)
            self._set_sticks(client, state.sticks)

    def _set_sticks(self, client: int, sticks: np.ndarray | None) -> None:
        if sticks is None:
            self._sticks.pop(client, None)
        else:
            self._sticks[client] = sticks

    def _drop(self) -> None:
        with self._lock:
            self.malformed += 1


class Channel:
    """One input websocket's side of :class:`InputChannels` (made by :meth:`InputChannels.open`).
    """

    def __init__(self, owner: InputChannels) -> None:
        self._owner = owner
        self._device: RemoteDevice | None = None
        self._client = -1
        self._seq = -1

    @property
    def paired(self) -> bool:
        return self._device is not None

    def receive(self, message: str | bytes) -> bool:
        """Handle one message; False means close the channel (it failed to pair)."""
        if self._device is None:
            code = _pairing_code(message)
            paired = None if code is None else self._owner._pair(code)
            if paired is None:
                return False
            self._client, self._device = paired
            self._device.push(np.zeros(3))  # paired: live, nothing held
            return True
        try:
            state = parse_message(message)
        except InvalidInputError:
            self._owner._drop()
            return True
        if state.seq <= self._seq:
            self._owner._drop()
            return True
        self._seq = state.seq
        held = bool(np.any(state.command))
        if held or state.buttons:  # a watcher's is kept (it may be handed control) and counted
            self._owner._ask_steers(self._client)
        self._owner._received(self._client, self, self._device, state, held)
        return True

    def close(self) -> None:
        """The websocket ended: whatever it held is released at once."""
        if self._device is not None:
            self._device.push(np.zeros(3))
            self._owner._closed(self._client, self)
            self._device = None


def _pairing_code(message: str | bytes) -> str | None:
    if not isinstance(message, str) or len(message) > MAX_INPUT_CHARS:
        return None
    try:
        data = json.loads(message)
    except ValueError:
        return None
    code = data.get("pair") if isinstance(data, dict) else None
    return code if isinstance(code, str) else None


class State(NamedTuple):
    """One state message, checked (:func:`parse_message`)."""

    seq: int
    #: Until when the page knows its earlier state held, and this one holds from: s on the
    #: page's clock (:class:`HeldTime`).
    t: float
    #: The held keys' axes plus the gamepad's sticks, clipped to [−1, 1]³.
    command: np.ndarray
    buttons: frozenset[Button]
    #: The gamepad's sticks alone (:func:`~sct_sim.devices.standard_gamepad`, the same mapping
    #: as a local gamepad), None without a gamepad.
    sticks: np.ndarray | None


def parse_message(message: str | bytes) -> State:
    """A state message, checked.

    Raises:
        InvalidInputError: Not text, longer than MAX_INPUT_CHARS, not JSON, or a field missing
            or wrong (one line naming it).
    """
    if not isinstance(message, str):
        raise InvalidInputError("input message: expected text")
    if len(message) > MAX_INPUT_CHARS:
        raise InvalidInputError(f"input message: longer than {MAX_INPUT_CHARS} characters")
    try:
        data: Any = json.loads(message)
    except ValueError:
        raise InvalidInputError("input message: not JSON") from None
    if not isinstance(data, dict):
        raise InvalidInputError("input message: expected an object")
    seq = data.get("seq")
    if not isinstance(seq, int) or isinstance(seq, bool) or seq < 0:
        raise InvalidInputError("input message seq: expected a whole number >= 0")
    t: Any = data.get("t")
    if not (_number(t) and t >= 0):
        raise InvalidInputError("input message t: expected milliseconds >= 0")
    keys = data.get("keys")
    if not (isinstance(keys, list) and len(keys) == 3 and all(_number(k) for k in keys)
            and all(abs(k) <= 1.0 for k in keys)):
        raise InvalidInputError("input message keys: expected three numbers in [-1, 1]")
    command, buttons = np.asarray(keys, dtype=float), frozenset[Button]()
    sticks = None
    pad = data.get("pad")
    if pad is not None:
        if not (isinstance(pad, dict) and isinstance(pad.get("axes"), list)
                and isinstance(pad.get("buttons"), list)
                and len(pad["axes"]) <= MAX_PAD_AXES and len(pad["buttons"]) <= MAX_PAD_BUTTONS
                and all(_number(a) for a in pad["axes"])):
            raise InvalidInputError(f"input message pad: expected axes (at most {MAX_PAD_AXES} "
                                    f"numbers) and buttons (at most {MAX_PAD_BUTTONS})")
        sticks, buttons = standard_gamepad(pad["axes"], pad["buttons"])
        command = command + sticks
    return State(seq, t / 1000.0, np.clip(command, -1.0, 1.0), buttons, sticks)


def _number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)
