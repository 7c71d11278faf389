"""A 3Dconnexion SpaceMouse read through hidapi (the ``hid`` module of the ``devices`` extra).

The report layout, from the devices' HID report descriptors (Generic Desktop page, usage
"Multi-axis Controller"; logical range −350…350, 16-bit fields) as captured from a
SpaceNavigator and a SpaceMouse Wireless in https://andunhh.github.io/spacemouse/ :

=========== ================================================================================
report id   bytes after the id
=========== ================================================================================
1           X, Y, Z translation, each a signed 16-bit little-endian integer (6 bytes); newer
            devices (SpaceMouse Wireless, Compact) append Rx, Ry, Rz here (12 bytes)
2           Rx, Ry, Rz rotation, signed 16-bit little-endian (older devices)
3           buttons, one bit each, bit 0 the first (left) button, little-endian
other       battery (0x17), LEDs: nothing the command needs
=========== ================================================================================

The HID axes are the cap's: +X right, +Y toward the person, +Z pressed down (common drivers
negate Y and Z to get forward and up). The command is in the person's frame, +x forward, +y
left, +z up (:mod:`sct_sim.devices.device`): x = −Y, y = −X, z = −Z. The translation steers; the
SCT's input mapping has no rotation, so the rotation is decoded (for a later mapping) but not
used.
"""

from __future__ import annotations

import struct
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any, Protocol

import numpy as np

from sct_sim.devices.device import Button, Reading
from sct_sim.devices.extras import missing_extra
from sct_sim.errors import DeviceError

#: USB vendor ids of 3Dconnexion devices: Logitech's (devices made before 2011) and 3Dconnexion's.
LOGITECH, THREEDCONNEXION = 0x046D, 0x256F
#: Logitech's product ids that are 3Dconnexion devices (SpaceMouse Plus XT 0xC603 to
#: SpaceMouse Pro 0xC62B); Logitech's other products are mice and keyboards.
LOGITECH_3DX_PRODUCTS = range(0xC603, 0xC630)
#: HID usage page and usage of a multi-axis controller (the receivers' other interfaces and
#: 3Dconnexion's CadMouse have others).
MULTI_AXIS_USAGE = (0x01, 0x08)
#: Logical maximum of each axis in the report descriptor; full deflection.
AXIS_MAX = 350
TRANSLATION_REPORT, ROTATION_REPORT, BUTTON_REPORT = 1, 2, 3
#: Command axis <- HID axis (X 0, Y 1, Z 2), and its sign: forward <- −Y, left <- −X, up <- −Z.
_HID_AXIS, _HID_SIGN = [1, 0, 2], np.array([-1.0, -1.0, -1.0])
#: Which button bit does what. The Compact and Wireless have two buttons; the first grasps.
BUTTONS: Mapping[int, Button] = {0: Button.GRASP, 1: Button.CORRECT}
#: Most reports one poll reads (62.5 reports/s arrive; this bounds a poll if a device floods).
MAX_REPORTS_PER_READ = 256


@dataclass(frozen=True)
class SpaceMouseState:
    """The last values of the device's reports: raw HID units (±:data:`AXIS_MAX`)."""

    translation: tuple[int, int, int] = (0, 0, 0)
    rotation: tuple[int, int, int] = (0, 0, 0)
    buttons: int = 0  # bit i: button i held


def _axes(data: bytes, offset: int) -> tuple[int, int, int]:
    x, y, z = struct.unpack_from("<3h", data, offset)
    return (x, y, z)


def decode_report(state: SpaceMouseState, report: Sequence[int]) -> SpaceMouseState:
    """The state after one input report (its first byte the report id, as hidapi gives it).

    Reports too short for their id, and ids the command does not need, leave the state as it
    was: a half report must not move the arm.
    """
    data = bytes(report)
    if len(data) < 2:
        return state
    rid, size = data[0], len(data) - 1
    if rid == TRANSLATION_REPORT and size >= 12:  # translation and rotation in one report
        return replace(state, translation=_axes(data, 1), rotation=_axes(data, 7))
    if rid == TRANSLATION_REPORT and size >= 6:
        return replace(state, translation=_axes(data, 1))
    if rid == ROTATION_REPORT and size >= 6:
        return replace(state, rotation=_axes(data, 1))
    if rid == BUTTON_REPORT:
        return replace(state, buttons=int.from_bytes(data[1:], "little"))
    return state


def spacemouse_command(state: SpaceMouseState) -> np.ndarray:
    """The translation as a command (3,) in [−1, 1]³ (x forward, y left, z up)."""
    t = np.asarray(state.translation, dtype=float)[_HID_AXIS] / AXIS_MAX
    return np.clip(_HID_SIGN * t, -1.0, 1.0)


