import subprocess
import sys

from cadpath.cli import main


def test_demo_prints_summary(capsys):
    assert main(["demo"]) == 0
    out = capsys.readouterr().out
    for word in ("linear", "arc", "nagata (3 points)", "nagata (normals)", "total"):
        assert word in out


def test_bad_step_exit_code_2(capsys):
    assert main(["demo", "--step-mm", "0"]) == 2
    assert "step must be a finite number of metres > 0" in capsys.readouterr().err


def test_module_entry_point():
    proc = subprocess.run(
        [sys.executable, "-m", "cadpath", "demo", "--spacing", "uniform"], capture_output=True, text=True, check=False
    )
    assert proc.returncode == 0, proc.stderr
    assert "demo seam" in proc.stdout
