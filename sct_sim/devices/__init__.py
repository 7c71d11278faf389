"""Input devices (docs/design.md §11): what a person steers with, and their input profile.

A :class:`Device` gives a :class:`Reading` (a command in [−1, 1]³, the buttons held, when);
:class:`DeviceInput` turns one into each control tick's command and button presses, with the
staleness and dead-man rules and the person's :class:`Profile`. Backends:
:class:`~sct_sim.devices.spacemouse.SpaceMouse` (hidapi) and
:class:`~sct_sim.devices.gamepad.Gamepad` (evdev), whose modules come with the optional
``devices`` extra and are imported only when one is opened (:func:`open_device`) or listed
(:func:`find_devices`); :class:`ReplayDevice` (a recorded stream) and :class:`RemoteDevice` (a
state that arrives in messages, e.g. from the page).
"""

from sct_sim.devices.device import (
    STALE_AFTER_S,
    Button,
    Device,
    Reading,
    RemoteDevice,
    is_stale,
)
from sct_sim.devices.found import (
    INPUT_KINDS,
    LOCAL_KINDS,
    FoundDevice,
    Search,
    find_devices,
    open_device,
    open_input,
)
from sct_sim.devices.profile import (
    PRESETS,
    Profile,
    apply_profile,
    get_profile,
    load_profile,
    resolve_profile,
    save_profile,
)
from sct_sim.devices.replay import ReplayDevice
from sct_sim.devices.session_input import DeviceInput, Tick

__all__ = [
    "INPUT_KINDS",
    "LOCAL_KINDS",
    "PRESETS",
    "STALE_AFTER_S",
    "Button",
    "Device",
    "DeviceInput",
    "FoundDevice",
    "Profile",
    "Reading",
    "RemoteDevice",
    "ReplayDevice",
    "Search",
    "Tick",
    "apply_profile",
    "find_devices",
    "get_profile",
    "is_stale",
    "load_profile",
    "open_device",
    "open_input",
    "resolve_profile",
    "save_profile",
]
