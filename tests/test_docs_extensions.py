"""The docs' own machinery (docs/_ext, scripts): fast checks without building the site."""

from __future__ import annotations

import ast
import sys
from pathlib import Path

from scripts_and_rst import load_script, rst_problems

import gyroctl

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "docs" / "_ext"))

import gyroctl_api  # noqa: E402
import gyroctl_docs_facts  # noqa: E402
import gyroctl_gallery  # noqa: E402

EXAMPLES = sorted((ROOT / "examples").glob("[!_]*.py"))


def test_gallery_copy_runs_the_same_code_under_a_titled_docstring():
    for path in EXAMPLES:
        argv = ["--preset", "benchmark"]
        copy = gyroctl_gallery.gallery_source(path, argv)
        original, made = ast.parse(path.read_text()), ast.parse(copy)
        # the code after the docstring is the script's, statement for statement
        assert [ast.dump(n) for n in original.body[1:]] == [ast.dump(n) for n in made.body[1:]]
        doc = ast.get_docstring(made)
        title = gyroctl_gallery._title(path)[0]
        assert doc.splitlines()[:2] == [title, "=" * len(title)]
        assert f"python examples/{path.name} --preset benchmark" in doc
        # plain docutils, so Sphinx's roles (:mod:, :func:) are unknown to it
        problems = [m for m in rst_problems(doc) if "Unknown interpreted text role" not in m]
        assert problems == [], path.name


def test_indented_command_lines_become_literal_blocks():
    text = "Runs it.\n\n    python x.py --a\n\nMore text."
    assert gyroctl_gallery._literal_blocks(text) == \
        "Runs it.\n\n::\n\n    python x.py --a\n\nMore text."
    already = "Run::\n\n    python x.py"
    assert gyroctl_gallery._literal_blocks(already) == already


def test_gallery_arguments_end_with_the_figures_folder():
    argv = gyroctl_gallery.ArgvPerScript({"a": ["--t-final", "2"]}, ["--preset", "fei2012"])
    assert argv.arguments("a") == ["--t-final", "2", "--out", "figures"]
    assert argv.arguments("b") == ["--preset", "fei2012", "--out", "figures"]


def test_caption_text_is_escaped_for_rst():
    assert gyroctl_gallery._escape(gyroctl_gallery._plain("the ``*-identify`` presets")) == \
        "the \\*-identify presets"


def test_every_reexported_name_has_a_documented_target():
    targets = gyroctl_api.export_targets()
    assert set(targets) == {n for n in gyroctl.__all__ if not n.startswith("_")}
    for short, full in targets.items():
        module, _, name = full.rpartition(".")
        assert name == short and getattr(__import__(module, fromlist=["_"]), name) is \
            getattr(gyroctl, short)


def test_task_reference_lists_only_real_exports():
    listed = gyroctl_api.listed_exports((ROOT / "docs" / "reference.rst").read_text())
    assert listed, "no gyroctl.<name> entries found"
    assert listed <= set(gyroctl.__all__)


def test_facts_come_from_the_code():
    facts = gyroctl_docs_facts.substitutions()
    assert facts["n_presets"] == str(len(gyroctl.PRESETS))
    for name in gyroctl.PRESETS:
        assert f"``{name}``" in facts["preset_list"]
    assert facts["release"] == gyroctl.__version__


BENCH_OUTPUT = """\
gyroctl 0.1.0, control 0.10.2, t_final 2, hold 0.1
case                straight s  default s  ratio straight rhs default rhs straight MB default MB rel diff X rel diff K
adaptive-nominal          0.25       0.04    6.2         1181         499         0.7        2.4    5.4e-07    1.4e-12
sliding-disturbed         2.72       0.24   11.2        20139        5526         0.8        2.2    7.4e-07    1.3e-08

Monte Carlo, sliding disturbed, 2 time units: straightforward 0.3770 runs/s (2 runs one after another), default 2.0049 runs/s (4 runs, 2 processes), ratio 5.3
"""


def test_benchmark_output_is_parsed_and_rendered_as_tables():
    script = load_script("make_performance_page")
    data = script.parse(BENCH_OUTPUT)
    assert [c["case"] for c in data["cases"]] == ["adaptive-nominal", "sliding-disturbed"]
    assert data["cases"][1]["straight_rhs"] == 20139 and data["cases"][1]["rel_k"] == 1.3e-08
    assert data["monte_carlo"] == {"straight_rate": 0.377, "default_rate": 2.0049,
                                   "straight_runs": 2, "runs": 4, "workers": 2}
    data.update(command="python benchmarks/bench_engines.py --t-final 2", t_final=2.0,
                hold=0.1, environment={"date": "d", "gyroctl": "0.1.0", "control": "c",
                                       "numpy": "n", "scipy": "s", "python": "p", "cpus": 2,
                                       "cpu_model": "m", "load_before": 0.1,
                                       "load_after": 0.2})
    text = "\n".join(gyroctl_docs_facts.benchmark_lines(data))
    assert rst_problems(text) == []
    assert "**11.3x**" in text  # 2.72 / 0.24, computed from the saved times
    assert "**5.3x**" in text


def test_committed_benchmark_output_renders():
    import json

    data = json.loads((ROOT / "docs" / "performance" / "bench_engines.json").read_text())
    assert {c["case"] for c in data["cases"]} == {
        "adaptive-nominal", "adaptive-disturbed", "sliding-nominal", "sliding-disturbed"}
    assert rst_problems("\n".join(gyroctl_docs_facts.benchmark_lines(data))) == []


def test_browser_check_lists_the_built_pages(tmp_path):
    script = load_script("check_docs_in_browser")
    for rel in ("index.html", "a/b.html", "genindex.html", "_static/x.html"):
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / rel).write_text("<html></html>")
    assert [p.relative_to(tmp_path).as_posix() for p in script.pages_of(tmp_path, None)] == \
        ["a/b.html", "index.html"]
    assert script.main(["--build", str(tmp_path / "missing")]) == 2
