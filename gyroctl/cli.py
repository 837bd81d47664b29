"""The ``gyroctl`` command line: a thin layer over the library.

Exit codes: 0 success; 1 a design check failed; 2 usage or configuration error, or
a law's own code raised (naming the law); 3 a simulation diverged (a law's NaN or inf
included) or could not be completed within its work budget (``simulate``; the
studies record a diverged or failed run in their tables, warn, and exit 0); 4 an
internal error (a bug: please report it; the traceback is printed with ``--debug``);
130 interrupted by Ctrl-C, 143 by SIGTERM.
"""

from __future__ import annotations

import argparse
import shlex
import signal
import sys
import threading
import time
import traceback
import warnings
from collections.abc import Sequence
from pathlib import Path

from .errors import (
    DivergenceError,
    GyroctlError,
    HorizonError,
    LawError,
    ParameterError,
    WorkBudgetError,
)

__all__ = ["main", "EXIT_OK", "EXIT_CHECK_FAILED", "EXIT_USAGE", "EXIT_DIVERGED",
           "EXIT_INTERNAL"]

EXIT_OK = 0
EXIT_CHECK_FAILED = 1
EXIT_USAGE = 2
EXIT_DIVERGED = 3
EXIT_INTERNAL = 4

# gyroctl.studies.conditions.CONDITIONS, spelled out so that --help does not import the library
# (tests/test_compare_cli.py checks that they agree).
_CONDITIONS = ("nominal", "uncertain", "disturbed", "both")


class _UsageError(Exception):
    pass


class _Parser(argparse.ArgumentParser):
    """argparse with a one-line error instead of usage text and ``sys.exit``."""

    def error(self, message: str):  # type: ignore[override]
        if message.startswith("unrecognized arguments:"):
            given = [a.partition("=")[0] for a in message.split(":", 1)[1].split()]
            misplaced = [o for o in _GLOBAL_OPTIONS if o in given]
            if misplaced:  # a global option after the command: say where it goes
                message += (f" ({' and '.join(misplaced)} go{'es' * (len(misplaced) == 1)} "
                            "before the command: gyroctl --plugin FILE COMMAND ...)")
        raise _UsageError(message)


# Options of gyroctl itself, given before the command.
_GLOBAL_OPTIONS = ("--plugin", "--debug")


def _add_scenario_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--preset", default="fei2012",
                   help="shipped preset the config overrides (default: fei2012)")
    p.add_argument("--config", metavar="FILE",
                   help="TOML scenario file; keys it sets override the preset")


# The options several commands share, each declared once (in each command's order).
_LAWS_HELP = ("identification law(s): a registered name, a comma-separated list, 'all' "
              "(default) or 'both' (the paper's two); see 'gyroctl controllers'")


def _add_controller_option(p: argparse.ArgumentParser,
                           text: str = "identification law(s) (default: all registered laws)"
                           ) -> None:
    p.add_argument("--controller", default="all", metavar="NAMES", help=text)


def _add_t_final_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--t-final", type=float, metavar="T",
                   help="horizon (non-dimensional), overriding [simulation] t_final")


def _add_out_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", required=True, metavar="DIR", help="output folder")


def _add_force_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--force", action="store_true", help="overwrite existing outputs")


def _add_workers_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--workers", metavar="W",
                   help="worker processes (default: one per CPU, at most one per CPU and "
                   "per run; 1 runs in this process)")


def _add_scheduler_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="run on a Dask cluster: the scheduler's address (tcp://HOST:8786)")


def _add_operation_options(p: argparse.ArgumentParser) -> None:
    """The options ``bandwidth`` and ``allan`` share (after their own)."""
    _add_controller_option(p)
    p.add_argument("--engine", default="compiled", choices=("compiled", "fused",
                                                             "interconnect", "scenario"),
                   help="engine of the runs (default: compiled; 'scenario': its own)")
    _add_workers_option(p)
    _add_out_option(p)
    _add_force_option(p)


class _VersionAction(argparse.Action):
    """``--version``, the version read only when asked: the package metadata it comes
    from costs 40-90 ms of start-up (importlib.metadata) that no other command needs."""

    def __init__(self, option_strings, dest=argparse.SUPPRESS, **kwargs):
        super().__init__(option_strings, dest, nargs=0, default=argparse.SUPPRESS,
                         help="show program's version number and exit")

    def __call__(self, parser, namespace, values, option_string=None):
        from . import __version__  # deferred: importlib.metadata (see the docstring)

        parser._print_message(f"gyroctl {__version__}\n", sys.stdout)
        parser.exit()


