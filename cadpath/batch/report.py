"""A study's report: one row per item (reachable share, worst reason, cycle time, a thumbnail of
the map, the error of a broken item) as an HTML page with a sortable table, and as JSON and CSV."""

from __future__ import annotations

import csv
import html
import io
import json
from typing import Any

COLUMNS = ("name", "status", "robot", "reachable_share", "worst_reason", "cycle_s", "base", "seconds", "error")

_SORT = """
<script>
document.querySelectorAll("th").forEach((th, col) => th.addEventListener("click", () => {
  const body = th.closest("table").tBodies[0];
  const rows = Array.from(body.rows);
  const dir = th.dataset.dir === "up" ? -1 : 1;
  th.dataset.dir = dir === 1 ? "up" : "down";
  const key = r => { const v = r.cells[col].dataset.v ?? r.cells[col].textContent; const n = parseFloat(v); return isNaN(n) ? v : n; };
  rows.sort((a, b) => { const x = key(a), y = key(b); return (x > y ? 1 : x < y ? -1 : 0) * dir; });
  rows.forEach(r => body.appendChild(r));
}));
</script>
"""


def rows(results: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The table's rows (plain values), in the study's order."""
    out = []
    for r in results:
        base = r.get("base")
        out.append(
            {
                "name": r["name"],
                "status": r["status"],
                "robot": r.get("robot", ""),
                "reachable_share": r.get("reachable_share"),
                "worst_reason": r.get("worst_reason", ""),
                "cycle_s": r.get("cycle_s"),
                "base": ""
                if not base
                else f"x {base['x']:.3f} y {base['y']:.3f} yaw {base['yaw_deg']:.1f} ({base['fraction']:.1%})",
                "seconds": r.get("seconds"),
                "error": r.get("error", ""),
            }
        )
    return out


def as_csv(results: list[dict[str, Any]]) -> str:
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(COLUMNS), lineterminator="\n")
    writer.writeheader()
    for row in rows(results):
        writer.writerow({k: ("" if v is None else v) for k, v in row.items()})
    return buf.getvalue()


def as_json(study: Any, results: list[dict[str, Any]], wall: float, computed: int = 0) -> str:
    items = [{k: v for k, v in r.items() if k not in ("programs", "thumbnail", "project")} for r in results]
    return json.dumps(
        {"study": study.name, "steps": list(study.steps), "wall_s": wall, "computed": computed, "items": items},
        indent=2,
    )


def as_html(study: Any, results: list[dict[str, Any]], wall: float, computed: int = 0) -> str:
    def cell(value: Any, fmt: str = "") -> str:
        if value is None or value == "":
            return '<td data-v="">-</td>'
        shown = format(value, fmt) if fmt else str(value)
        return f'<td data-v="{html.escape(str(value))}">{html.escape(shown)}</td>'

    body = []
    for r, row in zip(results, rows(results), strict=True):
        status = "ok" if row["status"] == "ok" else "failed"
        body.append(
            f'<tr class="{status}">'
            + cell(row["name"])
            + cell(row["status"])
            + cell(row["robot"])
            + cell(row["reachable_share"], ".1%")
            + cell(row["worst_reason"])
            + cell(row["cycle_s"], ".3f")
            + cell(row["base"])
            + f"<td>{r.get('thumbnail', '')}</td>"
            + cell(row["error"])
            + "</tr>"
        )
    failed = sum(1 for r in results if r["status"] != "ok")
    heads = ["item", "status", "robot", "reachable", "worst reason", "cycle time [s]", "best base", "map", "error"]
    return (
        "<!doctype html><html><head><meta charset='utf-8'>"
        f"<title>{html.escape(study.name)}</title>"
        "<style>body{font-family:sans-serif;margin:1.5em}table{border-collapse:collapse}"
        "td,th{border:1px solid #ccc;padding:4px 8px;font-size:13px}th{cursor:pointer;background:#f2f2f2}"
        "tr.failed{background:#fde8e8}</style></head><body>"
        f"<h1>{html.escape(study.name)}</h1>"
        f"<p>{len(results)} items, {failed} failed; steps: {', '.join(study.steps)}; this run computed {computed} "
        f"(the others came from the cache) in {wall:.1f} s. "
        "Click a column's head to sort by it.</p>"
        "<table><thead><tr>"
        + "".join(f"<th>{h}</th>" for h in heads)
        + "</tr></thead><tbody>"
        + "".join(body)
        + "</tbody></table>"
        + _SORT
        + "</body></html>"
    )


__all__ = ["COLUMNS", "as_csv", "as_html", "as_json", "rows"]
