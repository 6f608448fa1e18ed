import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cadpath.path.accuracy import printed_tables, table1_sections, table2_sections

ROOT = Path(__file__).resolve().parents[1]


def test_table1_computed_profile():
    first, second = table1_sections()
    assert len(first.points) == 11 and len(second.points) == 8  # 10 steps, then ceil(21/33 * 10) = 7
    assert first.profile.max_abs_percent == pytest.approx(0.0884, rel=2e-3)
    assert second.profile.max_abs_percent == pytest.approx(0.0137, rel=5e-3)
    assert np.all(first.profile.error_percent >= -1e-12)  # outside the circle, unlike the printed -6.8 %
    np.testing.assert_array_equal(first.points[-1], second.points[0])


def test_table2_parabola_profile_symmetric():
    first, second = table2_sections()
    np.testing.assert_allclose(first.profile.error_percent, second.profile.error_percent[::-1], atol=1e-9)
    assert 2.0 < first.profile.max_abs_percent < 3.0
    assert abs(first.profile.error_percent[0]) < 1e-9 and abs(first.profile.error_percent[-1]) < 1e-9


def test_printed_tables_as_in_reference_csv():
    printed = printed_tables()
    assert sorted(printed) == [(1, "first"), (1, "second"), (2, "first"), (2, "second")]
    path, err = printed[(1, "first")]
    assert len(path) == 11 and err.min() == -6.8
    assert printed[(1, "second")][0][1] == -3.4  # the garbled row, kept as printed


def test_example_prints_both_tables():
    proc = subprocess.run(
        [sys.executable, str(ROOT / "examples" / "01_nagata_tables.py")], capture_output=True, text=True, check=True
    )
    assert "Table 1" in proc.stdout and "Table 2" in proc.stdout
    assert "largest computed |error| = 0.0884 % of r; printed 6.8 %" in proc.stdout
