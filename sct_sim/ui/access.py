"""Who may open the teleop page (docs/design.md §8); :class:`~sct_sim.ui.gateway.Gateway`
applies these checks to every request.

- **Token.** A session with a token (always, bound beyond loopback, unless ``--no-token``)
  answers 401 to a page or asset request without it and refuses the websocket upgrade (403).
  The first visit with ``?token=…`` gets the token in an HttpOnly, SameSite=Lax cookie named
  after the port (two sessions on one machine keep their own) and a redirect to the same
  address without it (:func:`token_redirect`), so the token leaves the address bar and the
  browser's history. The token goes no further: it is taken out of what viser is sent
  (:func:`without_token`), and nothing logs a request's address.
- **Host and Origin.** Bound to loopback, a request naming another host is refused (403): a
  page of another site whose name was rebound to 127.0.0.1 reaches the port, but its requests
  still name that site. A websocket from a page of another origin is refused at any address.
"""

from __future__ import annotations

import hmac
import http
import ipaddress
import secrets
import socket
import string
import urllib.parse

from websockets.datastructures import Headers
from websockets.http11 import Request, Response

from sct_sim.errors import InvalidInputError

#: The query parameter of the start URL that carries the token.
TOKEN_PARAM = "token"
#: Characters a token may have (URL-safe without escaping, and safe in a cookie) and its length.
TOKEN_CHARS = frozenset(string.ascii_letters + string.digits + "-._~")
MAX_TOKEN_LENGTH = 256
#: Shortest token a user may choose: 16 of the 66 characters hold ~96 bits (at a million guesses
#: a second, 2e15 years to try half of them), where at the gateway's 10 requests a second per
#: address (sct_sim.ui.limits) one or two characters are guessed in minutes and three in hours.
#: new_token() makes 32.
MIN_TOKEN_LENGTH = 16


def is_loopback(host: str) -> bool:
    """True if ``host`` (a name or an address, IPv6 with or without brackets) is this machine's
    loopback: ``localhost``, 127.0.0.0/8 or ::1."""
    name = host.strip().strip("[]").lower()
    if name == "localhost":
        return True
    try:
        return ipaddress.ip_address(name).is_loopback
    except ValueError:
        return False


def reachable_host(host: str) -> str:
    """The host to put in the address to open: ``host`` itself, unless it is a wildcard
    (``0.0.0.0``, ``::``), which no browser can open from another machine; then this machine's
    outward address (the source address of a route to a public address; no packet is sent),
    or its name when it has no route."""
    name = host.strip().strip("[]")
    try:
        wildcard = ipaddress.ip_address(name).is_unspecified
    except ValueError:
        wildcard = name == ""
    if not wildcard:
        return host
    family, probe = ((socket.AF_INET6, "2001:db8::1") if ":" in name
                     else (socket.AF_INET, "192.0.2.1"))  # documentation ranges: never routed
    try:
        with socket.socket(family, socket.SOCK_DGRAM) as udp:
            udp.connect((probe, 9))
            return str(udp.getsockname()[0])
    except OSError:
        return socket.gethostname()


def check_token(text: str) -> str:
    """A token given by the user, checked: 16 to 256 characters of ``A-Z a-z 0-9 - . _ ~``.

    Raises:
        InvalidInputError: The token is not text, is shorter than :data:`MIN_TOKEN_LENGTH`
            (guessable), too long or has another character (it would need escaping in the URL
            and could not go into a cookie as it is).
    """
    if not isinstance(text, str):  # (the command line gives text; the Python API may not)
        raise InvalidInputError(f"a token is text, got {type(text).__name__}")
    if not MIN_TOKEN_LENGTH <= len(text) <= MAX_TOKEN_LENGTH:
        raise InvalidInputError(
            f"a token has {MIN_TOKEN_LENGTH} to {MAX_TOKEN_LENGTH} characters, got {len(text)}")
    bad = sorted(set(text) - TOKEN_CHARS)
    if bad:
        raise InvalidInputError(
            f"a token may have letters, digits and - . _ ~ only, got {''.join(bad)!r}")
    return text


def new_token() -> str:
    """A random token: 32 URL-safe characters (192 bits) from :mod:`secrets`."""
    return secrets.token_urlsafe(24)


def tokens_match(token: str | None, given: str | None) -> bool:
    """True if the session has a token and ``given`` is it (compared in constant time)."""
    return (token is not None and given is not None
            and hmac.compare_digest(given.encode(), token.encode()))


def cookie(request: Request, name: str) -> str | None:
    """The value of the request's cookie ``name``, or None if it has none."""
    for header in request.headers.get_all("Cookie"):
        for item in header.split(";"):
            key, _, value = item.strip().partition("=")
            if key == name:
                return value
    return None


def names_loopback(host: str | None) -> bool:
    """True if a request's ``Host`` header names this machine's loopback (a request to a
    session bound to loopback that names another host comes from a rebound name)."""
    if host is None:
        return False
    name = urllib.parse.urlsplit(f"//{host}").hostname
    return name is not None and is_loopback(name)


def same_origin(headers: Headers) -> bool:
    """True if a websocket comes from a page of the address it asks (or from no page)."""
    origin = headers.get("Origin")
    if origin is None:  # not a browser: a program that could as well send any Origin
        return True
    host = headers.get("Host")
    if host is None:
        return False
    page = urllib.parse.urlsplit(origin)
    asked = urllib.parse.urlsplit(f"//{host}")
    default = {"http": 80, "https": 443}.get(page.scheme)
    try:
        return (default is not None and page.hostname == asked.hostname
                and (page.port or default) == (asked.port or default))
    except ValueError:  # a port that is not a number
        return False


def without_token(path: str) -> str:
    """``path`` with the token's query parameter taken out (the rest kept as it was)."""
    parts = urllib.parse.urlsplit(path)
    kept = [item for item in parts.query.split("&")
            if item and urllib.parse.unquote_plus(item.partition("=")[0]) != TOKEN_PARAM]
    return (parts.path or "/") + ("?" + "&".join(kept) if kept else "")


def token_redirect(path: str, cookie_name: str | None, token: str | None) -> Response:
    """The answer to a first visit, ``path`` with ``?token=…``: a redirect to ``path`` without
    it (out of the address bar and the browser's history), setting the cookie ``cookie_name``
    to ``token`` when the token given was right (None: the visit was let in by its cookie)."""
    headers = Headers([("Location", without_token(path)),
                       ("Cache-Control", "no-store"), ("Content-Length", "0")])
    if cookie_name is not None:
        headers["Set-Cookie"] = f"{cookie_name}={token}; Path=/; HttpOnly; SameSite=Lax"
    return Response(http.HTTPStatus.SEE_OTHER.value, "See Other", headers, b"")
