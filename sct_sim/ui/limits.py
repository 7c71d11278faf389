"""How much the teleop page's browsers may ask of the session (docs/design.md §8); token
buckets that :class:`~sct_sim.ui.gateway.Gateway` charges.

- **Browsers.** At most ``max_browsers`` websockets at once; the next browser's page is a 503
  saying why (its websocket, if it gets that far, a 503 too).
- **Requests.** Past the Host and Origin checks, one address (an IPv6 one's /64 network, which
  one host usually holds whole: :func:`requester`) may make :data:`REQUEST_RATE_HZ` requests
  (page files, websocket handshakes, token guesses) a second in bursts of :data:`REQUEST_BURST`;
  the rest get a 429 with a ``Retry-After``. A page load is about five requests (viser's client
  is one HTML file), so only a script opening connections in a loop, or guessing tokens, meets
  the limit; a foreign site's page is refused before it is counted.
- **Messages.** A browser may send :data:`MESSAGE_RATE_HZ` messages a second in bursts of up to
  :data:`MESSAGE_BURST`: the rest are dropped and counted, and one that sends at more than twice
  that rate for a second is disconnected (1008, policy violation). A message larger than
  :data:`MAX_MESSAGE_BYTES` closes its connection (1009, too big, by websockets). A real
  browser stays well under the limits.
"""

from __future__ import annotations

import ipaddress
import time
from collections.abc import Callable

#: Browsers connected at once, by default, and the most ``--max-browsers`` may allow.
MAX_BROWSERS = 8
MAX_BROWSERS_LIMIT = 64
#: A recording takes samples for at most this long by default, and ``--max-record-s`` may
#: allow at most the second, s (a recording holds ~0.2 MB per second; the limit is applied by
#: :meth:`~sct_sim.ui.recording.RecordingControls._record_tick`).
MAX_RECORD_S = 600.0
MAX_RECORD_LIMIT_S = 3600.0
#: Messages a browser may send per second, sustained, and in one burst. viser's client
#: throttles itself: a camera message per 20 ms, a widget's or a gizmo's (the knob's) per 50 ms,
#: and a held button repeats on the server; a browser sends at most ~100 a second.
MESSAGE_RATE_HZ = 200.0
MESSAGE_BURST = 400
#: Requests one remote address may make per second, sustained, and in one burst; how many
#: addresses' allowances are kept (idle ones, whose allowance is full again, are forgotten
#: first) and what a throttled request is told to wait, s.
REQUEST_RATE_HZ = 10.0
REQUEST_BURST = 60
MAX_TRACKED_ADDRESSES = 4096
RETRY_AFTER_S = 5
#: Largest message a browser may send. The page asks a browser for nothing bigger than a few
#: kilobytes (the first-frame render is 8 × 8 pixels).
MAX_MESSAGE_BYTES = 1 << 20


class MessageBudget:
    """A browser's message allowance: a token bucket of ``burst`` messages refilled at
    ``rate_hz``, and a count of what it dropped in the last second.

    Args:
        rate_hz: Messages per second, sustained.
        burst: Messages in one burst (the bucket's size).
        clock: Monotonic time source (tests pass their own).
    """

    def __init__(self, rate_hz: float, burst: int,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.rate_hz, self.burst, self.clock = float(rate_hz), int(burst), clock
        self._level = float(burst)
        self._at = self._window = clock()
        self._dropped_in_window = 0

    def admit(self) -> str:
        """What to do with the next message: ``"pass"``, ``"drop"`` (over the allowance) or
        ``"close"`` (more than ``rate_hz`` messages dropped within one second: the sender
        runs at more than twice the allowed rate)."""
        now = self.clock()
        self._level = min(self.burst, self._level + (now - self._at) * self.rate_hz)
        self._at = now
        if self._level >= 1.0 - 1e-9:  # (a refill of exactly one message, give or take)
            self._level -= 1.0
            return "pass"
        if now - self._window > 1.0:
            self._window, self._dropped_in_window = now, 0
        self._dropped_in_window += 1
        return "close" if self._dropped_in_window > self.rate_hz else "drop"

    def idle(self) -> bool:
        """True once the allowance has refilled: forgetting this sender changes nothing."""
        return self._level + (self.clock() - self._at) * self.rate_hz >= self.burst


def requester(address: str) -> str:
    """Who a request from ``address`` is charged to: an IPv4 address itself (also when mapped
    into IPv6), an IPv6 address's /64 network (a host is usually given a whole /64 and may pick
    any address in it), anything else as it is."""
    try:
        ip = ipaddress.ip_address(address.split("%", 1)[0])  # (a zone index: fe80::1%eth0)
    except ValueError:
        return address
    if isinstance(ip, ipaddress.IPv6Address):
        if ip.ipv4_mapped is not None:
            return str(ip.ipv4_mapped)
        return str(ipaddress.IPv6Network((ip, 64), strict=False))
    return str(ip)


class RequestBudgets:
    """Each requester's (:func:`requester`) request allowance (a :class:`MessageBudget` of
    ``burst`` requests refilled at ``rate_hz``), for at most :data:`MAX_TRACKED_ADDRESSES`
    addresses: idle ones, whose allowance is full again, are forgotten first."""

    def __init__(self, rate_hz: float, burst: int) -> None:
        self.rate_hz, self.burst = rate_hz, burst
        self._budgets: dict[str, MessageBudget] = {}  # by requester

    def admit(self, address: str) -> bool:
        """Charge one request from ``address`` to its requester; False if it is over its
        allowance."""
        address = requester(address)
        budget = self._budgets.get(address)
        if budget is None:
            if len(self._budgets) >= MAX_TRACKED_ADDRESSES:
                self._budgets = {a: b for a, b in self._budgets.items() if not b.idle()}
                if len(self._budgets) >= MAX_TRACKED_ADDRESSES:  # all busy: the oldest goes
                    del self._budgets[next(iter(self._budgets))]
            budget = self._budgets[address] = MessageBudget(self.rate_hz, self.burst)
        return budget.admit() == "pass"
