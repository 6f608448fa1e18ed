"""Program tab: the station's program as a tree of its paths in order (reorder, reverse, remove,
add, how the robot links to each), planned (linking moves checked, the order optionally chosen),
timed part by part, played back end to end and downloaded as one program."""

from __future__ import annotations

import time
from typing import Any

from ..state import StudioError
from .binding import Panel


class ProgramPanel(Panel):
    def __init__(self, studio: Any) -> None:
        super().__init__(studio)
        gui, g = studio.server.gui, studio.guard
        self.tree = gui.add_markdown("")
        self.item = gui.add_dropdown("Program item", ("-",), initial_value="-")
        self.up = gui.add_button("Up")
        self.down = gui.add_button("Down")
        self.reverse = gui.add_button("Reverse")
        self.remove = gui.add_button("Remove from the program")
        self.link = gui.add_dropdown(
            "Link to it", ("auto", "joint", "retract", "plane", "planned"), initial_value="auto"
        )
        self.add_path = gui.add_dropdown("Path to add", ("-",), initial_value="-")
        self.add = gui.add_button("Add to the program")
        self.home = gui.add_text("Home (deg)", initial_value="", hint="j1,...,j6; empty: no home")
        self.order = gui.add_dropdown("Order", ("given", "auto"), initial_value="given")
        self.plan_button = gui.add_button("Plan the program")
        self.result = gui.add_markdown("")
        self.play = gui.add_button("Play / pause the whole program")
        self.timeline = gui.add_slider("Program time (s)", min=0.0, max=1.0, step=0.05, initial_value=0.0)
        self.download = gui.add_button("Download the program")
        self.playback_log: list[tuple[float, float]] = []
        self.up.on_click(g(lambda e: self._move(-1)))
        self.down.on_click(g(lambda e: self._move(1)))
        self.reverse.on_click(g(lambda e: self.state.program.reverse(self._index())))
        self.remove.on_click(g(lambda e: self.state.program.remove(self._index())))
        self.link.on_update(g(self._on_link))
        self.add.on_click(g(self._on_add))
        self.bind(self.home, self._home_text, self._set_home)
        self.plan_button.on_click(g(self._on_plan))
        self.play.on_click(g(self._on_play))
        self.timeline.on_update(g(lambda e: self._show(float(self.timeline.value))))
        self.download.on_click(g(self._on_download))

    def _home_text(self) -> str:
        program = self.state.doc.program
        home = program.home_deg if program is not None else None
        return "" if home is None else ",".join(f"{v:g}" for v in home)

    def _set_home(self, value: Any) -> str:
        self.state.program.set_home(str(value).strip() or None)
        return f"program home: {str(value).strip() or 'none'}"

    def _index(self) -> int:
        value = self.item.value
        if not value or value == "-":
            raise StudioError("the program is empty: add a path first")
        return int(value.split(".", 1)[0]) - 1

    def _move(self, by: int) -> None:
        i = self._index()
        self.state.program.move(i, by)
        self.item.value = self._labels()[i + by]

    def _on_link(self, event: Any) -> None:
        if self.item.value != "-":
            self.state.program.set_link(self._index(), self.link.value)

    def _on_add(self, event: Any) -> None:
        if self.add_path.value == "-":
            raise StudioError("no path to add: every path with segments is in the program")
        self.state.program.add(self.add_path.value)
        self.item.value = self._labels()[-1]

    def _labels(self) -> tuple[str, ...]:
        items = self.state.program.items()
        return tuple(f"{k}. {i.path}" + (" (reversed)" if i.reversed else "") for k, i in enumerate(items, 1)) or ("-",)

    def refresh(self) -> None:
        items = self.state.program.items()
        labels = self._labels()
        keep = self.item.value
        self.item.options = labels
        if keep not in labels:
            index = next((k for k, label in enumerate(labels) if label.split(" ")[:2] == keep.split(" ")[:2]), 0)
            self.item.value = labels[index]
        if items and self.item.value != "-":
            self.link.value = items[self._index()].link
        names = [p.name for p in self.state.doc.paths if p.segments]
        free = tuple(n for n in names if n not in {i.path for i in items}) or ("-",)
        self.add_path.options = free
        if self.add_path.value not in free:
            self.add_path.value = free[0]
        program = self.state.doc.program
        home = program.home_deg if program is not None else None
        lines = ["**The program** (runs top to bottom; each path with its approach and retract):", ""]
        if not items:
            lines.append("- empty: the program runs every path in the Station list's order. Add paths to set your own.")
        for k, i in enumerate(items, 1):
            lines.append(f"{k}. **{i.path}**" + (" reversed" if i.reversed else "") + f" (linked: {i.link})")
        if home is not None:
            lines.append(f"\nHome {', '.join(f'{v:g}' for v in home)} deg, first and last.")
        if self.state.program.planned is not None and self.state.program.stale():
            lines.append("\nThe plan below is of an earlier program: plan it again.")
        self.tree.content = "\n".join(lines)

    def _on_plan(self, event: Any) -> None:
        planned = self.state.program.plan(order=self.order.value)
        plan = planned.plan
        lines = [f"**Cycle time of the whole program: {plan.total:.2f} s**", ""]
        lines += [f"- {what}: {t:.3f} s" for what, t in plan.parts_times]
        if plan.given_link_time is not None and plan.chosen_link_time is not None:
            lines.append(
                f"\nOrder chosen: linking {plan.chosen_link_time:.2f} s of straight joint moves against "
                f"{plan.given_link_time:.2f} s as listed (saves {plan.given_link_time - plan.chosen_link_time:.2f} s): "
                + ", ".join(p.item.path + (" reversed" if p.item.reversed else "") for p in plan.parts)
            )
        for link in plan.links:
            state = f"**{link.strategy}**" if link.clear else "**blocked**"
            lines.append(
                f"\n- link {state}: {len(link.inner)} waypoints, planned and checked in {link.planning_s * 1e3:.0f} ms"
                + (f" ({link.blocked})" if link.blocked else "")
            )
        self.result.content = "\n".join(lines)
        self.timeline.max = max(0.05, round(float(planned.t[-1]), 2))
        self.timeline.value = 0.0
        self._show(0.0)
        self.studio.refresh()  # the Timing tab shows it part by part too
        self.studio.set_status(f"program planned: cycle time {plan.total:.2f} s, {len(plan.links)} links")

    def _show(self, at: float) -> None:
        if self.state.program.planned is None:
            return
        self.studio.view.draw_robot(self.state.program.joints_at(at))

    def _on_play(self, event: Any) -> None:
        planned = self.state.program.planned
        if planned is None:
            raise StudioError("plan the program first ('Plan the program')")
        duration = float(planned.t[-1])
        start = 0.0 if float(self.timeline.value) >= duration - 1e-6 else float(self.timeline.value)
        clock = [time.perf_counter(), start]
        self.playback_log = [(clock[0], start)]

        def advance() -> bool:
            now = time.perf_counter()
            at = min(duration, clock[1] + (now - clock[0]))
            clock[:] = [now, at]
            self.playback_log.append((now, at))
            self.timeline.value = round(at, 2)
            self._show(at)
            return at < duration

        self.studio.toggle_playback(advance, 20.0, "cadpath-program-playback")

    def _on_download(self, event: Any) -> None:
        files = self.state.program.files()
        for name, text in files:
            event.client.send_file_download(name, text.encode("utf-8"), save_immediately=True)
        self.studio.set_status("downloaded " + " and ".join(name for name, _ in files))


__all__ = ["ProgramPanel"]
