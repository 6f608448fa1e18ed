"""The cadpath studio: a viser server on one project, with picking, panels and live results.

The server's scene and GUI are shared by every connected browser tab, so an edit in one tab shows
in all. Each panel (:mod:`cadpath.studio.panels`) holds its widgets and their callbacks; callbacks read GUI
values, call the state (:mod:`cadpath.studio.state`) and set handles; any error becomes a notification and
leaves the document as it was.
"""

from __future__ import annotations

import logging
import threading
import time
import traceback
from collections.abc import Callable
from functools import wraps
from pathlib import Path
from typing import Any

import numpy as np
import viser

from cadpath.errors import CadpathError

from .access import is_loopback, limit_uploads, policy_for, serve_guarded
from .panels.analysis import OptimisePanel, SimulatePanel, TimingPanel
from .panels.build import BuildPanel
from .panels.edit import EditPanel
from .panels.export import ExportPanel
from .panels.files import FilesPanel
from .panels.program import ProgramPanel
from .panels.robot import RobotPanel
from .panels.station import StationPanel
from .panels.targets import TargetsPanel
from .panels.view import ViewPanel
from .replay import picture_first
from .scene import SceneView
from .state import StudioError, StudioState
from .state.studio_state import MAX_UPLOAD

log = logging.getLogger("cadpath.studio")


