"""The browser harness of the studio's tests: Debian's Chromium driven by Playwright, and waits on
state (a node in the scene tree, the renderer's frame counter, the server's document), never on
time. The timeouts only bound a real hang: a busy machine makes a test slower, not red."""

from __future__ import annotations

import io
import os
import socket
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
ARTIFACTS = ROOT / "test-artifacts"
CHROMIUM = "/usr/bin/chromium"
ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--disable-quic",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
]
#: The bound on any wait [s]: generous, so that only a hang ends it (CADPATH_WAIT overrides).
WAIT = float(os.environ.get("CADPATH_WAIT", "180"))
#: The same bound for Playwright [ms].
WAIT_MS = int(WAIT * 1000)
#: How often a server-side condition is polled [s].
_POLL = 0.05


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def wait_for(predicate: Callable[[], Any], timeout: float = WAIT, what: str = "condition") -> Any:
    """Poll ``predicate`` until it returns a true value (returned); past ``timeout`` it is a hang."""
    end = time.monotonic() + timeout
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() > end:
            raise AssertionError(f"timed out after {timeout:.0f} s waiting for {what}")
        time.sleep(_POLL)


def frame(page: Any) -> int:
    """The browser's rendered frame count."""
    return int(page.evaluate("() => window.__viserTestpoints.rendererInfo.render.frame"))


def wait_frames(page: Any, n: int = 2) -> None:
    """Until the browser has rendered ``n`` more frames (what was sent before is drawn)."""
    start = frame(page)
    page.wait_for_function(f"() => window.__viserTestpoints.rendererInfo.render.frame >= {start + n}", timeout=WAIT_MS)


def open_page(browser: Any, studio: Any, width: int = 1400, height: int = 900) -> Any:
    """A fresh browser context and page on the studio, connected and rendered."""
    context = browser.new_context(viewport={"width": width, "height": height}, accept_downloads=True)
    page = context.new_page()
    page.set_default_timeout(WAIT_MS)
    before = len(studio.server.get_clients())
    replays = studio.replay.sent if studio.replay is not None else 0
    page.goto(f"http://127.0.0.1:{studio.server.get_port()}")
    page.wait_for_function("() => !document.body.innerText.includes('Connecting')", timeout=WAIT_MS)
    wait_for(lambda: len(studio.server.get_clients()) > before, what="the client to connect")
    page.wait_for_function(
        "() => window.__viserMutable && window.__viserMutable.nodeRefFromName['/cell/workpiece'] && "
        "window.__viserTestpoints.rendererInfo.render.frame > 0",
        timeout=WAIT_MS,
    )
    if studio.replay is not None:  # the rest of the scene comes after the cell's first frame
        wait_for(lambda: studio.replay.sent > replays, what="the rest of the scene to be sent")
    wait_frames(page)
    return page


def screenshot(page: Any, name: str) -> np.ndarray:
    """A screenshot after the browser has drawn what it was sent; saved under test-artifacts/."""
    from PIL import Image

    ARTIFACTS.mkdir(exist_ok=True)
    wait_frames(page)
    png = page.screenshot(path=str(ARTIFACTS / name))
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"))


def look(page: Any, studio: Any, position: Any, look_at: Any) -> None:
    """Move every client's camera and wait until the browser's own camera is there and drawn: a
    marker node stands where the camera should be (the browser's world axes are not viser's)."""
    studio.server.scene.add_frame("/test/camera", position=tuple(map(float, position)), show_axes=False)
    page.wait_for_function("() => !!window.__viserMutable.nodeRefFromName['/test/camera']", timeout=WAIT_MS)
    for c in studio.server.get_clients().values():
        c.camera.position = tuple(map(float, position))
        c.camera.look_at = tuple(map(float, look_at))
    page.wait_for_function(
        """() => { const m = window.__viserMutable; const V = m.camera.position.constructor;
           const a = m.nodeRefFromName['/test/camera'].getWorldPosition(new V());
           return a.distanceTo(m.camera.getWorldPosition(new V())) < 1e-4; }""",
        timeout=WAIT_MS,
    )
    wait_frames(page)


def project_to_pixel(page: Any, studio: Any, name: str, point: Any) -> tuple[float, float]:
    """Pixel of a world point, projected by the browser's own camera through a marker node."""
    studio.server.scene.add_frame(name, position=tuple(map(float, point)), show_axes=False)
    page.wait_for_function(f"() => !!window.__viserMutable.nodeRefFromName['{name}']", timeout=WAIT_MS)
    wait_frames(page)
    x, y = page.evaluate(
        """(name) => {
          const m = window.__viserMutable;
          const node = m.nodeRefFromName[name];
          const V = m.camera.position.constructor;
          const p = node.getWorldPosition(new V()).project(m.camera);
          const rect = document.querySelector('canvas[data-engine]').getBoundingClientRect();
          return [rect.left + (p.x + 1) / 2 * rect.width, rect.top + (1 - p.y) / 2 * rect.height];
        }""",
        name,
    )
    return float(x), float(y)


def choose(page: Any, label: str, option: str) -> None:
    page.get_by_label(label, exact=True).click()
    page.get_by_role("option", name=option, exact=True).click()


def tab_session(studio: Any, page_index: int = -1) -> Any:
    """The state's session (mode, path, picks' label) of a connected browser tab: by default the
    last one to connect."""
    clients = sorted(studio.server.get_clients())
    return studio.state.document.session(str(clients[page_index]))


def scene_labels(page: Any, prefix: str) -> dict[str, str]:
    """The browser's scene tree: the text of every label whose node name starts with ``prefix``."""
    return dict(
        page.evaluate(
            """(prefix) => Object.entries(window.__viserSceneTree.getState())
                 .filter(([k, v]) => k.startsWith(prefix) && v && v.message && v.message.type === 'LabelMessage')
                 .map(([k, v]) => [k, v.message.props.text])""",
            prefix,
        )
    )
