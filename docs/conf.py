"""Sphinx configuration of the gyroctl documentation.

Build (warnings are errors, as in CI)::

    sphinx-build -W --keep-going -b html docs docs/_build/html
"""

from __future__ import annotations

import os
import sys

# Document the working tree even when gyroctl is not installed; docs/_ext holds
# the project's own Sphinx extensions.
_HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(_HERE))
sys.path.insert(0, os.path.join(_HERE, "_ext"))

import gyroctl_api  # noqa: E402
import gyroctl_intersphinx  # noqa: E402

import gyroctl  # noqa: E402

project = "gyroctl"
author = "gyroctl developers"
copyright = "gyroctl developers, BSD-3-Clause"
release = gyroctl.__version__
version = ".".join(release.split(".")[:2])

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.intersphinx",
    "sphinx.ext.mathjax",
    "numpydoc",
    "gyroctl_config_reference",  # docs/_ext: the configuration tables, from the schema
    "gyroctl_cli_output",  # docs/_ext: real CLI output, run at build time
    "gyroctl_examples",  # docs/_ext: the examples page, from the scripts
]

# intersphinx without network: CI reaches only the package registries, and Sphinx
# reports an inventory it cannot fetch as a warning (an error under -W) that no
# suppress_warnings category covers (Sphinx 9). So nothing is fetched: a project is
# mapped only when its inventory is a local file docs/_inv/<name>.inv (git-ignored,
# filled by `python docs/_ext/gyroctl_intersphinx.py` where there is network).
# Without those files references to Python, NumPy, SciPy and python-control are
# plain text and the build still passes; GYROCTL_INTERSPHINX=online fetches them.
intersphinx_mapping = gyroctl_intersphinx.intersphinx_mapping()
intersphinx_timeout = 10

templates_path = ["_templates"]
exclude_patterns = ["_build", "_templates", "_inv"]
root_doc = "index"
language = "en"

# autodoc: members in source order; type hints stay in the signatures.
autodoc_member_order = "bysource"
autodoc_default_options = {"show-inheritance": True}

# autosummary: one page per public module and object, generated at build time
# into docs/generated/ (git-ignored); the templates get the public modules and the
# defining module of each re-exported name (docs/_ext/gyroctl_api.py).
autosummary_generate = True
autosummary_ignore_module_all = False
autosummary_context = gyroctl_api.autosummary_context()

# numpydoc: parameter types become links (only the known aliases below: gyroctl's
# classes and a few Python/NumPy types). The Attributes sections already list
# dataclass fields, so do not let numpydoc add member tables (they would duplicate
# object descriptions).
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = True
numpydoc_xref_aliases = gyroctl_api.xref_aliases()
numpydoc_xref_ignore = "all"

html_theme = "alabaster"
html_theme_options = {
    "description": "Adaptive tracking and identification of a MEMS gyroscope",
    "fixed_sidebar": True,
}
html_title = f"gyroctl {release}"
