"""Every script in examples/ runs as-is on a short horizon."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = sorted((Path(__file__).parent.parent / "examples").glob("[!_]*.py"))


def test_there_is_one_example_per_figure_group():
    stems = {p.stem.split("_")[0] for p in EXAMPLES}
    assert {"fig04", "fig06", "fig08", "fig10", "fig11"} <= stems


@pytest.mark.slow  # every script, about 3 min in all: run with -m slow (CI does)
@pytest.mark.parametrize("script", EXAMPLES, ids=lambda p: p.stem)
def test_example_runs(script, tmp_path):
    proc = subprocess.run(
        [sys.executable, str(script), "--preset", "benchmark", "--t-final", "0.1",
         "--out", str(tmp_path)],
        capture_output=True, text=True, timeout=300, env={"MPLBACKEND": "Agg", "PATH": ""},
    )
    assert proc.returncode == 0, proc.stderr
    pngs = list(tmp_path.glob("*.png"))
    assert pngs and all(p.stat().st_size > 1000 for p in pngs)