def _parser() -> _Parser:
    parser = _Parser(prog="gyroctl", description="Design, check and simulate adaptive "
                     "controllers of a z-axis MEMS vibratory gyroscope (Fei & Yang 2012).")
    parser.add_argument("--version", action=_VersionAction)
    parser.add_argument("--plugin", action="append", default=[], metavar="FILE",
                        help="a Python file that registers identification laws "
                        "(gyroctl.register_controller); may be repeated")
    parser.add_argument("--debug", action="store_true",
                        help="show the traceback of an internal error, and library warnings")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    dc = sub.add_parser("design-check", help="eigenvalues, P, Q and the paper's conditions")
    _add_scenario_options(dc)
    dc.add_argument("--json", action="store_true", help="print one JSON object")
    _add_controller_option(dc, "the laws to design and check (default: all registered laws)")

    sm = sub.add_parser("simulate", help="simulate the closed loop(s), write data and figures")
    _add_scenario_options(sm)
    _add_controller_option(sm, _LAWS_HELP)
    _add_t_final_option(sm)
    _add_out_option(sm)
    sm.add_argument("--no-plots", action="store_true", help="write data and summaries only")
    _add_force_option(sm)

    cp = sub.add_parser("compare", help="the identification laws under the paper's four "
                        "conditions, tabulated with a least-squares baseline")
    _add_scenario_options(cp)
    _add_controller_option(cp, _LAWS_HELP)
    cp.add_argument("--scenarios", default=",".join(_CONDITIONS), metavar="LIST",
                    help="comma-separated conditions from " + ", ".join(_CONDITIONS)
                    + " (default: all four)")
    _add_t_final_option(cp)
    _add_out_option(cp)
    cp.add_argument("--no-plots", action="store_true", help="write the tables only")
    _add_force_option(cp)
    _add_scheduler_option(cp)
    cp.add_argument("--json", action="store_true",
                    help="print the JSON of comparison.json instead of the table")

    mc = sub.add_parser("monte-carlo", help="seeded Monte Carlo runs of the controllers, "
                        "summarised (median, 5th and 95th percentiles)")
    _add_scenario_options(mc)
    _add_controller_option(mc, _LAWS_HELP)
    mc.add_argument("--runs", default="32", metavar="N",
                    help="runs per controller (default: 32)")
    mc.add_argument("--seed", default="0", metavar="S",
                    help="seed of the study (default: 0)")
    mc.add_argument("--vary", choices=["both", "uncertainty", "disturbance"], default="both",
                    help="what is redrawn per run (default: both)")
    _add_workers_option(mc)
    _add_scheduler_option(mc)
    _add_t_final_option(mc)
    _add_out_option(mc)
    _add_force_option(mc)

    bw = sub.add_parser("bandwidth", help="the rate bandwidth of each law: its estimate's "
                        "response to a sinusoidal rate, a Bode plot and the -3 dB frequency")
    _add_scenario_options(bw)
    bw.add_argument("--frequencies", metavar="F1,F2,...",
                    help="test frequencies in Hz (default: 0.01 to 3 times the drive "
                    "frequency)")
    bw.add_argument("--amplitude", type=float, metavar="RAD_S",
                    help="amplitude of the test sine in rad/s (default: 5 %% of omega_z)")
    bw.add_argument("--condition", default="nominal", choices=_CONDITIONS,
                    help="condition of the runs (default: nominal)")
    _add_operation_options(bw)

    al = sub.add_parser("allan", help="the Allan deviation of each law's rate estimate in "
                        "a long noisy run: angle random walk and bias instability")
    _add_scenario_options(al)
    al.add_argument("--conditions", default="physical", choices=("physical", "paper"),
                    help="physical (default): the thermomechanical force at 300 K, the "
                    "sampled controller, no paper disturbance, nominal plant, to tau = 100 s; "
                    "paper: the scenario as configured (its held disturbance), 5000 units")
    al.add_argument("--quick", action="store_true",
                    help="physical conditions to tau = 1 s only (CI and docs)")
    al.add_argument("--sample-time", type=float, metavar="TS",
                    help="the controller's sample time in time units under physical "
                    "conditions (default: the scenario's, else 0.0015)")
    al.add_argument("--temperature", type=float, metavar="K",
                    help="temperature under physical conditions (default: the scenario's, "
                    "else 300 K)")
    al.add_argument("--t-final", type=float, metavar="T",
                    help="horizon in time units (default: physical 401400, tau = 100 s at "
                    "w0 = 1000 rad/s; --quick 5004; paper 5000)")
    al.add_argument("--transient", type=float, metavar="T0",
                    help="time units left out at the start (default: physical 1000; paper "
                    "10 %% of the horizon)")
    _add_operation_options(al)

    ds = sub.add_parser("datasheet", help="the gyroscope's datasheet under its own noise "
                        "(300 K, pick-off noise, a digital controller): range, scale factor, "
                        "bias, bandwidth, ARW, bias instability, noise density, turn-on, force")
    _add_scenario_options(ds)
    _add_controller_option(ds)
    ds.add_argument("--quick", action="store_true",
                    help="fewer rates and shorter runs (CI, docs: about a minute)")
    _add_workers_option(ds)
    _add_scheduler_option(ds)
    _add_out_option(ds)
    _add_force_option(ds)

    sub.add_parser("controllers", help="list the registered identification laws")

    pr = sub.add_parser("presets", help="list the shipped presets, or show one as TOML")
    pr.add_argument("action", nargs="?", choices=["list", "show"], default="list")
    pr.add_argument("name", nargs="?", help="preset to show")
    return parser


