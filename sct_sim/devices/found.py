"""Which input devices are attached (``sct-sim devices``), and opening one by kind (with the
person's profile, for ``sct-sim teleop --device``)."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

from sct_sim.devices.device import Device
from sct_sim.devices.profile import Profile, resolve_profile
from sct_sim.devices.session_input import DeviceInput
from sct_sim.errors import InvalidInputError, MissingExtraError

#: The kinds of device on the machine running the session (``--device``).
LOCAL_KINDS = ("spacemouse", "gamepad")


@dataclass(frozen=True)
class FoundDevice:
    """One attached device: its kind (:data:`LOCAL_KINDS`), its name, where it is."""

    kind: str
    name: str
    path: str


@dataclass
class Search:
    """What :func:`find_devices` found, and which kinds it could look for.

    Attributes:
        found: The devices attached.
        looked: The kinds looked for ("SpaceMice (hidapi)").
        missing: One line per kind not looked for (its part of the ``devices`` extra missing).
    """

    found: list[FoundDevice] = field(default_factory=list)
    looked: list[str] = field(default_factory=list)
    missing: list[str] = field(default_factory=list)


def find_devices() -> Search:
    """The SpaceMice (through hidapi) and gamepads (through evdev) attached."""
    from sct_sim.devices.gamepad import find_gamepads
    from sct_sim.devices.spacemouse import find_spacemice, spacemouse_name

    search = Search()
    try:
        for info in find_spacemice():
            path = info["path"]
            shown = path.decode(errors="replace") if isinstance(path, bytes) else str(path)
            search.found.append(FoundDevice("spacemouse", spacemouse_name(info), shown))
        search.looked.append("SpaceMice (hidapi)")
    except MissingExtraError as exc:
        search.missing.append(f"SpaceMice not looked for: {exc}")
    try:
        for device in find_gamepads():
            search.found.append(FoundDevice("gamepad", str(device.name), str(device.path)))
            device.close()
        search.looked.append("gamepads (evdev)")
    except MissingExtraError as exc:
        search.missing.append(f"gamepads not looked for: {exc}")
    return search


def open_device(kind: str, path: str | None = None,
                clock: Callable[[], float] = time.monotonic) -> Device:
    """Open a device of ``kind`` (the first found, or the one at ``path``).

    Raises:
        InvalidInputError: An unknown kind.
        MissingExtraError: Its part of the ``devices`` extra is not installed.
        DeviceError: None is attached, or it cannot be opened.
    """
    if kind == "spacemouse":
        from sct_sim.devices.spacemouse import SpaceMouse

        return SpaceMouse.open(path, clock)
    if kind == "gamepad":
        from sct_sim.devices.gamepad import Gamepad

        return Gamepad.open(path, clock)
    raise InvalidInputError(f"unknown device kind {kind!r}; kinds: {', '.join(LOCAL_KINDS)}")


#: What ``sct-sim teleop --device`` takes: the page itself, or a device of :data:`LOCAL_KINDS`.
INPUT_KINDS = ("browser", *LOCAL_KINDS)


def open_input(kind: str, profile: str | None = None,
               clock: Callable[[], float] = time.monotonic,
               ) -> tuple[DeviceInput | None, Profile | None]:
    """The session's input for ``sct-sim teleop --device KIND --profile PROFILE``.

    Returns:
        ``(device, profile)``: for ``browser`` no device (the page's knob, buttons and keys
        steer) and the profile asked for, which the session applies to the page's command (None:
        none asked for, the page's command as it is); else the device through the profile (a
        preset's name or a file; None: ``default``) and that profile.

    Raises:
        InvalidInputError: An unknown kind.
        FileFormatError: A profile that is neither a preset nor a valid file.
        MissingExtraError, DeviceError: As :func:`open_device`. The profile is read first, so
            a bad one is reported without touching a device.
    """
    if kind not in INPUT_KINDS:
        raise InvalidInputError(f"unknown --device {kind!r}; one of {', '.join(INPUT_KINDS)}")
    chosen = resolve_profile("default" if profile is None else profile)
    if kind == "browser":
        return None, None if profile is None else chosen
    return DeviceInput(open_device(kind, clock=clock), chosen, clock), chosen
