"""The README's quick start and scenario example agree with CI and with the package."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from gyroctl import check_design, load_scenario

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"
CI = ROOT / ".ci" / "run"


def sections(text: str) -> dict[str, list[tuple[str, str]]]:
    """``heading -> [(language, body), ...]`` of the fenced code blocks under it.

    Lines starting with ``#`` inside a fence (comments) are not headings.
    """
    out: dict[str, list[tuple[str, str]]] = {}
    heading, fence, body = "", None, []
    for line in text.splitlines():
        if fence is None:
            if m := re.match(r"#{1,6} (.*)", line):
                heading = m.group(1).strip()
                out.setdefault(heading, [])
            elif m := re.match(r"```(\w*)\s*$", line):
                fence, body = m.group(1), []
        elif line.strip() == "```":
            out.setdefault(heading, []).append((fence, "\n".join(body)))
            fence = None
        else:
            body.append(line)
    assert fence is None, "unclosed code fence in README.md"
    return out


@pytest.fixture(scope="module")
def readme() -> dict[str, list[tuple[str, str]]]:
    return sections(README.read_text(encoding="utf-8"))


def test_parser_ignores_comments_in_fences():
    text = "## A\n```toml\n# not a heading\nx = 1\n```\n## B\n```bash\necho\n```\n"
    assert sections(text) == {"A": [("toml", "# not a heading\nx = 1")], "B": [("bash", "echo")]}


def test_quick_start_has_exactly_two_bash_blocks(readme):
    blocks = readme["Quick start"]
    assert [lang for lang, _ in blocks] == ["bash", "bash"]
    for _, body in blocks:
        assert len(body.strip().splitlines()) == 1  # one copy-paste command each


def test_the_test_command_is_verbatim_in_ci(readme):
    command = readme["Quick start"][1][1].strip()
    assert "pytest" in command
    ci_lines = [line.strip() for line in CI.read_text(encoding="utf-8").splitlines()]
    assert command in ci_lines


def test_the_scenario_example_loads_and_passes(readme, tmp_path):
    (toml,) = [body for lang, body in readme["Scenarios"] if lang == "toml"]
    (command,) = [body.strip() for lang, body in readme["Scenarios"] if lang == "bash"]
    assert command == "gyroctl design-check --preset benchmark --config mine.toml"
    path = tmp_path / "mine.toml"
    path.write_text(toml + "\n", encoding="utf-8")
    scenario = load_scenario("benchmark", path)
    assert scenario.adaptive.poles is not None and scenario.adaptive.M[0, 0] == 2000.0
    assert check_design(scenario).passed
