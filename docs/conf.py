"""Sphinx configuration of the gyroctl documentation.

Build (warnings are errors, as in CI)::

    sphinx-build -W --keep-going -b html docs docs/_build/html
"""

from __future__ import annotations

import os
import sys

# Document the working tree even when gyroctl is not installed.
sys.path.insert(0, os.path.abspath(".."))

import gyroctl  # noqa: E402

project = "gyroctl"
author = "gyroctl developers"
copyright = "gyroctl developers, BSD-3-Clause"
release = gyroctl.__version__
version = ".".join(release.split(".")[:2])

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.mathjax",
    "numpydoc",
]

# No intersphinx: CI has no network access beyond the package registries.

exclude_patterns = ["_build"]
root_doc = "index"
language = "en"

# autodoc: members in source order; type hints stay in the signatures.
autodoc_member_order = "bysource"
autodoc_default_options = {"show-inheritance": True}

# numpydoc: the Attributes sections already list dataclass fields, so do not
# let numpydoc add member tables (they would duplicate object descriptions).
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False

html_theme = "alabaster"
html_theme_options = {
    "description": "Adaptive tracking and identification of a MEMS gyroscope",
    "fixed_sidebar": True,
}
html_title = f"gyroctl {release}"
