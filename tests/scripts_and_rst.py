"""Helpers of the docs-page tests: load a script of ``scripts/``, check RST with docutils."""

from __future__ import annotations

import importlib.util
import io
from pathlib import Path

import docutils.core

ROOT = Path(__file__).resolve().parent.parent


def load_script(name: str):
    """The module ``scripts/<name>.py`` (scripts are not a package)."""
    path = ROOT / "scripts" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def rst_problems(text: str) -> list[str]:
    """Messages of level >= 2 (warning) that docutils reports when parsing ``text``."""
    doc = docutils.core.publish_doctree(
        text, settings_overrides={"report_level": 5, "halt_level": 5,
                                  "warning_stream": io.StringIO()})
    return [m.astext() for m in doc.findall(
        lambda n: n.tagname == "system_message" and n["level"] >= 2)]