def _cmd_design_check(args) -> int:
    # deferred: numpy (0.15 s) and the core; gyroctl --help loads neither
    from ._checks import json_text
    from .check import check_design
    from .config import load_scenario
    from .report.check import design_text

    scenario = load_scenario(args.preset, args.config)
    report = check_design(scenario, _law_names(args))
    if args.json:
        print(json_text(report.to_dict()))  # non-finite numbers as null, flagged
    else:
        print(design_text(report))
    return EXIT_OK if report.passed else EXIT_CHECK_FAILED


def _cmd_presets(args) -> int:
    # deferred: numpy (0.15 s) and the core; gyroctl --help loads neither
    from .config import PRESETS, shown_preset

    if args.action == "list":
        if args.name is not None:
            raise _UsageError("'presets list' takes no name; use 'presets show NAME'")
        width = max(map(len, PRESETS))
        for name, text in PRESETS.items():
            print(f"{name:<{width}}  {text}")
        return EXIT_OK
    if args.name is None:
        raise _UsageError("'presets show' needs a preset name: " + ", ".join(PRESETS))
    sys.stdout.write(shown_preset(args.name))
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


def _check_t_final(args) -> None:
    # deferred: numpy (0.15 s) and the core; gyroctl --help loads neither
    from ._checks import horizon

    if args.t_final is not None:
        horizon("--t-final", args.t_final)


def _out(args):
    if args.out.strip() == "":  # Path("") is the current folder: never meant
        raise ParameterError("--out", "an empty folder name; give the output folder")
    return Path(args.out)


def _study_out(args, files):
    """``--out``, checked for the study's files ``files(out)`` before any run, and the
    laws of ``--controller``."""
    # deferred: scipy.integrate (0.6 s) and numpy, through gyroctl.simulation
    from .report.studies import check_outputs

    out = _out(args)
    check_outputs(out, files(out), args.force)
    return out, _law_names(args)


def _study_done(text: str, runs: int, start: float, written, out) -> int:
    """Print a study's table, then its runs, their time since ``start`` and what it wrote."""
    sys.stdout.write(text)
    print(f"{runs} runs in {time.perf_counter() - start:.1f} s; wrote {len(written)} files to "
          f"{out}/")
    return EXIT_OK


def _scenario(args):
    # deferred: numpy (0.15 s) and the core; gyroctl --help loads neither
    from .config import load_scenario

    if args.t_final is None:
        return load_scenario(args.preset, args.config)
    # The run's horizon (also for the rho bound's alpha_m, alpha_u), merged before the
    # checks: every limit that depends on it judges the horizon that runs.
    try:
        return load_scenario(args.preset, args.config,
                             overrides={"simulation": {"t_final": args.t_final}})
    except ParameterError as exc:
        raise _horizon_blame(exc, "--t-final", f"{args.t_final:g}") from None


def _horizon_blame(exc, option: str, value: str):
    """``exc`` naming ``option`` too when the horizon ``option`` set broke the limit."""
    if exc.field == "simulation.t_final":  # the horizon's own range
        return ParameterError(option, exc.message)
    if isinstance(exc, HorizonError):
        return ParameterError(option, f"{value} with {exc.field}: {exc.message}")
    return exc


