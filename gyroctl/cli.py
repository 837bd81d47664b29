"""The ``gyroctl`` command line: a thin layer over the library.

Exit codes: 0 success; 1 a design check failed; 2 usage or configuration error;
3 a simulation diverged.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence

from .errors import DivergenceError, GyroctlError

__all__ = ["main", "EXIT_OK", "EXIT_CHECK_FAILED", "EXIT_USAGE", "EXIT_DIVERGED"]

EXIT_OK = 0
EXIT_CHECK_FAILED = 1
EXIT_USAGE = 2
EXIT_DIVERGED = 3


class _UsageError(Exception):
    pass


class _Parser(argparse.ArgumentParser):
    """argparse with a one-line error instead of usage text and ``sys.exit``."""

    def error(self, message: str):  # type: ignore[override]
        raise _UsageError(message)


def _add_scenario_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--preset", default="fei2012",
                   help="shipped preset the config overrides (default: fei2012)")
    p.add_argument("--config", metavar="FILE",
                   help="TOML scenario file; keys it sets override the preset")


def _parser() -> _Parser:
    parser = _Parser(prog="gyroctl", description="Design, check and simulate adaptive "
                     "controllers of a z-axis MEMS vibratory gyroscope (Fei & Yang 2012).")
    from . import __version__
    parser.add_argument("--version", action="version", version=f"gyroctl {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    dc = sub.add_parser("design-check", help="eigenvalues, P, Q and the paper's conditions")
    _add_scenario_options(dc)
    dc.add_argument("--json", action="store_true", help="print one JSON object")

    sm = sub.add_parser("simulate", help="simulate the closed loop(s), write data and figures")
    _add_scenario_options(sm)
    sm.add_argument("--controller", choices=["adaptive", "sliding", "both"], default="both",
                    help="controller(s) to simulate (default: both)")
    sm.add_argument("--t-final", type=float, metavar="T",
                    help="horizon (non-dimensional), overriding [simulation] t_final")
    sm.add_argument("--out", required=True, metavar="DIR", help="output folder")
    sm.add_argument("--no-plots", action="store_true", help="write data and summaries only")
    sm.add_argument("--force", action="store_true", help="overwrite existing outputs")

    pr = sub.add_parser("presets", help="list the shipped presets, or show one as TOML")
    pr.add_argument("action", nargs="?", choices=["list", "show"], default="list")
    pr.add_argument("name", nargs="?", help="preset to show")
    return parser


def _cmd_design_check(args) -> int:
    from .check import check_design
    from .config import load_scenario

    report = check_design(load_scenario(args.preset, args.config))
    if args.json:
        print(json.dumps(report.to_dict(), indent=2))
    else:
        print(report.to_text())
    return EXIT_OK if report.passed else EXIT_CHECK_FAILED


def _cmd_presets(args) -> int:
    from .config import PRESETS, preset_text

    if args.action == "list":
        if args.name is not None:
            raise _UsageError("'presets list' takes no name; use 'presets show NAME'")
        width = max(map(len, PRESETS))
        for name, text in PRESETS.items():
            print(f"{name:<{width}}  {text}")
        return EXIT_OK
    if args.name is None:
        raise _UsageError("'presets show' needs a preset name: " + ", ".join(PRESETS))
    sys.stdout.write(preset_text(args.name))
    return EXIT_OK


class _Progress:
    """A one-line progress display on a terminal (nothing when stderr is not a tty)."""

    def __init__(self, label: str) -> None:
        self.label = label
        self.enabled = sys.stderr.isatty()

    def __call__(self, t: float, t_final: float) -> None:
        if self.enabled:
            pct = 100.0 * t / t_final
            sys.stderr.write(f"\r  {self.label}: {pct:5.1f} %  (t = {t:.4g} / {t_final:.4g})")
            sys.stderr.flush()

    def done(self, seconds: float) -> None:
        if self.enabled:
            sys.stderr.write("\r" + " " * 60 + "\r")
        print(f"  {self.label}: simulated in {seconds:.1f} s", file=sys.stderr)


def _cmd_simulate(args) -> int:
    import math
    from pathlib import Path

    from .check import check_design
    from .config import load_scenario
    from .errors import ParameterError
    from .output import check_writable, write_outputs
    from .simulation import build_closed_loop, run_closed_loop

    if args.t_final is not None and not (math.isfinite(args.t_final) and args.t_final > 0):
        raise ParameterError("--t-final", f"must be a finite number > 0, got {args.t_final}")
    scenario = load_scenario(args.preset, args.config)
    if args.t_final is not None:  # the run's horizon, also for the rho bound's alpha_m, alpha_u
        scenario = scenario.with_overrides({"simulation": {"t_final": args.t_final}})
    controllers = ["adaptive", "sliding"] if args.controller == "both" else [args.controller]
    out = Path(args.out)
    check_writable(out, controllers, not args.no_plots, args.force)
    # Built once, before any long run, so design errors surface first.
    loops = [build_closed_loop(scenario, controller) for controller in controllers]
    report = check_design(scenario)
    for c in report.failed():
        if c.name.startswith(tuple(controllers)) or not c.name.startswith(("adaptive", "sliding")):
            print(f"gyroctl: warning: design check {c.name} FAILED: {c.detail}", file=sys.stderr)
    results = []
    for loop in loops:
        progress = _Progress(loop.controller)
        result = run_closed_loop(loop, progress=progress)
        progress.done(result.wall_time)
        results.append(result)
    written = write_outputs(out, results, plots=not args.no_plots, force=args.force)
    print(f"gyroctl simulate: {scenario.name}, t_final = {results[0].t[-1]:g}")
    header = f"  {'controller':<10} {'rms e (last 10%)':>17} {'omega_z est.':>13} {'truth':>10}"
    print(header)
    for r in results:
        summ = r.summary()
        print(f"  {r.controller:<10} {summ['rms_tracking_error']:>17.4g} "
              f"{summ['final_estimates']['nondimensional']['omega_z']:>13.5g} "
              f"{r.truth.omega_z:>10.5g}")
    print(f"wrote {len(written)} files to {out}/")
    return EXIT_OK


_COMMANDS = {"design-check": _cmd_design_check, "simulate": _cmd_simulate,
             "presets": _cmd_presets}


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line and return its exit code.

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments without the program name (default ``sys.argv[1:]``).

    Returns
    -------
    int
        The exit code (see the module docstring).

    Examples
    --------
    >>> main(["presets"])  # doctest: +ELLIPSIS
    fei2012  ...
    0
    """
    parser = _parser()
    try:
        try:
            args = parser.parse_args(argv)
        except SystemExit as exc:  # --help and --version print and "exit" 0
            return int(exc.code or 0)
        if args.command is None:
            parser.print_help()
            return EXIT_USAGE
        return _COMMANDS[args.command](args)
    except _UsageError as exc:
        print(f"gyroctl: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except DivergenceError as exc:
        print(f"gyroctl: error: {exc}", file=sys.stderr)
        return EXIT_DIVERGED
    except GyroctlError as exc:
        print(f"gyroctl: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("gyroctl: interrupted", file=sys.stderr)
        return 130


def console_main() -> None:  # pragma: no cover - thin wrapper for the console script
    sys.exit(main())