class Studio:
    """The running studio: server, scene view and panels around one :class:`StudioState`."""

    def __init__(
        self, state: StudioState, *, host: str = "127.0.0.1", port: int = 8080, allow_origins: tuple[str, ...] = ()
    ) -> None:
        self.state = state
        self.access = policy_for(host, allow_origins)
        with serve_guarded(self.access):
            self.server = viser.ViserServer(host=host, port=port, label="cadpath studio")
        self.replay = picture_first(self.server)
        """A page that connects gets the cell and the panels before the robot and the paths (see
        :mod:`.replay`); None where this viser's replay differs from the one it was written for."""
        limit_uploads(self.server, MAX_UPLOAD, self._refuse_upload)
        self.server.gui.configure_theme(control_width="large", dark_mode=False)
        self.status_text = "Ready."
        self._playing: threading.Thread | None = None
        self._stop_play = threading.Event()
        self.view = SceneView(self.server, state, self.guard(self._on_mesh_click))
        self.view.on_key_moved = self._on_key_moved
        self.view.on_part_moved = self._on_part_moved
        with state.lock:
            self.view.draw_cell()
        gui = self.server.gui
        self.status = gui.add_markdown("**Status:** Ready.")
        self.station_md = gui.add_markdown("")
        """The station summary: every path and the moves between them, checked after any change."""
        self.edit = EditPanel(self)
        self.view_panel = ViewPanel(self)
        tabs = gui.add_tab_group()
        self.tab_handles: dict[str, Any] = {}
        """The tab handles by label (a browser tab's own widgets are added inside them)."""

        def tab(label: str) -> Any:
            self.tab_handles[label] = tabs.add_tab(label)
            return self.tab_handles[label]

        with tab("Build"):
            self.build = BuildPanel(self)
        with tab("Station"):
            self.station = StationPanel(self)
        with tab("Targets"):
            self.targets = TargetsPanel(self)
        with tab("Robot"):
            self.robot = RobotPanel(self)
        with tab("Optimise"):
            self.optimise = OptimisePanel(self)
        with tab("Timing"):
            self.timing = TimingPanel(self)
        with tab("Program"):
            self.program = ProgramPanel(self)
        with tab("Simulate"):
            self.simulate = SimulatePanel(self)
        with tab("Export"):
            self.export = ExportPanel(self)
        with tab("File"):
            self.files = FilesPanel(self)
        self.panels = (
            self.edit,
            self.build,
            self.station,
            self.targets,
            self.robot,
            self.optimise,
            self.timing,
            self.program,
            self.simulate,
            self.export,
            self.files,
            self.view_panel,
        )
        state.document.listeners.append(self.refresh)
        with state.lock:
            self.refresh()
        self.view_panel.set_initial_camera()
        self.server.on_client_connect(self._on_connect)
        self.server.on_client_disconnect(self._on_disconnect)

    def url(self) -> str:
        """The address to open, with the access token when one is needed."""
        token = f"/?token={self.access.token}" if self.access.token else ""
        host = self.server.get_host()
        shown = f"[{host}]" if ":" in host else host
        return f"http://{shown}:{self.server.get_port()}{token}"

    def _refuse_upload(self, client_id: Any, message: str) -> None:
        client = self.server.get_clients().get(client_id)
        self.set_status(f"Refused: {message}")
        self.notify(client, "Refused", message, "red")

    def _on_connect(self, client: Any) -> None:
        with self.state.lock:
            self.state.document.session(str(client.client_id))  # named in the order the tabs come
            self.build.add_tab(client)
            with self.state.document.as_tab(str(client.client_id)):
                self.build.tabs[str(client.client_id)].refresh()
        self.files.offer_recovery(client)

    def _on_disconnect(self, client: Any) -> None:
        with self.state.lock:
            owner = str(client.client_id)
            self.build.remove_tab(owner)
            self.state.document.end_session(owner)
            self.state.picking.clear_picks(owner)
            self.view.draw_frames()

    # -- errors become notifications -----------------------------------------------------------

    def notify(self, client: Any, title: str, body: str, color: Any) -> None:
        targets = [client] if client is not None else list(self.server.get_clients().values())
        for c in targets:
            c.add_notification(title, body, color=color, auto_close_seconds=8.0)

    def report(self, err: BaseException, client: Any = None) -> None:
        """An error as the status and a notification; the document is unchanged."""
        if isinstance(err, CadpathError):
            self.set_status(f"Refused: {err}")
            self.notify(client, "Refused", str(err), "red")
            return
        log.error("studio callback failed: %s", "".join(traceback.format_exception(err)))
        self.set_status(f"Internal error: {type(err).__name__}: {err} (the document is unchanged)")
        self.notify(client, "Internal error", f"{type(err).__name__}: {err}", "red")

    def warn(self, text: str, client: Any = None) -> None:
        self.notify(client, "Warning", text, "yellow")

    def guard(self, fn: Callable[..., Any]) -> Callable[..., Any]:
        """``fn`` as a callback: run under the state's lock, errors reported, never raised."""

        @wraps(fn)
        def wrapper(event: Any = None, *args: Any) -> Any:
            client = getattr(event, "client", None)
            try:
                # one callback at a time owns the document, its derived results and the scene:
                # viser runs callbacks on a thread pool, and the cell's spatial index is not
                # thread-safe
                with self.state.lock, self.state.document.as_tab(_owner(client)):
                    return fn(event, *args)
            except Exception as err:  # keep the studio alive; the document is untouched
                self.report(err, client)
            return None

        return wrapper

    def unlocked(self, fn: Callable[..., Any]) -> Callable[..., Any]:
        """``fn`` as a callback that takes the state's lock itself, only where it changes the
        document (long reads run without it); errors reported, never raised."""

        @wraps(fn)
        def wrapper(event: Any = None, *args: Any) -> Any:
            client = getattr(event, "client", None)
            try:
                return fn(event, *args)
            except Exception as err:  # keep the studio alive; the document is untouched
                self.report(err, client)
            return None

        return wrapper

    def _station_summary(self) -> None:
        try:
            text = station_markdown(self.state.station_check())
        except CadpathError as err:
            text = f"**Station:** not checked: {err}"
        if self.station_md.content != text:
            self.station_md.content = text

    def set_status(self, text: str) -> None:
        self.status_text = text
        self.status.content = f"**Status:** {text}"

    def selected(self) -> str:
        if self.state.document.selected_path is None:
            raise StudioError("no path selected; create one with 'New path' (Station tab)")
        return self.state.document.selected_path

    # -- scene callbacks -----------------------------------------------------------------------

    def _on_mesh_click(self, event: Any) -> None:
        client = getattr(event, "client", None)
        owner = _owner(client)
        message = self.state.picking.pick_ray(np.asarray(event.ray_origin), np.asarray(event.ray_direction), owner)
        self.set_status(message)
        if self.state.picking.pick_warning:
            self.warn(self.state.picking.pick_warning, client)
        self.view.draw_frames()
        self.build.refresh()

    def _on_key_moved(self, key: tuple[str, int, int], position: np.ndarray) -> None:
        try:
            with self.state.lock:
                self.state.station.move_key_point(*key, position)
            self.set_status(f"moved key point {key[2]} of segment {key[1]}")
        except Exception as err:
            self.report(err)
            self.refresh()

    def _on_part_moved(self, part: str, pose: np.ndarray) -> None:
        try:
            with self.state.lock:
                self.state.station.set_part_pose(part, pose)
            self.set_status(f"placed {part!r} (undo to go back)")
        except Exception as err:
            self.report(err)
            self.refresh()

    # -- playback ------------------------------------------------------------------------------

    def toggle_playback(self, advance: Callable[[], bool], fps: float, name: str) -> None:
        """Play: call ``advance`` (under the state's lock) ``fps`` times a second until it returns
        False; called again while playing, pause."""
        if self._playing is not None and self._playing.is_alive():
            self._stop_play.set()
            return
        self._stop_play = threading.Event()

        def loop() -> None:
            while not self._stop_play.is_set():
                with self.state.lock:
                    if not advance():
                        break
                time.sleep(1.0 / fps)

        self._playing = threading.Thread(target=loop, daemon=True, name=name)
        self._playing.start()

    # -- refresh -----------------------------------------------------------------------------

    def refresh(self) -> None:
        """Redraw the scene and update the panels from the state (every change of the document)."""
        name = self.state.document.selected_path
        if name is not None and self.robot.auto_check.value and self.state.results.derived(name) is not None:
            self.state.results.reach(name)
        self._station_summary()
        self.view.redraw()
        for panel in self.panels:  # refresh first: what a bound field reads may change there (the Station item)
            panel.refresh()
            panel.sync()