def _cmd_simulate(args) -> int:
    # deferred: scipy.integrate (0.6 s) and numpy, through gyroctl.simulation
    from .blocks import NumericalJacobianWarning
    from .check import check_design
    from .compiled import NotCompiledWarning
    from .report.files import FiguresAhead, check_writable, write_outputs
    from .simulation import build_closed_loop, long_run_warning, run_closed_loop
    from .warmup import overlapped, pending

    _check_t_final(args)
    scenario = _scenario(args)
    controllers = list(_law_names(args))
    out = _out(args)
    check_writable(out, controllers, not args.no_plots, args.force)
    # Built once, before any long run, so design errors surface first. A law compiled
    # now compiles in a forked child while this process goes on (warmup.overlapped):
    # the laws are built last first, so that such a child starts before the earlier
    # laws' designs (python-control's import among them), and run with the laws whose
    # compile is still under way last; the outputs keep the order of --controller.
    with overlapped():
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", NumericalJacobianWarning)
            warnings.simplefilter("always", NotCompiledWarning)
            loops = _build_last_first(scenario, controllers, build_closed_loop)
        for w in caught:
            if issubclass(w.category, (NumericalJacobianWarning, NotCompiledWarning)):
                print(f"gyroctl: note: {w.message}", file=sys.stderr)
            else:
                warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
        for c in check_design(scenario, controllers).failed():
            print(f"gyroctl: warning: design check {c.name} FAILED: {c.detail}",
                  file=sys.stderr)
        warned = _judge_work(args, scenario, len(loops))
        order = sorted(range(len(loops)), key=lambda i: pending(loops[i].controller))
        results, ahead = [None] * len(loops), []
        try:
            for n, i in enumerate(order):
                loop = loops[i]
                long_run = None if warned else long_run_warning(loop)
                if long_run:
                    _warn(long_run)
                progress = _Progress(loop.controller)
                result = run_closed_loop(loop, progress=progress)
                progress.done(result.wall_time)
                results[i] = result
                if not args.no_plots and n + 1 < len(loops):  # drawn while the next runs
                    ahead.append(FiguresAhead(result))
            written = write_outputs(out, results, plots=not args.no_plots,
                                    force=args.force, ahead=ahead)
        finally:
            for figures in ahead:
                figures.discard()
    print(f"gyroctl simulate: {scenario.name}, t_final = {results[0].t[-1]:g}")
    header = f"  {'controller':<10} {'rms e (last 10%)':>17} {'omega_z est.':>13} {'truth':>10}"
    print(header)
    for r in results:
        summ = r.summary()
        print(f"  {r.controller:<10} {summ['rms_tracking_error']:>17.4g} "
              f"{summ['final_estimates']['nondimensional']['omega_z']:>13.5g} "
              f"{summ['omega_z_true_final']:>10.5g}")  # at the end, as the estimate
    print(f"wrote {len(written)} files to {out}/")
    return EXIT_OK


def _build_last_first(scenario, controllers, build) -> list:
    """``build(scenario, law)`` of each law, the last first; in the order of ``controllers``.

    Every law is built; where several fail, the error raised is the first law's.
    """
    loops, failed = {}, {}
    for i in reversed(range(len(controllers))):
        try:
            loops[i] = build(scenario, controllers[i])
        except Exception as exc:  # noqa: BLE001 - raised below, the first law's first
            failed[i] = exc
    if failed:
        raise failed[min(failed)]
    return [loops[i] for i in range(len(controllers))]


class _StudyProgress:
    """One progress line on a terminal for a study's many runs (nothing off a tty)."""

    def __init__(self, label: str) -> None:
        self.label = label
        self.enabled = sys.stderr.isatty()
        self.shown = False

    def show(self, text: str) -> None:
        if self.enabled:
            sys.stderr.write(f"\r  {self.label}: {text:<60}")
            sys.stderr.flush()
            self.shown = True

    def clear(self) -> None:
        if self.shown:
            sys.stderr.write("\r" + " " * (len(self.label) + 64) + "\r")
            sys.stderr.flush()
            self.shown = False


def _warn(message: str) -> None:
    print(f"gyroctl: warning: {message}", file=sys.stderr)


def _judge_work(args, scenario, runs: int, count_option: str | None = None) -> bool:
    """Warn of (True) or refuse a command's ``runs`` runs of ``scenario`` up front.

    The refusal names ``--t-final`` when given, else ``count_option`` (``--runs``) when
    the count alone takes the work past the ceiling, else the key that drives a run.
    """
    # deferred: scipy.integrate (0.6 s) and numpy, through gyroctl.simulation
    from .simulation import WORK_CEILING, check_work, work_estimate

    steps, key = work_estimate(scenario)
    field = "--t-final" if args.t_final is not None else key
    if count_option is not None and steps * runs > WORK_CEILING >= steps * len(
            _law_names(args)):
        field = count_option
    message = check_work(field, steps * runs, f"{runs} run(s) of "
                         f"{scenario.simulation.t_final:g} time units")
    if message:
        _warn(message)
    return message is not None


def _law_names(args) -> tuple[str, ...]:
    """The laws ``--controller`` names (``all``, one name or a comma-separated list)."""
    # deferred: numpy (0.15 s) and the core; gyroctl --help loads neither
    from .controllers import resolve_controllers

    return resolve_controllers(args.controller, "--controller")


def _work_check(option: str):
    """The studies' ``work`` callback: warn of or refuse their runs, naming ``option``."""
    # deferred: scipy.integrate (0.6 s) and numpy, through gyroctl.simulation
    from .simulation import check_work

    def judge(steps: float, what: str) -> None:
        message = check_work(option, steps, what)
        if message:
            _warn(message)
    return judge


