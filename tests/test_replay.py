"""The replay a page gets when it connects: the cell and the panels first, the rest of the scene
after the page has answered two reads, nothing lost or reordered within either part. The server's
frames are read with a decoder written from viser's wire layout (``tests/viser_wire.py``)."""

from __future__ import annotations

import logging
from typing import Any

import pytest
import viser
from cadpath.studio.replay import picture_first, split_replay
from websockets.sync.client import connect

from .browser import WAIT, wait_for
from .viser_wire import answers, messages

pytestmark = pytest.mark.slow  # servers and websockets


def backlog(studio: Any) -> list[Any]:
    """What viser would replay to a page connecting now, in its order."""
    buffer = studio.server._websock_server._broadcast_buffer
    return [buffer.message_from_id[i] for i in sorted(buffer.message_from_id)]


def name(message: Any) -> str | None:
    return message.get("name") if isinstance(message, dict) else getattr(message, "name", None)


def under(message: Any, *roots: str) -> bool:
    n = name(message)
    return isinstance(n, str) and any(n == r or n.startswith(r + "/") for r in roots)


def test_the_split_keeps_every_message_once_and_each_part_in_order(studio):
    replay = backlog(studio)
    picture, rest = split_replay(replay)
    place = {id(m): i for i, m in enumerate(replay)}
    assert sorted(place[id(m)] for m in picture + rest) == list(range(len(replay)))
    assert [place[id(m)] for m in picture] == sorted(place[id(m)] for m in picture)
    assert [place[id(m)] for m in rest] == sorted(place[id(m)] for m in rest)
    kinds = {type(m).__name__ for m in picture}
    meshes = {m.name for m in picture if type(m).__name__ == "MeshMessage"}
    assert meshes == {"/cell/table", "/cell/fixture", "/cell/workpiece", "/cell/plate"}
    assert {"SetCameraPositionMessage", "SetCameraLookAtMessage", "GuiTabGroupMessage", "EnableLightsMessage"} <= kinds
    assert all(type(m).__name__.startswith("Gui") for m in replay if type(m).__name__.startswith("Gui")) and all(
        m in picture for m in replay if type(m).__name__.startswith("Gui")
    )
    # the robot, the paths, the cell's edges and its click bindings come with the rest
    assert any(under(m, "/robot") for m in rest) and not any(under(m, "/robot", "/paths") for m in picture)
    assert any(name(m) == "/cell/plate_edges" for m in rest)
    assert {m.name for m in rest if type(m).__name__ == "SetSceneNodeClickBindingsMessage"} >= meshes
    # no node in the picture hangs from one in the rest
    pictured = {name(m) for m in picture}
    for m in picture:
        n = name(m)
        if isinstance(n, str) and n.count("/") > 1:
            assert n.rsplit("/", 1)[0] in pictured, n


class Page:
    """A websocket client that reads the server's frames as viser's page does."""

    def __init__(self, port: int) -> None:
        self.ws = connect(
            f"ws://127.0.0.1:{port}",
            subprotocols=[f"viser-v{viser.__version__}"],  # type: ignore[list-item]
            origin=f"http://127.0.0.1:{port}",  # type: ignore[arg-type]
            max_size=None,
        )

    def batch(self, timeout: float = WAIT) -> list[dict[str, Any]]:
        return messages(self.ws.recv(timeout=timeout))  # type: ignore[arg-type]

    def until_replayed(self) -> list[dict[str, Any]]:
        got: list[dict[str, Any]] = []
        while not any(m["type"] == "ReplayDoneMessage" for m in got):
            got += self.batch()
        return got