def station_markdown(check: Any) -> str:
    """The station summary shown above the tabs."""
    if not check.paths:
        return "**Station:** no path with segments yet."
    head = "all reachable, collision-free" if check.ok else "**needs attention**"
    lines = check.lines()  # one per path, then the links' (the colliding ones, or that none collides)
    links_ok = not any(link.collision for link in check.links)
    marks = ["✓" if p.ok else "✗" for p in check.paths] + ["✓" if links_ok else "✗"] * (len(lines) - len(check.paths))
    rows = [f"- {mark} {line}" for mark, line in zip(marks, lines, strict=True)]
    return f"**Station:** {head}  \n" + "\n".join(rows)


#: Where a copy of the demo is saved when the studio runs inside the cadpath checkout (by
#: ``scripts/studio.sh``): the user's work stays out of the source tree.
PROJECTS_FOLDER = Path.home() / "cadpath-projects"


def default_save_folder(cwd: Path | None = None) -> Path:
    """The working folder (``CADPATH_WORK_DIR`` when a launcher changed it), unless that is inside
    a checkout of cadpath: then :data:`PROJECTS_FOLDER`."""
    import os

    work = Path(os.environ.get("CADPATH_WORK_DIR") or cwd or Path.cwd()).resolve()
    for folder in (work, *work.parents):
        if (folder / ".git").exists() and (folder / "app" / "studio.py").is_file() and (folder / "cadpath").is_dir():
            return PROJECTS_FOLDER
    return work


def _owner(client: Any) -> str:
    """The state's owner id of a browser tab ("" without one: the library)."""
    return str(client.client_id) if client is not None else ""


def run_studio(
    project: str | Path | None = None,
    *,
    host: str = "127.0.0.1",
    port: int = 8080,
    block: bool = True,
    allow_origins: tuple[str, ...] = (),
) -> Studio:
    """Start the studio on a project file, or on a copy of the bundled demo (saved into the
    working folder); blocks until interrupted when ``block``."""
    if not is_loopback(host):
        log.warning("binding the studio to %s makes it reachable from other machines", host)
        print(f"warning: the studio is bound to {host}, reachable from other machines; it asks for a token", flush=True)
    if project is None:
        from cadpath.demo import demo_project

        folder = default_save_folder()
        state = StudioState.open_copy(demo_project(), folder)
        shown = f"a copy of the bundled demo (Save as writes into {folder}, or a folder you choose)"
    else:
        state = StudioState.open(project)
        shown = str(project)
    if state.document.offered_recovery is not None:
        print(
            f"unsaved work from {state.document.recovery_time()} found in {state.document.offered_recovery}; "
            "the studio asks whether to restore it",
            flush=True,
        )
    studio = Studio(state, host=host, port=port, allow_origins=allow_origins)
    print(f"cadpath studio on {studio.url()} ({shown})", flush=True)
    if block:
        stop = threading.Event()
        try:
            while not stop.is_set():
                time.sleep(1.0)
        except KeyboardInterrupt:
            pass
        finally:
            studio.server.stop()
    return studio
