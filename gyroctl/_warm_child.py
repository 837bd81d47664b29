"""The background process of :func:`gyroctl.warmup.start_background`.

``python -m gyroctl._warm_child [--plugin FILE ...] LAW ...`` compiles each law's kernels
into numba's disk cache by a short compiled run of the ``fei2012`` preset, at a low
priority, and removes the law's lock when done (or failed). It sits above the
simulation layer; :mod:`gyroctl.warmup` only names it.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Sequence

from . import warmup
from .config import load_scenario
from .controllers import load_plugin
from .simulation import build_closed_loop, run_closed_loop


def _compile(laws: Sequence[str], plugins: Sequence[str]) -> None:
    """Compile each law's kernels by a short compiled run of the ``fei2012`` preset."""
    for plugin in plugins:
        load_plugin(plugin)
    scenario = load_scenario("fei2012").with_overrides(
        {"simulation": {"t_final": 0.1, "engine": "compiled"}})
    for law in laws:
        try:
            run_closed_loop(build_closed_loop(scenario, law))
        except Exception:  # noqa: BLE001 - a failed warm-up leaves the cache as it was
            pass
        finally:
            warmup.release(law)


def _main(argv: Sequence[str]) -> int:  # pragma: no cover - the background process
    plugins, laws, rest = [], [], list(argv)
    while rest:
        item = rest.pop(0)
        if item == "--plugin" and rest:
            plugins.append(rest.pop(0))
        else:
            laws.append(item)
    try:
        os.nice(10)
    except (OSError, AttributeError):
        pass
    try:
        _compile(laws, plugins)
    finally:
        for law in laws:
            warmup.release(law)
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(_main(sys.argv[1:]))
