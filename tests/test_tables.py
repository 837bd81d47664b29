"""gyroctl.report.tables: the one table renderer (Markdown, reST, CSV)."""

from __future__ import annotations

import csv
import io

from gyroctl.report.tables import (
    MISSING,
    csv_text,
    markdown_records,
    markdown_table,
    rst_list_table,
)


def test_markdown_escapes_markup_and_marks_missing_values():
    lines = markdown_table(["a|b", "c"], [["x*y", None], [1.23456789, True]])
    assert lines[0] == "| a\\|b | c |"
    assert lines[2] == f"| x\\*y | {MISSING} |"
    assert lines[3] == "| 1.235 | true |"
    assert markdown_records([{"c": 1.0, "a": "z"}]) == ["| c | a |", "|---|---|", "| 1 | z |"]


def test_csv_is_exact_and_reads_back():
    value = 0.1 + 0.2  # not 0.3: repr keeps every bit
    text = csv_text([{"a": value, "b": None, "c": False}], ["a", "b", "c"])
    (row,) = csv.DictReader(io.StringIO(text))
    assert float(row["a"]) == value and row["b"] == "" and row["c"] == "false"


def test_rst_list_table_never_writes_a_cell_read_as_a_bullet():
    lines = rst_list_table(["x", "y"], [[None, ""], ["*b*", "``lit``"]], widths=(1, 2))
    assert "   :widths: 1 2" in lines
    body = [line for line in lines if line.startswith(("   * - ", "     - "))]
    assert all(not line.rstrip().endswith("- -") for line in body)
    assert "     - \\ " in body  # the empty cell
    assert "   * - \\*b\\*" in body and "     - ``lit``" in body  # escaped / kept
