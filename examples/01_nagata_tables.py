"""Nagata accuracy: the paper's Tables 1 and 2, recomputed by cadpath, beside the printed values.

Run: ``python examples/01_nagata_tables.py``. The computed rows come from eqs 11-20 (with eq. 16's
start point corrected); the printed rows are the paper's, which eqs 11-16 do not reproduce (see
``cadpath.path.accuracy`` and the README).
"""

from __future__ import annotations

import numpy as np

from cadpath.path.accuracy import printed_tables, table1_sections, table2_sections


def _row(label: str, values: np.ndarray, fmt: str) -> str:
    shown = np.round(values, 4) + 0.0  # no "-0.0000" for round-off below the printed digits
    return f"  {label:<24}" + "".join(f"{v:>8{fmt}}" for v in shown)


def main() -> None:
    printed = printed_tables()
    studies = [
        (1, "Table 1: circular arc from 3 points, r = 100 mm", table1_sections()),
        (
            2,
            "Table 2: parabola y = 2h x^2 / w^2 through (-w, h), (0, 0), (w, h), w = 100 mm, h = 50 mm",
            table2_sections(),
        ),
    ]
    for table, title, sections in studies:
        print(title)
        for sec in sections:
            prof = sec.profile
            print(f" {sec.name} section (alpha = {sec.angle_deg:.1f} deg, {len(sec.points) - 1} steps)")
            print(_row("computed: % path", prof.path_percent, ".1f"))
            print(_row("computed: error/r %", prof.error_percent, ".4f"))
            path_p, err_p = printed[(table, sec.name)]
            print(_row("printed:  % path", path_p, ".1f"))
            print(_row("printed:  error/r %", err_p, ".1f"))
            print(
                f"  largest computed |error| = {prof.max_abs_percent:.4f} % of r; printed {np.max(np.abs(err_p)):.1f} %"
            )
        print()


if __name__ == "__main__":
    main()
