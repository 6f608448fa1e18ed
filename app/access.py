"""Who may talk to the studio: Origin and Host checks, an access token, and an upload size limit.

viser serves the page and its websocket from one ``websockets`` server. Its ``process_request``
hook sees every HTTP request and websocket handshake before anything else; :func:`serve_guarded`
wraps it so that only the served origin (127.0.0.1, localhost or [::1] on the bound port, plus
origins the user lists) may connect, a request for another Host name (DNS rebinding) is refused,
and, when the studio listens beyond this machine, every request carries the token printed at start
(in the URL once, then as a cookie).
"""

from __future__ import annotations

import http
import secrets
import threading
import urllib.parse
from collections.abc import Callable, Iterable
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

import websockets.asyncio.server as ws_server
from websockets.datastructures import Headers
from websockets.http11 import Response

#: The addresses of this machine only, as a server binds them ...
LOOPBACK_HOSTS = ("127.0.0.1", "localhost", "::1")
#: ... and as a browser names them in a Host header (IPv6 in brackets).
LOOPBACK_NAMES = tuple(f"[{h}]" if ":" in h else h for h in LOOPBACK_HOSTS)


def is_loopback(host: str) -> bool:
    """Whether binding ``host`` keeps the studio on this machine."""
    return host.strip().lower() in LOOPBACK_HOSTS


COOKIE = "cadpath_token"


@dataclass
class AccessPolicy:
    """What the studio accepts; ``port`` is filled in from the bound socket."""

    allowed_origins: tuple[str, ...] = ()
    """Extra origins, e.g. ``http://my-host:8080``."""
    token: str | None = None
    """Required on every request when set (non-loopback hosts)."""
    host_names: tuple[str, ...] = LOOPBACK_NAMES
    refused: list[str] = field(default_factory=list)
    """Why requests were refused (most recent last, at most 100)."""

    def check(self, headers: Any, path: str, port: int) -> tuple[str | None, bool]:
        """``(reason to refuse or None, token given in the URL)`` for one request."""
        host = headers.get("Host", "")
        name, _, host_port = host.rpartition(":") if not host.endswith("]") else (host, "", "")
        wildcard = self.token is not None and ("0.0.0.0" in self.host_names or "[::]" in self.host_names)
        # bound to every address, the studio is reached by whatever name the other machine uses
        # for this one; the token, which a rebinding page cannot know, then guards it
        if (not wildcard and name.lower() not in self.host_names) or host_port != str(port):
            return f"Host {host!r} is not this studio", False
        origin = headers.get("Origin")
        served = {f"http://{n}:{port}" for n in self.host_names} | ({f"http://{host}"} if wildcard else set())
        if origin is not None and origin not in served and origin not in self.allowed_origins:
            return f"Origin {origin!r} may not use this studio", False
        if self.token is None:
            return None, False
        query = urllib.parse.parse_qs(urllib.parse.urlsplit(path).query)
        if secrets.compare_digest(query.get("token", [""])[0], self.token):
            return None, True
        cookies = {}
        for part in headers.get("Cookie", "").split(";"):
            key, _, value = part.strip().partition("=")
            cookies[key] = value
        if secrets.compare_digest(cookies.get(COOKIE, ""), self.token):
            return None, False
        return "the access token is missing or wrong; open the URL printed at start", False


_lock = threading.Lock()
_pending: AccessPolicy | None = None
_original_serve = ws_server.serve


def _guarded_serve(handler: Any, *args: Any, process_request: Callable[..., Any] | None = None, **kwargs: Any) -> Any:
    policy = _pending
    if policy is None:
        return _original_serve(handler, *args, process_request=process_request, **kwargs)

    def guarded(connection: Any, request: Any) -> Any:
        port = connection.local_address[1]
        reason, from_url = policy.check(request.headers, request.path, port)
        if reason is not None:
            policy.refused = [*policy.refused[-99:], reason]
            body = f"refused: {reason}\n".encode()
            return Response(
                http.HTTPStatus.FORBIDDEN,
                "Forbidden",
                Headers({"Content-Type": "text/plain; charset=utf-8", "Content-Length": str(len(body))}),
                body,
            )
        response = process_request(connection, request) if process_request is not None else None
        if from_url and response is not None and policy.token is not None:
            response.headers["Set-Cookie"] = f"{COOKIE}={policy.token}; HttpOnly; SameSite=Strict; Path=/"
        return response

    return _original_serve(handler, *args, process_request=guarded, **kwargs)


@contextmanager
def serve_guarded(policy: AccessPolicy) -> Any:
    """Within this block, a viser server that starts serves under ``policy``."""
    global _pending
    with _lock:
        ws_server.serve = _guarded_serve  # type: ignore[misc,assignment]
        _pending = policy
        try:
            yield policy
        finally:
            _pending = None
            ws_server.serve = _original_serve  # type: ignore[misc]


def policy_for(host: str, allow_origins: Iterable[str] = ()) -> AccessPolicy:
    """The policy for a bind address: loopback needs no token; any other address does."""
    loopback = is_loopback(host)
    bound = f"[{host}]" if ":" in host else host.lower()
    names = LOOPBACK_NAMES if loopback else (*LOOPBACK_NAMES, bound)
    return AccessPolicy(tuple(allow_origins), None if loopback else secrets.token_urlsafe(24), names)


def limit_uploads(server: Any, max_bytes: int, on_refused: Callable[[Any, str], None]) -> None:
    """Refuse an upload as soon as its declared size passes ``max_bytes``: its parts are then dropped.

    ``on_refused(client_id, message)`` tells the user.
    """
    from viser import _messages

    gui = server.gui
    handlers = gui._websock_interface._incoming_handlers[_messages.FileTransferStartUpload]
    original = gui._handle_file_transfer_start

    def start(client_id: Any, message: Any) -> None:
        if message.size_bytes > max_bytes:
            on_refused(
                client_id,
                f"{message.filename}: {message.size_bytes / 1e6:.1f} MB is over the upload limit of "
                f"{max_bytes / 1e6:.0f} MB; nothing was received",
            )
            return
        original(client_id, message)

    handlers[handlers.index(original)] = start

    # while it streams, an upload may not send more than it announced (nor than the limit): its
    # parts are dropped, and its buffer freed, at the first part past that
    part_handlers = gui._websock_interface._incoming_handlers[_messages.FileTransferPart]
    original_part = gui._handle_file_transfer_part

    def part(client_id: Any, message: Any) -> None:
        states = gui._current_file_upload_states
        state = states.get(message.transfer_uuid)
        if state is not None:
            allowed = min(int(state["total_bytes"]), max_bytes)
            if state["transferred_bytes"] + len(message.content) > allowed:
                states.pop(message.transfer_uuid, None)
                on_refused(
                    client_id,
                    f"{state.get('filename', 'the upload')}: it sent more than the {allowed:,} bytes it announced; "
                    "it was dropped",
                )
                return
        original_part(client_id, message)

    part_handlers[part_handlers.index(original_part)] = part
