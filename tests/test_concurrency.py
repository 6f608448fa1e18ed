"""The studio under concurrent edits from several clients, driven with viser's own websocket
message protocol (msgpack ``GuiUpdateMessage``), and who may connect at all."""

from __future__ import annotations

import shutil
import threading
import time
import urllib.error
import urllib.request
from pathlib import Path

import msgspec
import numpy as np
import pytest
import viser
from cadpath.studio.state import StudioState
from cadpath.studio.studio import Studio
from websockets.exceptions import InvalidStatus
from websockets.sync.client import connect

from cadpath.project import read_project

from .browser import free_port, wait_for
from .viser_wire import answers, messages

pytestmark = pytest.mark.slow  # servers, many clients and kills

ROOT = Path(__file__).resolve().parents[1]


class Client:
    """A websocket client speaking viser's protocol; a thread drains what the server sends."""

    def __init__(self, port: int, origin: str | None = None, host: str = "127.0.0.1") -> None:
        self.ws = connect(
            f"ws://{host}:{port}",
            subprotocols=[f"viser-v{viser.__version__}"],  # type: ignore[list-item]
            origin=origin if origin is not None else f"http://127.0.0.1:{port}",  # type: ignore[arg-type]
            max_size=None,
        )
        self.received = 0
        self._drain = threading.Thread(target=self._run, daemon=True)
        self._drain.start()
        # the server counts a client (and runs its callbacks) after its first camera message
        camera = {
            "type": "ViewerCameraMessage",
            "wxyz": (1.0, 0.0, 0.0, 0.0),
            "position": (1.0, -0.7, 0.7),
            "fov": 1.0,
            "near": 0.01,
            "far": 100.0,
            "image_height": 600,
            "image_width": 800,
            "look_at": (0.4, 0.0, 0.1),
            "up_direction": (0.0, 0.0, 1.0),
        }
        self.ws.send(msgspec.msgpack.encode(camera))

    def _run(self) -> None:
        try:
            for frame in self.ws:
                self.received += 1
                for reply in answers(messages(frame)):  # as a page does: the rest of the scene follows
                    self.ws.send(reply)
        except Exception:
            pass

    def update(self, handle, value) -> None:
        message = {"type": "GuiUpdateMessage", "uuid": handle._impl.uuid, "updates": {"value": value}}
        self.ws.send(msgspec.msgpack.encode(message))

    def close(self) -> None:
        self.ws.close()


@pytest.fixture
def studio(tmp_path):
    folder = tmp_path / "demo"
    shutil.copytree(ROOT / "assets" / "demo", folder)
    s = Studio(StudioState.open(folder / "project.json"), host="127.0.0.1", port=free_port())
    errors: list[str] = []
    original = s.notify

    def notify(client, title, body, color):
        if title == "Internal error":
            errors.append(body)
        original(client, title, body, color)

    s.notify = notify  # type: ignore[method-assign]
    s.internal_errors = errors  # type: ignore[attr-defined]
    yield s
    s.server.stop()


def _wait_idle(studio, timeout=180.0):
    """Wait until the callbacks queued on viser's thread pool have run and no typed value is still
    waiting for its field's pause (cadpath.studio.panels.binding.SETTLE)."""
    for _ in range(2):  # a queued callback may start a field's pause: drain, wait for the fields, again
        done = threading.Event()
        studio.server.gui._thread_executor.submit(done.set)
        assert done.wait(timeout)
        wait_for(
            lambda: not any(f.busy() for p in studio.panels for f in p.fields), timeout=timeout, what="typed values"
        )
    with studio.state.lock:
        pass


def test_two_clients_editing_concurrently_lose_nothing(studio):
    port = studio.server.get_port()
    a, b = Client(port), Client(port)
    wait_for(lambda: len(studio.server.get_clients()) == 2, what="both clients to be counted")
    paths0 = len(studio.state.doc.paths)
    clicks, last_x = 0, None
    end = time.time() + 20.0
    k = 0
    while time.time() < end:  # each client: 2 edits per second
        if k % 2:  # the robot's base (a value: the last wins)
            x = float(-400 + k)
            a.update(studio.robot.base_xyz, (x, 0.0, 0.0))
            last_x = x
            b.update(studio.station.new_path, True)  # a new path each time: none may be lost
            clicks += 1
        else:  # the seam's step: its surface-oriented targets query the cell's spatial index
            b.update(studio.station.choice, "path: seam")
            a.update(studio.build.step_mm, 4.0 + 0.01 * k)
        k += 1
        time.sleep(0.5)  # the load's pace (2 edits a second per client), not a wait
    _wait_idle(studio)
    assert len(studio.state.doc.paths) == paths0 + clicks  # every New path applied
    assert np.asarray(studio.state.doc.robot.base)[0, 3] == pytest.approx(last_x / 1000.0)
    # a burst from one client: 500 edits at up to 100 per second (the socket slows a busy server's
    # sender down, so the count is fixed rather than the duration); the last value wins
    sent, threads = 0, []
    while sent < 500:
        x = float(-300 - (sent % 97))
        a.update(studio.robot.base_xyz, (x, 0.0, 0.0))
        last_x = x
        sent += 1
        threads.append(threading.active_count())
        time.sleep(0.01)  # the burst's pace (up to 100 edits a second), not a wait
    _wait_idle(studio)
    # the edits coalesce: one thread settles every field's pause, none is started per key press
    # (viser's own pool has at most 32 workers)
    assert max(threads) <= threads[0] + 40, (threads[0], max(threads))
    assert np.asarray(studio.state.doc.robot.base)[0, 3] == pytest.approx(last_x / 1000.0)
    assert studio.internal_errors == []
    assert read_project(studio.state.document.recovery_path) == studio.state.doc  # autosaved as shown
    a.close()
    b.close()


