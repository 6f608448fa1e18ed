"""What a page that connects gets first: the cell and the panels, then the rest of the scene.

viser replays the server's whole scene and GUI to every page that connects, and the page handles
every message that has arrived before it draws a frame. Under software rendering, building the
robot's meshes and the paths keeps that page from drawing the cell for a second or more.
:func:`picture_first` splits the replay of each new connection in two:

1. **the picture:** every message that is not about a scene node (the panels, the lights, the
   camera, the theme), the scene's root, the grid and the cell's meshes; followed by a read of the
   page's local storage. The page answers a read as it handles it, in the order of its messages,
   before the frame that follows; a second read, sent on that answer, is answered in the frame
   that draws the picture;
2. **the rest of the scene**, in its own order, once the page has answered both reads (or after
   ``patience`` seconds): the robot, the paths and frames, the cell's edges and click bindings,
   and viser's end-of-replay marker.

Messages keep their order within each part, and everything after the replay is sent as before.
A message in the picture never depends on one in the rest: scene nodes in the picture are
whole subtrees, and the rest holds no configuration.
"""

from __future__ import annotations

import asyncio
import inspect
import logging
import uuid
from collections.abc import AsyncGenerator, Callable, Sequence
from typing import Any

from viser import _messages

log = logging.getLogger("cadpath.studio")

PICTURE_NODES = ("/grid", "/WorldAxes", "/cell")
"""Scene nodes drawn in the picture, with their children."""


def in_picture(message: Any) -> bool:
    """Whether ``message`` belongs to the first part of a replay (see the module's docstring)."""
    name = getattr(message, "name", None)
    if name is None or name == "":  # not about a scene node, or about the scene's root
        return True
    if type(message).__name__ == "SetSceneNodeClickBindingsMessage" or name.endswith("_edges"):
        return False  # what picking needs comes with the rest
    return any(name == root or name.startswith(root + "/") for root in PICTURE_NODES)


def split_replay(messages: Sequence[Any]) -> tuple[list[Any], list[Any]]:
    """The picture and the rest of a replay, each in the replay's order."""
    picture = [m for m in messages if in_picture(m)]
    rest = [m for m in messages if not in_picture(m)]
    return picture, rest


class PictureFirst:
    """The hook on one viser server's replay (see :func:`picture_first`).

    ``connections`` counts the replays split so far, ``answered`` those whose page answered both
    reads before ``patience`` ran out, and ``sent`` those whose rest has gone out whole."""

    def __init__(self, websock_server: Any, patience: float, window: int) -> None:
        self.patience = patience
        self.window = window
        self.connections = 0
        self.answered = 0
        self.sent = 0
        self._waiting: dict[str, asyncio.Event] = {}
        self._websock = websock_server
        self._buffer = websock_server._broadcast_buffer
        self._plain: Callable[..., AsyncGenerator[Sequence[Any], None]] = self._buffer.window_generator
        websock_server.register_handler(_messages.LocalStorageGetItemResponseMessage, self._answer)
        self._buffer.window_generator = self._window_generator

    def remove(self) -> None:
        """Send later replays as viser does (a replay already split goes on as it was)."""
        self._buffer.window_generator = self._plain
        self._websock.unregister_handler(_messages.LocalStorageGetItemResponseMessage, self._answer)

    def _answer(self, client_id: Any, message: Any) -> None:
        del client_id
        event = self._waiting.get(message.request_uuid)
        if event is not None:
            event.set()

    def _window_generator(
        self, client_id: Any, backlog_done_message: Any = None
    ) -> AsyncGenerator[Sequence[Any], None]:
        plain = self._plain(client_id, backlog_done_message=backlog_done_message)
        if backlog_done_message is None:  # not a connection's replay: leave it alone
            return plain
        return self._split(plain, backlog_done_message)

    async def _split(
        self, plain: AsyncGenerator[Sequence[Any], None], marker: Any
    ) -> AsyncGenerator[Sequence[Any], None]:
        try:
            backlog: list[Any] = []
            async for window in plain:  # the replay comes at once, its marker last
                backlog.extend(window)
                if any(m is marker for m in window):
                    break
            picture, rest = split_replay([m for m in backlog if m is not marker])
            rest.append(marker)  # the replay is whole only at its end
            self.connections += 1
            # The page answers a read as it handles it, before the frame that follows: the second
            # read is answered in the frame that draws the picture, so the rest comes after it.
            answers = 0
            for first in (True, False):
                request = str(uuid.uuid4())
                answered = self._waiting[request] = asyncio.Event()
                try:
                    read = _messages.LocalStorageGetItemRequestMessage(key="cadpath", request_uuid=request)
                    yield [*picture, read] if first else [read]
                    await asyncio.wait_for(answered.wait(), self.patience)
                    answers += 1
                except TimeoutError:
                    break
                finally:
                    self._waiting.pop(request, None)
            if answers == 2:
                self.answered += 1
            for start in range(0, len(rest), self.window):
                yield rest[start : start + self.window]
            self.sent += 1  # resumed once the producer has sent the last window
            async for window in plain:
                yield window
        finally:
            await plain.aclose()


def picture_first(server: Any, patience: float = 2.0) -> PictureFirst | None:
    """Make every page that connects to ``server`` get the cell and the panels before the rest of
    the scene (see the module's docstring). ``patience`` bounds the wait for the page's answer, in
    seconds. Returns the hook, or None (and logs why) where this viser's replay is not the one the
    hook was written for: the replay is then left as viser sends it."""
    websock = getattr(server, "_websock_server", None)
    buffer = getattr(websock, "_broadcast_buffer", None)
    plain = getattr(buffer, "window_generator", None)
    window = getattr(buffer, "max_window_size", None)
    params = list(inspect.signature(plain).parameters) if callable(plain) else []
    if params != ["client_id", "backlog_done_message"] or not isinstance(window, int):
        log.warning(
            "this viser's replay is not the one expected; "
            "the cell and the panels are not sent ahead of the rest of the scene"
        )
        return None
    return PictureFirst(websock, patience, window)