def test_a_page_gets_the_rest_of_the_scene_only_after_answering_both_reads(studio):
    studio.replay.patience = 10 * WAIT  # only the answers can release the rest
    expected = len(backlog(studio))
    page = Page(studio.server.get_port())
    try:
        first = page.batch()
        assert first[-1]["type"] == "LocalStorageGetItemRequestMessage"
        assert any(m["type"] == "MeshMessage" and name(m) == "/cell/workpiece" for m in first)
        assert any(m["type"] == "GuiTabGroupMessage" for m in first)
        assert not any(under(m, "/robot", "/paths") for m in first)
        # unanswered: the server waits on the read, and nothing more has come
        wait_for(lambda: len(studio.replay._waiting) == 1, what="the server to wait on the first read")
        with pytest.raises(TimeoutError):
            page.batch(timeout=0)  # only what has already arrived
        assert studio.replay.sent == 0
        for reply in answers(first):
            page.ws.send(reply)
        second = page.batch()
        assert [m["type"] for m in second] == ["LocalStorageGetItemRequestMessage"]
        assert second[0]["request_uuid"] != first[-1]["request_uuid"]
        for reply in answers(second):
            page.ws.send(reply)
        rest = page.until_replayed()
        assert rest[-1]["type"] == "ReplayDoneMessage"
        assert any(m["type"] == "GlbMessage" and under(m, "/robot") for m in rest)
        assert len(first) - 1 + len(rest) - 1 == expected  # every message once, besides the reads and the marker
        wait_for(lambda: studio.replay.sent == 1, what="the replay to be counted")
        assert (studio.replay.connections, studio.replay.answered) == (1, 1)
    finally:
        page.ws.close()


def test_a_page_that_never_answers_gets_the_rest_after_the_patience(studio):
    studio.replay.patience = 0.2
    expected = len(backlog(studio))
    page = Page(studio.server.get_port())
    try:
        got = page.until_replayed()
        reads = [m for m in got if m["type"] == "LocalStorageGetItemRequestMessage"]
        assert len(reads) == 1  # the first read went unanswered: no second one
        assert len(got) - 2 == expected
        assert any(under(m, "/robot") for m in got)
        assert (studio.replay.connections, studio.replay.answered) == (1, 0)
    finally:
        page.ws.close()


def test_a_page_closed_before_answering_leaves_nothing_waiting(studio):
    studio.replay.patience = 10 * WAIT
    page = Page(studio.server.get_port())
    page.batch()
    page.ws.close()  # the tab closed while the cell was loading
    wait_for(lambda: not studio.replay._waiting, what="the unanswered read to be dropped")
    wait_for(lambda: not studio.server._websock_server._broadcast_buffer.generator_cursors, what="its replay to end")
    again = Page(studio.server.get_port())  # the next page is served as ever
    try:
        for reply in answers(again.batch()):
            again.ws.send(reply)
        for reply in answers(again.batch()):
            again.ws.send(reply)
        assert again.until_replayed()[-1]["type"] == "ReplayDoneMessage"
        assert (studio.replay.connections, studio.replay.answered) == (2, 1)
    finally:
        again.ws.close()


def test_live_updates_after_the_replay_still_arrive(studio):
    page = Page(studio.server.get_port())
    try:
        for reply in answers(page.batch()):
            page.ws.send(reply)
        for reply in answers(page.batch()):
            page.ws.send(reply)
        page.until_replayed()
        studio.server.scene.add_frame("/test/after", show_axes=False)
        got: list[dict[str, Any]] = []
        while not any(name(m) == "/test/after" for m in got):
            got += page.batch()
    finally:
        page.ws.close()


def test_a_viser_whose_replay_differs_is_left_as_it_is(caplog):
    class Buffer:
        max_window_size = 128

        def window_generator(self, client_id):  # an older signature: no end-of-replay marker
            raise AssertionError("never called")

    class Server:
        class _websock_server:
            _broadcast_buffer = Buffer()

    with caplog.at_level(logging.WARNING, logger="cadpath.studio"):
        assert picture_first(Server()) is None
        assert picture_first(object()) is None
    assert "are not sent ahead" in caplog.text
    assert Server._websock_server._broadcast_buffer.window_generator.__name__ == "window_generator"
