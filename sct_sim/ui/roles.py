"""Who steers the teleop session: the connected browsers, the pilot and the ``pilot_only``
guard of every input handler (docs/design.md §8).

Clients are identified by viser's integer client ids. The first to connect is the pilot; the
others watch until the pilot hands over or leaves. Only one client steers (README, *Safety*).
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from contextlib import AbstractContextManager
from typing import Any, Concatenate, Literal, ParamSpec, Protocol, TypeVar


class Roles:
    """The connected browsers in order of arrival, their names and the pilot.

    Not thread-safe by itself: the session calls it under its lock.

    Attributes:
        clients: Connected client ids, in connection order.
        pilot: The client that steers, or None when nobody is connected.
        names: Client id -> ``browser k``, k in order of arrival (never reused).
        refused_inputs: Inputs from browsers that do not steer, ignored (see :meth:`is_pilot`).
    """

    def __init__(self) -> None:
        self.clients: list[int] = []
        self.pilot: int | None = None
        self.names: dict[int, str] = {}
        self.refused_inputs = 0
        self._arrivals = 0

    def connect(self, client: int) -> None:
        """A browser connected; the first one becomes the pilot."""
        if client not in self.clients:
            self.clients.append(client)
        if client not in self.names:
            self._arrivals += 1
            self.names[client] = f"browser {self._arrivals}"
        if self.pilot is None:
            self.pilot = client

    def disconnect(self, client: int) -> bool:
        """A browser left; True if it was the pilot (the first one left then steers)."""
        if client in self.clients:
            self.clients.remove(client)
        self.names.pop(client, None)
        if client != self.pilot:
            return False
        self.pilot = self.clients[0] if self.clients else None
        return True

    def name(self, client: int | None) -> str:
        """The human name of a client: ``browser k`` for the k-th browser to connect."""
        return self.names.get(client, "nobody") if client is not None else "nobody"

    def is_pilot(self, client: int | None) -> bool:
        """True if ``client`` steers; a False for a browser counts in :attr:`refused_inputs`."""
        if client is not None and client == self.pilot:
            return True
        if client is not None:
            self.refused_inputs += 1
        return False

    def hand_over(self, client: int) -> int | None:
        """The pilot ``client`` gives control to the next connected client (wrapping round);
        returns the new pilot, or None if nobody else is connected."""
        others = [c for c in self.clients if c != client]
        if not others:
            return None
        i = self.clients.index(client)
        later = [c for c in self.clients[i + 1 :] if c != client]
        self.pilot = (later or others)[0]
        return self.pilot


class Steered(Protocol):
    """What :func:`pilot_only` needs of a session."""

    @property
    def lock(self) -> AbstractContextManager[Any]: ...

    def is_pilot(self, client: int | None) -> bool: ...


S = TypeVar("S", bound=Steered)
P = ParamSpec("P")
R = TypeVar("R")


def pilot_only(
    method: Callable[Concatenate[S, int, P], R],
) -> Callable[Concatenate[S, int, P], R | Literal[False]]:
    """Run a handler ``method(self, client, ...)`` under the session's lock, only for the pilot.

    Any other client's call returns False at once and changes nothing (it is counted as a
    refused input). The whole handler runs under the lock, so the pilot cannot change during
    it; a handler that must touch the disk does so in an unguarded wrapper around guarded parts.
    """

    @functools.wraps(method)
    def guarded(self: S, client: int, /, *args: P.args, **kwargs: P.kwargs) -> R | Literal[False]:
        with self.lock:
            if not self.is_pilot(client):
                return False
            return method(self, client, *args, **kwargs)

    return guarded
