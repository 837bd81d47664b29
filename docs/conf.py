"""Sphinx configuration of the gyroctl documentation.

Build (warnings are errors and every cross-reference must resolve, as in CI)::

    sphinx-build -n -W --keep-going -b html docs docs/_build/html

The built site is self-contained: the theme's assets, MathJax (from the
``sphinx-mathjax-offline`` package) and every figure are local files, so
``docs/_build/html`` reads the same without network (``tests/test_docs_offline.py``
checks that no page loads a script, stylesheet or font over http(s)).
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
import gyroctl_gallery  # noqa: E402
import gyroctl_intersphinx  # noqa: E402

import gyroctl  # noqa: E402

project = "gyroctl"
author = "gyroctl developers"
copyright = "gyroctl developers, BSD-3-Clause"
release = gyroctl.__version__
version = ".".join(release.split(".")[:2])

#: The public repository and its issue tracker: the one place they are configured.
#: No public address is published yet, so the default is empty and the pages say
#: so (docs/project.rst) instead of linking to a guessed address; set
#: GYROCTL_REPOSITORY_URL (e.g. https://github.com/<owner>/gyroctl) when building
#: the published docs, and the navigation bar, the project page and the changelog
#: link to it and to <repository>/issues.
repository_url = os.environ.get("GYROCTL_REPOSITORY_URL", "").rstrip("/")
issues_url = f"{repository_url}/issues" if repository_url else ""

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.intersphinx",
    "sphinx.ext.mathjax",
    "sphinx-mathjax-offline",  # MathJax 3 copied into _static/mathjax: math offline
    "sphinx_copybutton",
    "sphinx_gallery.gen_gallery",
    "myst_parser",  # CHANGELOG.md, included in changelog.rst
    "numpydoc",
    "gyroctl_config_reference",  # docs/_ext: the configuration tables, from the schema
    "gyroctl_cli_output",  # docs/_ext: real CLI output, run at build time
    "gyroctl_gallery",  # docs/_ext: the examples gallery's sources, figures, alt texts
    "gyroctl_api",  # docs/_ext: gyroctl.<name> references, the task-grouped reference
    "gyroctl_docs_facts",  # docs/_ext: facts of the code and of measurements, not typed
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
exclude_patterns = ["_build", "_templates", "_inv", "auto_examples/*.ipynb",
                    "auto_examples/*.py", "auto_examples/*.md5", "auto_examples/*.zip",
                    "auto_examples/*.json"]
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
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

# Cross-references: -n (nitpicky) in CI. Every reference to a gyroctl object must
# resolve (docs/_ext/gyroctl_api.py resolves gyroctl.<name> and the short names of
# gyroctl's exports). References to other projects resolve through intersphinx when
# their inventories are in docs/_inv/; without them (the offline default) they
# cannot, and these patterns, one per project, say which names may stay plain
# text. A gyroctl name never matches them: an unresolved gyroctl reference fails.
_EXTERNAL_WITHOUT_INVENTORY = [
    name for name in ("python", "numpy", "scipy", "control")
    if name not in intersphinx_mapping
]
nitpick_ignore_regex = []
if "python" in _EXTERNAL_WITHOUT_INVENTORY:
    nitpick_ignore_regex += [
        # builtins and the standard library
        (r"py:(class|obj|data|exc|func)",
         r"(None|True|False|Ellipsis|NotImplemented|bool|int|float|complex|str|bytes|"
         r"dict|list|tuple|set|frozenset|object|type|callable|Callable|iterable|"
         r"sequence|mapping|optional|default|Any|Self|ValueError|TypeError|"
         r"RuntimeError|KeyError|OSError|Exception|Warning|UserWarning)"),
        (r"py:(class|obj|data|exc|func|mod|meth|attr)",
         r"(collections|typing|pathlib|os|io|sys|concurrent|multiprocessing|argparse|"
         r"dataclasses|enum|numbers|functools|itertools|warnings|tomllib|json|csv|"
         r"datetime|abc|types)(\..*)?"),
        (r"py:class", r"(Path|PathLike|Executor|Future|Iterator|Iterable|Sequence|Mapping)"),
    ]
if "numpy" in _EXTERNAL_WITHOUT_INVENTORY:
    nitpick_ignore_regex += [
        (r"py:(class|obj|data|func|mod|attr|meth)", r"(numpy|np)(\..*)?"),
        (r"py:(class|obj)", r"(ndarray|array|array_like|ArrayLike|NDArray|dtype|"
                            r"float64|Generator|random\..*)"),
    ]
if "scipy" in _EXTERNAL_WITHOUT_INVENTORY:
    nitpick_ignore_regex += [(r"py:(class|obj|data|func|mod|attr|meth)", r"scipy(\..*)?")]
if "control" in _EXTERNAL_WITHOUT_INVENTORY:
    nitpick_ignore_regex += [
        (r"py:(class|obj|data|func|mod|attr|meth)", r"control(\..*)?"),
        (r"py:(class|obj)", r"(StateSpace|NonlinearIOSystem|InterconnectedSystem|"
                            r"TimeResponseData|InputOutputSystem)"),
    ]
# Sphinx splits the annotation ``tuple[complex, ...]`` of a dataclass field at its
# comma; the pieces name nothing, with or without inventories.
nitpick_ignore_regex += [(r"py:class", r"tuple\[complex|\.\.\.\]?")]
# matplotlib has no inventory in docs/_inv at all (gyroctl imports it only to plot).
nitpick_ignore_regex += [
    (r"py:(class|obj|data|func|mod|attr|meth)", r"(matplotlib|mpl)(\..*)?"),
    (r"py:(class|obj)", r"(Figure|Axes)"),
]

# sphinx-gallery: every script of examples/ runs at build time on the arguments
# below (the presets' own 20-time-unit horizon for the paper's figures, shorter
# ones for the studies), and its figures, with captions and alt text, its output
# and a download link for the script appear on one page per example
# (docs/_ext/gyroctl_gallery.py). The whole gallery runs in about two minutes.
sphinx_gallery_conf = gyroctl_gallery.gallery_conf(
    examples=os.path.join(_HERE, "..", "examples"),
    gallery=os.path.join(_HERE, "auto_examples"),
    argv={
        "design_identifying_gains": ["--quick", "--no-conditions", "--t-final", "20"],
        "identification": ["--preset", "benchmark", "--t-final", "100"],
        "least_squares_baseline": ["--preset", "benchmark", "--t-final", "20"],
        "monte_carlo_dask": ["--preset", "benchmark", "--t-final", "1", "--n-runs", "8",
                             "--workers", "2"],
        # Shorter than the defaults (docs/tutorials/operation.rst says so): four test
        # frequencies (not eleven), 1 s of Allan record (not 5 s); one preset over 30
        # time units with one bisection. About 25 s and 35 s (numba compiles each
        # law's sampled loop, about 10 s a law).
        "operation": ["--preset", "benchmark", "--t-final", "100",
                      "--frequencies", "40,400,800,1600", "--allan-t-final", "1000"],
        "sample_time_study": ["--preset", "benchmark", "--t-final", "30", "--refine", "1"],
        "sigma_modification": ["--preset", "benchmark", "--t-final", "100"],
    },
    default_argv=["--preset", "fei2012"],
)

# sphinx-copybutton: copy commands without their prompts.
copybutton_prompt_text = r">>> |\.\.\. |\$ "
copybutton_prompt_is_regexp = True
copybutton_exclude = ".linenos, .gp, .go"

myst_heading_anchors = 2

# sphinx-gallery's configuration holds callables (the per-script command lines,
# the figure scraper), which Sphinx cannot pickle into its environment cache; it
# says so on every build, and the consequence is only that a configuration change
# rebuilds everything.
suppress_warnings = ["config.cache"]

html_theme = "pydata_sphinx_theme"
html_title = f"gyroctl {release}"
html_static_path = ["_theme"]  # the stylesheet below (docs/_static holds figures)
html_css_files = ["gyroctl.css"]
html_context = {"gyroctl_release": release, "default_mode": "light"}
html_theme_options = {
    "show_prev_next": True,
    "navbar_start": ["navbar-logo", "gyroctl-version"],
    "navbar_center": ["navbar-nav"],
    "navbar_end": ["theme-switcher", "navbar-icon-links"],
    "footer_start": ["copyright", "gyroctl-version"],
    "footer_end": ["sphinx-version", "theme-version"],
    "secondary_sidebar_items": ["page-toc"],
    "header_links_before_dropdown": 6,
    "navigation_with_keys": False,
    "icon_links": ([{"name": "Repository", "url": repository_url,
                     "icon": "fa-solid fa-code-branch"},
                    {"name": "Issues", "url": issues_url, "icon": "fa-solid fa-bug"}]
                   if repository_url else []),
    "logo": {"text": "gyroctl"},
}
# The left sidebar lists a section's pages; top-level pages without sub-pages get
# none, so their text has the width.
html_sidebars = {"**": ["sidebar-nav-bs"]}
html_sidebars |= {page: [] for page in (
    "index", "quickstart", "configuration", "cli", "theory", "decisions",
    "identification", "comparison_report", "performance", "reference", "changelog",
    "citing", "project")}
html_show_sourcelink = False