def test_foreign_origins_and_hosts_are_refused(studio):
    port = studio.server.get_port()
    ok = Client(port)
    wait_for(lambda: ok.received > 0, what="the served origin to get messages")
    ok.close()
    for origin in ("https://evil.example", f"http://127.0.0.1:{port + 1}", "null"):
        with pytest.raises(InvalidStatus) as refused:
            Client(port, origin=origin)
        assert refused.value.response.status_code == 403
    page = urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=10)
    assert page.status == 200
    for headers in ({"Host": f"evil.example:{port}"}, {"Origin": "https://evil.example"}):
        request = urllib.request.Request(f"http://127.0.0.1:{port}/", headers=headers)
        with pytest.raises(urllib.error.HTTPError) as err:
            urllib.request.urlopen(request, timeout=10)
        assert err.value.code == 403
    assert any("evil.example" in r for r in studio.access.refused)


def test_a_token_is_needed_off_loopback():
    from cadpath.studio.access import policy_for

    policy = policy_for("0.0.0.0")
    assert policy.token and len(policy.token) >= 24
    port = 8123
    good = {"Host": f"127.0.0.1:{port}"}
    assert policy.check(good, "/", port)[0] is not None  # no token
    assert policy.check(good, f"/?token={policy.token}", port) == (None, True)
    assert policy.check({**good, "Cookie": f"cadpath_token={policy.token}"}, "/", port) == (None, False)
    assert policy.check({**good, "Cookie": "cadpath_token=wrong"}, "/", port)[0] is not None
    assert policy_for("127.0.0.1").token is None
    # bound to every address: another machine reaches it by this machine's name or address, with
    # the token; its page's own origin may use it, no other
    remote = {"Host": f"192.0.2.7:{port}", "Origin": f"http://192.0.2.7:{port}"}
    assert policy.check(remote, f"/?token={policy.token}", port) == (None, True)
    assert policy.check(remote, "/", port)[0] == "the access token is missing or wrong; open the URL printed at start"
    evil = {**remote, "Origin": "http://evil.example"}
    assert "may not use this studio" in str(policy.check(evil, f"/?token={policy.token}", port)[0])
    assert "is not this studio" in str(policy.check({"Host": "192.0.2.7:1"}, f"/?token={policy.token}", port)[0])
    named = policy_for("10.1.2.3")  # bound to one address: only that name (and loopback)
    assert "is not this studio" in str(named.check({"Host": f"other:{port}"}, f"/?token={named.token}", port)[0])


def test_an_oversized_upload_is_refused_when_announced(studio):
    port = studio.server.get_port()
    c = Client(port)
    wait_for(lambda: len(studio.server.get_clients()) == 1, what="the client to be counted")
    start = {
        "type": "FileTransferStartUpload",
        "source_component_uuid": studio.files.upload_mesh._impl.uuid,
        "transfer_uuid": "t1",
        "filename": "huge.stl",
        "mime_type": "model/stl",
        "part_count": 1000,
        "size_bytes": 60 * 1024 * 1024,
    }
    c.ws.send(msgspec.msgpack.encode(start))
    part = {
        "type": "FileTransferPart",
        "source_component_uuid": studio.files.upload_mesh._impl.uuid,
        "transfer_uuid": "t1",
        "part_index": 0,
        "content": b"x" * 1000,
    }
    c.ws.send(msgspec.msgpack.encode(part))
    wait_for(lambda: "over the upload limit" in studio.status_text, what="the refusal")
    assert studio.server.gui._current_file_upload_states == {}  # nothing buffered
    c.close()


def test_an_upload_sending_more_than_it_announced_is_dropped_while_it_streams(studio):
    port = studio.server.get_port()
    c = Client(port)
    wait_for(lambda: len(studio.server.get_clients()) == 1, what="the client to be counted")
    uuid = studio.files.upload_mesh._impl.uuid
    start = {
        "type": "FileTransferStartUpload",
        "source_component_uuid": uuid,
        "transfer_uuid": "t2",
        "filename": "liar.stl",
        "mime_type": "model/stl",
        "part_count": 100,
        "size_bytes": 1000,
    }
    c.ws.send(msgspec.msgpack.encode(start))
    for i in range(20):  # 20 MB announced as 1,000 bytes
        part = {
            "type": "FileTransferPart",
            "source_component_uuid": uuid,
            "transfer_uuid": "t2",
            "part_index": i,
            "content": b"x" * (1024 * 1024),
        }
        c.ws.send(msgspec.msgpack.encode(part))
    wait_for(lambda: "sent more than the 1,000 bytes it announced" in studio.status_text, what="the refusal")
    wait_for(lambda: studio.server.gui._current_file_upload_states == {}, what="nothing buffered")
    assert "liar" not in {p.name for p in studio.state.doc.cell}
    c.close()
