"""Intersphinx for the gyroctl docs, without network access at build time.

The docs build runs where only package registries are reachable, and Sphinx turns
an inventory it cannot fetch into a warning (an error under ``-W``) that no
``suppress_warnings`` category silences. So the build never fetches: a project
enters ``intersphinx_mapping`` only when its inventory is a local file,
``docs/_inv/<name>.inv`` (git-ignored). Without the files the build passes and
references to Python, NumPy, SciPy and python-control are plain text; with them
they are links. Fill ``docs/_inv/`` on a machine with network access with::

    python docs/_ext/gyroctl_intersphinx.py

(``GYROCTL_INTERSPHINX=online`` makes the build fetch missing inventories itself;
a failed fetch is then an error, as it should be where the network is expected.)
"""

from __future__ import annotations

import os
import sys
import urllib.request
from pathlib import Path

import control

INVENTORY_DIR = Path(__file__).resolve().parent.parent / "_inv"

#: Project name -> documentation root, for the installed versions.
TARGETS = {
    "python": f"https://docs.python.org/{sys.version_info.major}.{sys.version_info.minor}/",
    "numpy": "https://numpy.org/doc/stable/",
    "scipy": "https://docs.scipy.org/doc/scipy/",
    "control": f"https://python-control.readthedocs.io/en/{control.__version__}/",
}


def intersphinx_mapping(online: bool | None = None) -> dict[str, tuple[str, str | None]]:
    """The mapping for ``conf.py``: local inventories only, unless ``online``."""
    if online is None:
        online = os.environ.get("GYROCTL_INTERSPHINX") == "online"
    mapping: dict[str, tuple[str, str | None]] = {}
    for name, url in TARGETS.items():
        local = INVENTORY_DIR / f"{name}.inv"
        if local.is_file():
            mapping[name] = (url, str(local))
        elif online:
            mapping[name] = (url, None)
    return mapping


def fetch() -> int:
    """Download every inventory of :data:`TARGETS` into :data:`INVENTORY_DIR`."""
    INVENTORY_DIR.mkdir(exist_ok=True)
    status = 0
    for name, url in TARGETS.items():
        try:
            with urllib.request.urlopen(url + "objects.inv", timeout=30) as response:
                data = response.read()
        except OSError as exc:
            print(f"{name}: cannot fetch {url}objects.inv: {exc}", file=sys.stderr)
            status = 1
            continue
        (INVENTORY_DIR / f"{name}.inv").write_bytes(data)
        print(f"{name}: {len(data)} bytes from {url}objects.inv")
    return status


if __name__ == "__main__":
    sys.exit(fetch())