def spacemouse_buttons(bits: int, mapping: Mapping[int, Button] = BUTTONS) -> frozenset[Button]:
    """The session's buttons held in a report's bit field."""
    return frozenset(b for bit, b in mapping.items() if bits >> bit & 1)


def is_spacemouse(info: Mapping[str, Any]) -> bool:
    """Whether one entry of ``hid.enumerate()`` is a 3Dconnexion multi-axis controller. Where
    the platform reports no usage (0), the vendor and product decide alone."""
    vid, pid = info.get("vendor_id"), info.get("product_id")
    ours = vid == THREEDCONNEXION or (vid == LOGITECH and pid in LOGITECH_3DX_PRODUCTS)
    usage = (info.get("usage_page", 0), info.get("usage", 0))
    return bool(ours and (usage == (0, 0) or usage == MULTI_AXIS_USAGE))


def _hid() -> Any:
    try:
        import hid
    except ImportError as exc:
        raise missing_extra("a SpaceMouse", "hidapi", "hid", exc) from None
    return hid


def find_spacemice() -> list[dict[str, Any]]:
    """hidapi's entries of the SpaceMice attached (MissingExtraError without hidapi)."""
    hid = _hid()
    found = [d for vid in (LOGITECH, THREEDCONNEXION) for d in hid.enumerate(vid, 0)]
    return [d for d in found if is_spacemouse(d)]


def spacemouse_name(info: Mapping[str, Any]) -> str:
    """What to call a SpaceMouse (its product string, or its ids)."""
    product = (info.get("product_string") or "").strip()
    return product or f"3Dconnexion {info.get('vendor_id', 0):04x}:{info.get('product_id', 0):04x}"


class HidHandle(Protocol):
    """What :class:`SpaceMouse` needs of an opened, non-blocking ``hid.device``."""

    def read(self, max_length: int) -> list[int]: ...

    def close(self) -> None: ...


class SpaceMouse:
    """A SpaceMouse as a :class:`~sct_sim.devices.Device`: each read drains the reports that
    arrived since the last one, without waiting (:meth:`open` opens one).

    The buttons of a reading are those held at any report since the previous read, so a press
    and release between two polls still counts once.

    Args:
        handle: The opened, non-blocking device.
        name: What the page calls it.
        clock: The session's clock.
        buttons: Which button bit does what.
    """

    def __init__(self, handle: HidHandle, name: str = "SpaceMouse",
                 clock: Callable[[], float] = time.monotonic,
                 buttons: Mapping[int, Button] = BUTTONS) -> None:
        self.name = name
        self._handle = handle
        self._clock = clock
        self._buttons = buttons
        self._state = SpaceMouseState()
        self._open = True

    @classmethod
    def open(cls, path: bytes | str | None = None,
             clock: Callable[[], float] = time.monotonic) -> SpaceMouse:
        """Open the SpaceMouse at hidapi ``path`` (``hid.enumerate()``'s ``"path"``), or the
        first one found.

        Raises:
            MissingExtraError: hidapi is not installed.
            DeviceError: No SpaceMouse is attached, or it cannot be opened (permissions).
        """
        hid = _hid()
        name = "SpaceMouse"
        if path is None:
            found = find_spacemice()
            if not found:
                raise DeviceError("no SpaceMouse found (sct-sim devices lists what is attached)")
            path, name = found[0]["path"], spacemouse_name(found[0])
        raw = path.encode() if isinstance(path, str) else path
        handle = hid.device()
        try:
            handle.open_path(raw)
            handle.set_nonblocking(1)
        except (OSError, ValueError) as exc:
            raise DeviceError(f"cannot open the SpaceMouse at {raw.decode(errors='replace')} "
                              f"({exc}; can this user read it? see docs/design.md §11)"
                              ) from None
        return cls(handle, name, clock)

    def read(self) -> Reading:
        if not self._open:
            raise DeviceError(f"{self.name}: closed")
        held = self._state.buttons
        try:
            for _ in range(MAX_REPORTS_PER_READ):
                report = self._handle.read(64)
                if not report:
                    break
                self._state = decode_report(self._state, report)
                held |= self._state.buttons
        except (OSError, ValueError) as exc:
            self.close()
            raise DeviceError(f"{self.name} stopped answering ({exc or 'unplugged?'})") from None
        return Reading(spacemouse_command(self._state), spacemouse_buttons(held, self._buttons),
                       self._clock())

    def close(self) -> None:
        if self._open:
            self._open = False
            try:
                self._handle.close()
            except (OSError, ValueError):
                pass  # already gone with the device
