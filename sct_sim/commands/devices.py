"""``sct-sim devices``: the input devices attached to this machine (SpaceMice through hidapi,
gamepads through evdev), saying plainly when there are none or the ``devices`` extra is missing.
"""

from __future__ import annotations

import argparse


def add_arguments(parser: argparse.ArgumentParser) -> None:
    del parser  # no options: it only looks


def run(args: argparse.Namespace) -> int:
    from sct_sim.devices import find_devices  # here: ``--help`` costs no numpy

    search = find_devices()
    for device in search.found:
        print(f"{device.kind:<11} {device.name}  ({device.path})")
    for line in search.missing:
        print(line)
    if search.looked and not search.found:
        print(f"no input devices found (looked for {' and '.join(search.looked)}; a gamepad "
              "this user cannot read is not listed: docs/design.md §11)")
    return 0
