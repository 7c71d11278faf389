"""The page's input script (docs/design.md §8): viser has no way to add a script to its page,
and its hotkeys send no key-up. So the gateway inserts one ``<script src="/sct_sim/input.js">``
into viser's index page (:func:`with_input_script`) and serves that file (:data:`INPUT_SCRIPT`,
:func:`script_response`) itself; the script sends held keys and the gamepad over a websocket of
its own at :data:`INPUT_PATH`.
"""

from __future__ import annotations

import gzip
import http
import logging
from pathlib import Path

from websockets.datastructures import Headers
from websockets.http11 import Response

#: The page's input script: where the page asks for it, the file, and the tag that asks.
INPUT_SCRIPT_PATH = "/sct_sim/input.js"
INPUT_SCRIPT = Path(__file__).with_name("input.js")
INPUT_SCRIPT_TAG = f'<script src="{INPUT_SCRIPT_PATH}" defer></script>'.encode()
#: The input script's websocket.
INPUT_PATH = "/sct_sim/input"
#: The paths of viser's index page.
INDEX_PATHS = ("", "/", "/index.html")

log = logging.getLogger("sct_sim.ui.gateway")


def script_response() -> Response:
    """The input script's file, as the gateway serves it."""
    body = INPUT_SCRIPT.read_bytes()
    return Response(http.HTTPStatus.OK.value, "OK", Headers([
        ("Content-Type", "application/javascript; charset=utf-8"),
        ("Content-Length", str(len(body))), ("Cache-Control", "no-cache")]), body)


def with_input_script(response: Response) -> Response:
    """viser's index page with the input script's tag before ``</head>`` (a gzipped one is
    unpacked first); any other response as it is."""
    if response.status_code != 200 or not response.headers.get(
            "Content-Type", "").startswith("text/html"):
        return response
    body = response.body
    if response.headers.get("Content-Encoding", "identity") == "gzip":
        body = gzip.decompress(body)
    at = body.rfind(b"</head>")
    if at < 0:
        log.warning("viser's index page has no </head>: the input script is left out")
        return response
    body = body[:at] + INPUT_SCRIPT_TAG + body[at:]
    headers = Headers([(k, v) for k, v in response.headers.raw_items()
                       if k.lower() not in {"content-length", "content-encoding"}])
    headers["Content-Length"] = str(len(body))
    return Response(response.status_code, response.reason_phrase, headers, body)
