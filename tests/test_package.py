"""The package's lazy re-exports (gyroctl/__init__.py) and its __all__ name the same API."""

from __future__ import annotations

import subprocess
import sys

import gyroctl


def test_every_export_has_one_module_and_is_in_all():
    assert set(gyroctl._MODULE_OF) | {"__version__"} == set(gyroctl.__all__)
    for name in gyroctl.__all__:
        assert getattr(gyroctl, name) is not None, name


def test_import_gyroctl_loads_no_heavy_dependency():
    code = ("import sys, gyroctl; print(sorted(m for m in ('control', 'scipy', "
            "'matplotlib', 'numba') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, timeout=120).stdout.strip()
    assert out == "[]"
