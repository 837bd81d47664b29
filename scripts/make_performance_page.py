"""Run ``benchmarks/bench_engines.py`` and save its output for the performance page.

The docs render ``docs/performance/bench_engines.json`` as tables (the
``gyroctl-benchmark`` directive of ``docs/_ext/gyroctl_docs_facts.py``), so the page
shows what the benchmark printed, with the command, the versions, the machine and
its load, and nothing typed by hand. The benchmark takes a few minutes (the
straightforward path is the slow one), so it is not run at docs build time; run it
again after a change that affects speed, on a machine with nothing else running::

    python scripts/make_performance_page.py                 # four cases + Monte Carlo
    python scripts/make_performance_page.py --monte-carlo 0 # the four cases only

The benchmark's own arguments (``--t-final``, ``--hold``, ``--monte-carlo N``,
``--workers``) pass through.
"""

from __future__ import annotations

import argparse
import contextlib
import datetime
import importlib.util
import io
import json
import os
import platform
import re
import sys
from pathlib import Path

from gyroctl.report.machine import cpu_model

ROOT = Path(__file__).resolve().parents[1]
BENCH = ROOT / "benchmarks" / "bench_engines.py"
OUT = ROOT / "docs" / "performance" / "bench_engines.json"

_ROW = re.compile(r"^(?P<case>\w+-\w+)\s+(?P<straight_s>[\d.]+)\s+(?P<default_s>[\d.]+)\s+"
                  r"[\d.]+\s+(?P<straight_rhs>\d+)\s+(?P<default_rhs>\d+)\s+"
                  r"(?P<straight_mb>[\d.]+)\s+(?P<default_mb>[\d.]+)\s+"
                  r"(?P<rel_x>[\d.e+-]+)\s+(?P<rel_k>[\d.e+-]+)\s*$")
_MC = re.compile(r"straightforward (?P<straight_rate>[\d.]+) runs/s \((?P<straight_runs>\d+) "
                 r"runs one after another\), default (?P<default_rate>[\d.]+) runs/s "
                 r"\((?P<runs>\d+) runs, (?P<workers>\d+) processes\)")


def parse(text: str) -> dict:
    """The cases and the Monte Carlo line of the benchmark's printed output."""
    cases = []
    for line in text.splitlines():
        m = _ROW.match(line.strip())
        if m:
            row = {k: (v if k == "case" else float(v)) for k, v in m.groupdict().items()}
            row["straight_rhs"], row["default_rhs"] = (int(row["straight_rhs"]),
                                                       int(row["default_rhs"]))
            cases.append(row)
    if not cases:
        raise ValueError("no case rows in the benchmark's output:\n" + text)
    out: dict = {"cases": cases}
    m = _MC.search(text)
    if m:
        mc = m.groupdict()
        out["monte_carlo"] = {"straight_rate": float(mc["straight_rate"]),
                              "default_rate": float(mc["default_rate"]),
                              "straight_runs": int(mc["straight_runs"]),
                              "runs": int(mc["runs"]), "workers": int(mc["workers"])}
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--t-final", type=float, default=20.0)
    p.add_argument("--hold", type=float, default=0.1)
    p.add_argument("--monte-carlo", type=int, default=64, metavar="N")
    p.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    p.add_argument("--out", type=Path, default=OUT)
    args = p.parse_args(argv)
    bench_argv = ["--t-final", f"{args.t_final:g}", "--hold", f"{args.hold:g}",
                  "--workers", str(args.workers)]
    if args.monte_carlo:
        bench_argv += ["--monte-carlo", str(args.monte_carlo)]

    # An importable module (not exec'd from a path): the Monte Carlo's spawned
    # workers unpickle its task function by module name, with the parent's sys.path.
    sys.path.insert(0, str(BENCH.parent))
    bench = importlib.import_module(BENCH.stem)

    import control
    import numpy
    import scipy

    import gyroctl

    load_before = os.getloadavg()[0]
    started = datetime.datetime.now(datetime.timezone.utc)
    buffer = io.StringIO()
    with contextlib.redirect_stdout(buffer):
        status = bench.main(bench_argv)
    text = buffer.getvalue()
    sys.stdout.write(text)
    if status:
        return status
    data = parse(text)
    data.update({
        "command": " ".join(["python benchmarks/bench_engines.py", *bench_argv]),
        "t_final": args.t_final,
        "hold": args.hold,
        "output": text,
        "environment": {
            "date": started.strftime("%Y-%m-%d %H:%M UTC"),
            "gyroctl": gyroctl.__version__, "control": control.__version__,
            "numpy": numpy.__version__, "scipy": scipy.__version__,
            "python": platform.python_version(),
            "cpus": os.cpu_count(), "cpu_model": cpu_model(),
            "load_before": load_before, "load_after": os.getloadavg()[0],
        },
    })
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(data, indent=1) + "\n", encoding="utf-8")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