def _warn_long_runs(scenario, controllers) -> None:
    """The up-front warning of a very long run, for a study's nominal loops."""
    # deferred: scipy.integrate (0.6 s) and numpy, through gyroctl.simulation
    from .simulation import build_closed_loop, long_run_warning

    for c in controllers:
        try:
            message = long_run_warning(build_closed_loop(scenario, c))
        except GyroctlError:  # the study itself reports design errors
            continue
        if message:
            _warn(message)


def _report_warnings(caught) -> None:
    """gyroctl's own warnings (low excitation; a law not compiled, as a note) as one-line
    CLI messages.

    Warnings of numpy, scipy and python-control are shown with ``--debug`` only.
    """
    # deferred: numpy (0.15 s) and the core; gyroctl --help loads neither
    from .compiled import NotCompiledWarning
    from .metrics import LowExcitationWarning

    for w in caught:
        if issubclass(w.category, NotCompiledWarning):  # the engine the runs had
            print(f"gyroctl: note: {w.message}", file=sys.stderr)
        elif issubclass(w.category, LowExcitationWarning) or _DEBUG[0]:
            _warn(str(w.message))


def _cmd_compare(args) -> int:
    # deferred: scipy.integrate (0.6 s) and numpy, through gyroctl.simulation
    from .report.studies import comparison_files, comparison_text, write_comparison
    from .studies.compare import compare
    from .studies.conditions import CONDITIONS, parse_conditions

    _check_t_final(args)
    conditions = parse_conditions(args.scenarios, "--scenarios")
    scenario = _scenario(args)
    # Every condition's files, as write_comparison checks: a figure left by a study of
    # other conditions must stop us before the runs, not after.
    out, controllers = _study_out(
        args, lambda out: comparison_files(out, CONDITIONS, plots=True))
    if not _judge_work(args, scenario, len(conditions) * len(controllers)):
        _warn_long_runs(scenario, controllers)
    progress = _StudyProgress("compare")
    runs = [(c, k) for c in conditions for k in controllers]

    def report(done: float, total: float) -> None:
        T = total / len(runs)
        i = min(int(done // T), len(runs) - 1)
        progress.show(f"{runs[i][0]}/{runs[i][1]} {100.0 * (done - i * T) / T:5.1f} %  "
                      f"(run {i + 1} of {len(runs)})")

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            with _study_executor(args.scheduler) as executor:
                comparison = compare(scenario, conditions, controllers=controllers,
                                     progress=report, executor=executor)
        finally:
            progress.clear()
    _report_warnings(caught)
    for (condition, controller), message in comparison.divergences.items():
        _warn(f"{condition}/{controller}: {message}; recorded as diverged in the table")
    for (condition, controller), message in comparison.failures.items():
        _warn(f"{condition}/{controller}: {message}; recorded as failed in the table")
    written = write_comparison(out, comparison, scenario, plots=not args.no_plots,
                               force=args.force)
    if args.json:
        sys.stdout.write(comparison.to_json())
    else:
        sys.stdout.write(comparison_text(comparison))
        print(f"wrote {len(written)} files to {out}/")
    return EXIT_OK


def _cmd_monte_carlo(args) -> int:
    # deferred: scipy.integrate (0.6 s) and numpy, through gyroctl.simulation
    from .report.studies import (
        monte_carlo_files,
        monte_carlo_text,
        write_monte_carlo,
    )
    from .studies.montecarlo import monte_carlo

    _check_t_final(args)
    args.runs, args.seed = _runs_and_seed(args.runs, args.seed)
    args.workers = _workers(args.workers)
    scenario = _scenario(args)
    out, controllers = _study_out(args, monte_carlo_files)
    if not _judge_work(args, scenario, args.runs * len(controllers), "--runs"):
        _warn_long_runs(scenario, controllers)
    progress = _StudyProgress("monte-carlo")
    _refuse_workers_with_scheduler(args.workers, args.scheduler)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            # One worker: the runs go in this process, without starting a pool.
            with _study_executor(args.scheduler) as executor:
                mc = monte_carlo(
                    scenario, controllers, args.runs, seed=args.seed,
                    uncertainty=args.vary in ("both", "uncertainty"),
                    disturbance=args.vary in ("both", "disturbance"), executor=executor,
                    max_workers=args.workers,
                    progress=lambda done, total: progress.show(f"{done} / {total} runs"))
        except ParameterError as exc:
            hint = _redraw_hint(exc)
            if hint is exc:
                raise
            raise hint from None
        finally:
            progress.clear()
    _report_warnings(caught)
    for c in mc.controllers:
        n = mc.summary[c]["n_diverged"]
        if n:
            _warn(f"{n} of {mc.n_runs} runs of the {c} controller diverged; recorded in the "
                  "runs table, left out of the statistics")
        failed = [r["failure"] for r in mc.runs if r["controller"] == c and r["failure"]]
        if failed:
            _warn(f"{len(failed)} of {mc.n_runs} runs of the {c} controller failed (the "
                  f"first: {failed[0]}); recorded in the runs table, left out of the "
                  "statistics")
    written = write_monte_carlo(out, mc, scenario, force=args.force)
    sys.stdout.write(monte_carlo_text(mc))
    print(f"wrote {len(written)} files to {out}/")
    return EXIT_OK


def _runs_and_seed(runs: str, seed: str) -> tuple[int, int]:
    """``--runs`` and ``--seed`` of ``monte-carlo``, read here rather than by argparse's
    ``int()``: the house message, never an ``OverflowError``."""
    # deferred: scipy.integrate (0.6 s) and numpy, through gyroctl.simulation
    from ._checks import integer_text
    from .studies.montecarlo import MAX_RUNS

    runs_n, seed_n = integer_text("--runs", runs), integer_text("--seed", seed)
    if runs_n < 1:
        raise ParameterError("--runs", f"must be an integer >= 1, got {runs_n}")
    if seed_n < 0:
        raise ParameterError("--seed", f"must be an integer >= 0, got {seed_n}")
    if runs_n > MAX_RUNS:
        raise ParameterError("--runs", f"at most {MAX_RUNS:,} runs per controller, got "
                             f"{runs_n}")
    return runs_n, seed_n


def _redraw_hint(exc):
    """A Monte Carlo study's refusal to redraw a source, with the option that avoids it."""
    if exc.field == "disturbance.matched_std":
        return ParameterError(exc.field, "the scenario is undisturbed, so there is nothing "
                              "to redraw; set one in the config or use --vary uncertainty")
    if exc.field == "uncertainty.fraction":
        return ParameterError(exc.field, "is 0, so every drawn plant is the nominal one; "
                              "set one in the config or use --vary disturbance")
    return exc


def _frequencies(text: str | None) -> list[float] | None:
    if text is None:
        return None
    try:
        values = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise ParameterError("--frequencies", f"expected comma-separated numbers (Hz), got "
                             f"{text!r}") from None
    if not values:
        raise ParameterError("--frequencies", "no frequency given")
    return values


def _cmd_bandwidth(args) -> int:
    # deferred: scipy.integrate (0.6 s) and numpy, through gyroctl.simulation
    from .report.operation import bandwidth_files, bandwidth_text, write_bandwidth
    from .studies.operation import rate_bandwidth

    workers = _workers(args.workers)
    scenario = _scenario_only(args)
    out, controllers = _study_out(args, bandwidth_files)
    progress = _StudyProgress("bandwidth")
    start = time.perf_counter()
    try:
        study = rate_bandwidth(
            scenario, controllers, frequencies_hz=_frequencies(args.frequencies),
            amplitude_rad_s=args.amplitude, condition=args.condition,
            engine=None if args.engine == "scenario" else args.engine,
            workers=workers, work=_work_check("--frequencies"),
            progress=lambda done, total: progress.show(f"{done} / {total} runs"))
    except ParameterError as exc:
        exc = _as_option(exc, {"frequencies_hz": "--frequencies", "rate.frequency":
                               "--frequencies", "amplitude_rad_s": "--amplitude",
                               "rate.amplitude": "--amplitude"})
        raise _horizon_blame(exc, "--frequencies", args.frequencies or "(the default)") \
            from None
    finally:
        progress.clear()
    written = write_bandwidth(out, study, force=args.force)
    return _study_done(bandwidth_text(study), len(controllers) * len(study.frequencies_hz),
                       start, written, out)


def _cmd_allan(args) -> int:
    # deferred: scipy.integrate (0.6 s) and numpy, through gyroctl.simulation
    from ._checks import horizon
    from .allan import (
        PHYSICAL_TAU_MAX_S,
        PHYSICAL_TRANSIENT,
        QUICK_TAU_MAX_S,
        physical_horizon,
        physical_overrides,
    )
    from .config import load_scenario, scenario_data
    from .report.operation import allan_files, allan_text, write_allan
    from .studies.operation import DEFAULT_ALLAN_T_FINAL, allan_study, horizon_overrides

    if args.t_final is not None:
        horizon("--t-final", args.t_final)
    physical = args.conditions == "physical" or args.quick
    if args.conditions == "paper" and (args.quick or args.sample_time is not None
                                       or args.temperature is not None):
        raise ParameterError("--conditions", "--quick, --sample-time and --temperature set "
                             "the physical conditions; drop them with --conditions paper")
    workers = _workers(args.workers)
    data, _ = scenario_data(args.preset, args.config)
    transient = args.transient
    T = DEFAULT_ALLAN_T_FINAL if args.t_final is None else args.t_final
    if physical:
        w0 = load_scenario(args.preset, args.config).plant.w0
        if transient is None:  # converged from the start: 1 s, or 10 % of a short horizon
            transient = PHYSICAL_TRANSIENT if args.t_final is None else min(
                PHYSICAL_TRANSIENT, 0.1 * args.t_final)
        if args.t_final is None:
            T = physical_horizon(w0, QUICK_TAU_MAX_S if args.quick else PHYSICAL_TAU_MAX_S,
                                 transient)
    # Loaded on the study's horizon, so that every limit that depends on it judges the
    # horizon that runs (not the file's t_final, which allan does not run).
    shown = "(the default)" if args.t_final is None else f"{args.t_final:g}"
    # The keys an option set: a limit a key breaks names the option the user typed.
    typed = {"temperature": "--temperature", "sample_time": "--sample-time",
             "t_final": "--t-final", "transient": "--transient"}
    if args.temperature is not None:
        typed["disturbance.temperature"] = "--temperature"
        if args.temperature == 0.0:  # no noise left under the physical conditions
            typed["disturbance"] = "--temperature"
    if args.sample_time is not None:
        typed |= {"controller.sample_time": "--sample-time",
                  "sensing.sample_time": "--sample-time"}
    try:
        overrides = horizon_overrides(data, T)
        if physical:  # the physical conditions over the configured scenario
            extra = physical_overrides(load_scenario(args.preset, args.config),
                                       temperature=args.temperature,
                                       sample_time=args.sample_time)
            for section, keys in extra.items():
                overrides[section] = {**overrides.get(section, {}), **keys}
        scenario = load_scenario(args.preset, args.config, overrides=overrides or None)
    except ParameterError as exc:
        raise _horizon_blame(_as_option(exc, typed), "--t-final", shown) from None
    out, controllers = _study_out(args, allan_files)
    progress = _StudyProgress("allan")
    start = time.perf_counter()
    try:
        study = allan_study(scenario, controllers, t_final=T,
                            transient=transient,
                            engine=None if args.engine == "scenario" else args.engine,
                            workers=workers, work=_work_check("--t-final"),
                            progress=lambda done, total: progress.show(
                                f"{done} / {total} laws"))
    except ParameterError as exc:
        raise _horizon_blame(_as_option(exc, typed), "--t-final", shown) from None
    finally:
        progress.clear()
    written = write_allan(out, study, force=args.force)
    return _study_done(allan_text(study), len(controllers), start, written, out)


def _cmd_datasheet(args) -> int:
    # deferred: scipy.integrate (0.6 s) and numpy, through gyroctl.simulation
    from .report.datasheet import datasheet_files, datasheet_text, write_datasheet
    from .simulation import check_work
    from .studies.datasheet import datasheet

    workers = _workers(args.workers)
    _refuse_workers_with_scheduler(workers, args.scheduler)
    scenario = _scenario_only(args)
    out, controllers = _study_out(args, datasheet_files)
    progress = _StudyProgress("datasheet")
    command = " ".join(["gyroctl", *(f"--plugin {shlex.quote(p)}" for p in args.plugin),
                        "datasheet", "--preset", shlex.quote(args.preset),
                        *(["--config", shlex.quote(args.config)] if args.config else []),
                        *(["--controller", shlex.quote(args.controller)]
                          if args.controller != "all" else []),
                        *(["--quick"] if args.quick else []), "--out", shlex.quote(args.out)])
    start = time.perf_counter()
    try:
        with _study_executor(args.scheduler) as executor:
            # The sampled runs' sample count is what drives the work: refused beyond the
            # ceiling, naming it; no warning (every datasheet is millions of samples).
            sheet = datasheet(scenario, controllers, quick=args.quick, workers=workers,
                              executor=executor, work=lambda steps, what: check_work(
                                  "controller.sample_time", steps, what),
                              progress=lambda done, total: progress.show(
                                  f"{done} / {total} runs"))
    except ParameterError as exc:
        raise _as_option(exc, {}) from None
    finally:
        progress.clear()
    written = write_datasheet(out, sheet, command=command, force=args.force)
    sys.stdout.write(datasheet_text(sheet))
    print(f"measured in {time.perf_counter() - start:.1f} s; wrote {len(written)} files to "
          f"{out}/")
    return EXIT_OK


def _as_option(exc, names: dict[str, str]):
    """``exc`` naming the option that set its argument (``--workers`` and ``names``)."""
    option = {"workers": "--workers", **names}.get(exc.field)
    return exc if option is None else ParameterError(option, exc.message)


def _scenario_only(args):
    # deferred: numpy (0.15 s) and the core; gyroctl --help loads neither
    from .config import load_scenario

    return load_scenario(args.preset, args.config)


def _refuse_workers_with_scheduler(workers: int | None, scheduler: str | None) -> None:
    """``--workers`` sizes the local pool: it has no meaning with ``--scheduler``."""
    if scheduler is not None and workers is not None:
        raise ParameterError("--workers", "sizes the local process pool; with --scheduler "
                             "the cluster's workers run the study")


def _study_executor(address):
    """The Dask cluster's executor for ``--scheduler ADDRESS`` (none without it)."""
    # deferred: scipy.integrate (0.6 s) and numpy, through gyroctl.simulation
    from .studies.runner import study_executor

    return study_executor(address)


def _cmd_controllers(args) -> int:
    # deferred: numpy (0.15 s) and the core; gyroctl --help loads neither
    from .controllers import controller_names, get_controller

    names = controller_names()
    width = max(len(n) for n in names)
    for name in names:
        print(f"{name:<{width}}  {get_controller(name).description}")
    return EXIT_OK


def _workers(text: str | None) -> int | None:
    """``--workers W`` of every command: the library's one rule for a worker count (an
    integer >= 1, capped to the CPUs available, with a warning; the study caps it to
    its runs too)."""
    if text is None:
        return None
    # deferred: numpy (0.15 s) and the core; gyroctl --help loads neither
    from ._checks import integer_text, show, worker_count

    requested = integer_text("--workers", text)
    workers = worker_count("--workers", requested)
    if workers < requested:
        _warn(f"--workers {show(requested)} is more than the {workers} CPU(s) available; "
              f"using {workers}")
    return workers


class _Terminated(KeyboardInterrupt):
    """SIGTERM, handled like Ctrl-C: the same cleanup runs on the way out."""


def _on_sigterm(signum, frame):
    raise _Terminated()


# --debug of the running command (library warnings and tracebacks shown).
_DEBUG = [False]

_COMMANDS = {"design-check": _cmd_design_check, "simulate": _cmd_simulate,
             "compare": _cmd_compare, "monte-carlo": _cmd_monte_carlo,
             "bandwidth": _cmd_bandwidth, "allan": _cmd_allan, "datasheet": _cmd_datasheet,
             "controllers": _cmd_controllers, "presets": _cmd_presets}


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
    debug = argv is not None and "--debug" in argv or argv is None and "--debug" in sys.argv
    previous = None
    if threading.current_thread() is threading.main_thread():
        previous = signal.signal(signal.SIGTERM, _on_sigterm)
    _DEBUG[0] = debug
    parser = _parser()
    try:
        with warnings.catch_warnings():
            if not debug:  # numpy/scipy/control chatter is not the user's business
                warnings.simplefilter("ignore")
            try:
                args = parser.parse_args(argv)
            except SystemExit as exc:  # --help and --version print and "exit" 0
                return int(exc.code or 0)
            if args.command is None:
                parser.print_help()
                return EXIT_USAGE
            # deferred: numpy (0.15 s) and the core; gyroctl --help loads neither
            from .controllers import load_plugin
            from .warmup import deferred_background

            for plugin in args.plugin:
                load_plugin(plugin)
            # A background compile this command asks for starts when it ends, so that
            # it does not take a CPU from the command (warmup.deferred_background).
            with deferred_background():
                return _COMMANDS[args.command](args)
    except _UsageError as exc:
        print(f"gyroctl: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except (DivergenceError, WorkBudgetError) as exc:
        print(f"gyroctl: error: {exc}", file=sys.stderr)
        return EXIT_DIVERGED
    except GyroctlError as exc:
        if debug and isinstance(exc, LawError):  # a law's own bug: show where
            traceback.print_exception(exc)
        print(f"gyroctl: error: {_cli_text(exc)}", file=sys.stderr)
        return EXIT_USAGE
    except _Terminated:
        print(f"{_end_of_progress()}gyroctl: terminated", file=sys.stderr)
        return 143
    except KeyboardInterrupt:
        print(f"{_end_of_progress()}gyroctl: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # a bug, never a verdict: not exit 1
        if debug:
            traceback.print_exc()
        print(f"gyroctl: internal error, please report: {type(exc).__name__}: "
              f"{_one_line(exc)} (run with --debug for the traceback)", file=sys.stderr)
        return EXIT_INTERNAL
    finally:
        _DEBUG[0] = False
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


# The library names its arguments; the command line says which option set them.
_OPTIONS = {"config": "--config", "plugin": "--plugin", "out": "--out", "preset": "--preset"}


def _cli_text(exc: BaseException) -> str:
    text = _one_line(exc)
    head, sep, rest = text.partition(": ")
    return f"{_OPTIONS[head]}: {rest}" if sep and head in _OPTIONS else text


def _end_of_progress() -> str:
    # A progress line on a terminal ends without a newline: start the message on its own.
    return "\n" if sys.stderr.isatty() else ""


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return text if len(text) <= 500 else text[:497] + "..."


def console_main() -> None:  # pragma: no cover - thin wrapper for the console script
    try:
        code = main()
    except KeyboardInterrupt:  # a Ctrl-C before main's own handler is in place
        print("gyroctl: interrupted", file=sys.stderr)
        code = 130
    sys.exit(code)
