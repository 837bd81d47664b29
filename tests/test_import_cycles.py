"""scripts/import_cycles.py (issue 20): no cycle, and every function-level import says
what heavy dependency it defers."""

from __future__ import annotations

import importlib.util
import textwrap
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _script():
    spec = importlib.util.spec_from_file_location("import_cycles",
                                                  ROOT / "scripts" / "import_cycles.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_package_passes(capsys):
    assert _script().main([]) == 0
    assert "no cycle" in capsys.readouterr().out


def test_an_uncommented_function_level_import_is_found(tmp_path):
    path = tmp_path / "m.py"
    path.write_text(textwrap.dedent("""\
        import os


        def a():
            # deferred: scipy (0.35 s), for the whole run below
            import scipy.linalg
            from scipy import signal

            import json  # deferred: a same-line comment counts too


        def b():
            import json
            return json


        def c():
            # a comment that is not the mark
            import math
            return math
        """), encoding="utf-8")
    count, missing = _script().undeferred(path)
    assert count == 5
    assert missing == [13, 19]
