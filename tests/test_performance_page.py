"""The compiled engine's part of docs/performance.rst is written from the benchmark."""

from __future__ import annotations

import json
from pathlib import Path

from scripts_and_rst import load_script, rst_problems

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "benchmarks" / "compiled.json"


def test_the_included_page_is_the_benchmarks_output():
    script = load_script("make_compiled_performance")
    report = json.loads(RESULTS.read_text(encoding="utf-8"))
    text = script.page(report)
    assert (ROOT / "docs" / "performance_compiled.inc").read_text(encoding="utf-8") == text
    assert rst_problems(text) == []
    for case in report["single"]:
        assert case in text


def test_page_of_a_small_report_is_valid_rst():
    script = load_script("make_compiled_performance")
    report = {"single": {"sliding-nominal": {"fused_s": 1.0, "compiled_s": 0.05,
                                             "ratio": 20.0, "target": 15.0}}}
    text = script.page(report)
    assert "sliding-nominal" in text and "20.0" in text
    assert rst_problems(text) == []
