"""The study runner: a study's tasks, where they run, and what comes back.

Every study of gyroctl (:func:`~gyroctl.studies.compare.compare`,
:func:`~gyroctl.studies.montecarlo.monte_carlo`,
:func:`~gyroctl.studies.operation.rate_bandwidth`,
:func:`~gyroctl.studies.operation.allan_study`, the datasheet, the design search) is a
list of independent *tasks* handed to :func:`run_tasks`, which owns how they run.

**The task protocol.** A task is plain data (:func:`make_task`): the run's scenario as
its ``source`` dict and ``name``, the ``law``, the plug-in files loaded so far
(``plugins``), the law object when it can travel by pickle (``laws``: a plug-in file's
law is loaded from its file instead, its module cannot be imported by name elsewhere),
and the study's own fields. A *task function* is a module-level function
``function(task, report=None)``; before calling it, the runner makes the task's laws
known where it runs (:func:`gyroctl.controllers.registry.ensure_registered`), and
:func:`task_scenario` rebuilds the scenario. ``report(t, T)``, passed only when the
task runs in this process, may be called as the run advances. A run that diverges
(:class:`~gyroctl.errors.DivergenceError`, a non-finite signal included) or whose law
raises (:class:`~gyroctl.errors.LawError`) is an :class:`Outcome` of the study,
recorded per task; any other error stops the study.

**Where the tasks run.** On the executor passed in (a process or thread pool, a Dask
cluster's from :func:`study_executor`, ...), used as given and not shut down.
Otherwise ``workers`` (default one per CPU) is capped to the CPUs and to the tasks
(``gyroctl._checks.worker_count``, the rule of every ``--workers``): one worker
runs the tasks in this process, in order; more make a process pool, forked or
spawned as :func:`start_method` says, whose workers end with this process, ignore
Ctrl-C (this process handles it) and know its plug-in laws. Tasks are made and
submitted as workers free up (a few in flight per worker), and their outcomes are
kept by task index: the numbers are the same whatever the executor and the number of
workers.

**Progress and cancellation.** ``progress(done, total)`` is called in the calling
thread after each task (and, in this process, as a run advances when the study gives
each task a ``weight``). An error, Ctrl-C included, ends the pool's workers at once;
on a user's executor only the study's pending futures are cancelled.

**The compile plan.** :func:`prepare` builds the loops of a study before any worker
starts: a design error surfaces then, and the compiled kernels are loaded or compiled
once, judged by the study's whole work (:class:`gyroctl.warmup.planned`).
"""

from __future__ import annotations

import contextlib
import functools
import multiprocessing
import os
import pickle
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, Executor, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass

from .. import _checks, warmup
from ..config import Scenario, scenario_from_dict
from ..controllers import ensure_registered, get_controller, plugin_files
from ..errors import DivergenceError, GyroctlError, LawError, ParameterError
from ..sampled import stream_sampled
from ..sensing import streams
from ..simulation import ClosedLoop, build_closed_loop, simulate, work_estimate
from .cluster import scheduler_executor

__all__ = ["Outcome", "make_task", "task_scenario", "portable_laws", "simulate_task",
           "run_tasks", "study_executor", "check_workers", "resolve_workers",
           "check_executor", "check_progress", "start_method", "prepare", "prepare_tasks"]

# Tasks in flight per worker: enough to keep every worker busy, few enough that
# memory does not grow with the number of runs (tasks are made as they are submitted).
_IN_FLIGHT_PER_WORKER = 4


# ------------------------------------------------------------------ the task protocol

@dataclass(frozen=True)
class Outcome:
    """What one task gave: its function's value, or the error that ended its run.

    Attributes
    ----------
    value : object
        The task function's return value (``None`` when ``error`` is set).
    error : DivergenceError or LawError or None
        The run diverged, or its law raised: an outcome of the study, not its end.
    """

    value: object = None
    error: GyroctlError | None = None

    @property
    def diverged(self) -> bool:
        """Whether the run diverged (:class:`~gyroctl.errors.DivergenceError`)."""
        return isinstance(self.error, DivergenceError)

    @property
    def failed(self) -> bool:
        """Whether the run's law raised (:class:`~gyroctl.errors.LawError`)."""
        return isinstance(self.error, LawError)

    def result(self) -> object:
        """The value, or raise the error.

        Returns
        -------
        object
        """
        if self.error is not None:
            raise self.error
        return self.value


def portable_laws(names: Iterable[str]) -> tuple:
    """The laws of ``names`` that travel with a task (by pickle): all but a plug-in
    file's, which a worker loads from the file (:func:`gyroctl.controllers.registry.plugin_files`).

    Parameters
    ----------
    names : iterable of str
        Registered laws.

    Returns
    -------
    tuple of Controller
    """
    return tuple(law for law in (get_controller(n) for n in names)
                 if not type(law).__module__.startswith("gyroctl_plugin_"))


def make_task(scenario: Scenario | None, law: str, **fields) -> dict:
    """A task: plain data a worker anywhere can run (the module notes).

    Parameters
    ----------
    scenario : Scenario or None
        The run's scenario, sent as its ``to_dict()`` (None: the fields say what runs).
    law : str
        The registered law the task runs.
    **fields
        The study's own fields (plain data).

    Returns
    -------
    dict
        ``source``, ``name`` (with a scenario), ``law``, ``plugins``, ``laws`` and
        ``fields``.

    Examples
    --------
    >>> from gyroctl import load_scenario
    >>> task = make_task(load_scenario("benchmark"), "adaptive", seed=3)
    >>> task["law"], task["seed"], task_scenario(task).name
    ('adaptive', 3, 'benchmark')
    """
    task: dict = {} if scenario is None else {"source": scenario.to_dict(),
                                               "name": scenario.name}
    task.update(law=law, plugins=plugin_files(), laws=portable_laws([law]), **fields)
    return task


def task_scenario(task: dict) -> Scenario:
    """The scenario of ``task``, rebuilt from its plain data.

    Parameters
    ----------
    task : dict
        From :func:`make_task`.

    Returns
    -------
    Scenario
    """
    return scenario_from_dict(task["source"], name=task["name"])


def _run_task(function: Callable, task: dict, report: Callable | None = None) -> Outcome:
    """``function(task)`` where it runs: the task's laws made known, its outcome kept."""
    ensure_registered(task.get("plugins", ()), task.get("laws", ()))
    try:
        value = function(task) if report is None else function(task, report)
    except (DivergenceError, LawError) as exc:  # an outcome (they pickle: __reduce__)
        return Outcome(error=exc)
    return Outcome(value=value)


def simulate_task(task: dict, report: Callable | None = None):
    """The task function of a plain run: :func:`gyroctl.simulate` of the task's law.

    Parameters
    ----------
    task : dict
        From :func:`make_task`.
    report : callable, optional
        ``report(t, T)`` as the run advances (in this process only).

    Returns
    -------
    SimulationResult
    """
    return simulate(task_scenario(task), task["law"], progress=report)


# ------------------------------------------------------------------ workers and executors

def check_executor(executor: object, field: str = "executor") -> Executor | None:
    """``executor``, if it is ``None`` or submits like a :class:`concurrent.futures.Executor`.

    Parameters
    ----------
    executor : object
        What the study was given.
    field : str
        The argument's name, for the error.

    Returns
    -------
    Executor or None

    Raises
    ------
    ParameterError
        For anything without a callable ``submit``.
    """
    if executor is not None and not isinstance(executor, Executor) \
            and not callable(getattr(executor, "submit", None)):
        raise ParameterError(field, f"expected a concurrent.futures.Executor, got "
                             f"{executor!r}")
    return executor


def check_progress(progress: object, field: str = "progress") -> None:
    """Refuse a ``progress`` that is neither None nor callable.

    Parameters
    ----------
    progress : object
        What the study was given.
    field : str
        The argument's name, for the error.

    Raises
    ------
    ParameterError
        For a value that cannot be called.
    """
    if progress is not None and not callable(progress):
        raise ParameterError(field, f"expected a callable, got {progress!r}")


@contextlib.contextmanager
def study_executor(address: str | None, field: str = "--scheduler"
                   ) -> Iterator[Executor | None]:
    """Where a study's tasks go, for a scheduler ``address`` (``--scheduler``): the
    executor of a Dask cluster (:func:`gyroctl.studies.cluster.scheduler_executor`), or
    None (the runner's own choice, by ``workers``) without one.

    Parameters
    ----------
    address : str or None
        A Dask scheduler's address, ``tcp://HOST:8786``.
    field : str
        The option's name, for errors.

    Yields
    ------
    concurrent.futures.Executor or None
        The cluster's executor (its client is closed on exit), or None.

    Raises
    ------
    ParameterError
        As :func:`~gyroctl.studies.cluster.scheduler_executor`.
    """
    if address is None:
        yield None
        return
    with scheduler_executor(address, field) as executor:
        yield executor


def check_workers(workers: object, field: str = "workers") -> int | None:
    """``workers`` checked by the rule of every ``--workers`` and capped to the CPUs
    (:func:`run_tasks` caps it to the tasks too); None stays None (one per CPU).

    Parameters
    ----------
    workers : object
        What the study was given.
    field : str
        The argument's name, for the error.

    Returns
    -------
    int or None

    Raises
    ------
    ParameterError
        If ``workers`` is not None or an integer ``>= 1``.
    """
    return None if workers is None else _checks.worker_count(field, workers)


def resolve_workers(workers: int | None, n_tasks: int | None = None,
                    field: str = "workers") -> int:
    """The number of workers for ``n_tasks`` tasks: the rule of every ``--workers``.

    Parameters
    ----------
    workers : int or None
        An integer ``>= 1``; None: one per CPU this process may use.
    n_tasks : int, optional
        The tasks to run: never more workers than tasks.
    field : str
        The argument's name, for the error.

    Returns
    -------
    int
        Capped to the CPUs and to ``n_tasks``; 1 means this process.

    Raises
    ------
    ParameterError
        If ``workers`` is not an integer ``>= 1``.

    Examples
    --------
    >>> resolve_workers(10**30, n_tasks=1)
    1
    """
    return _checks.worker_count(field, _checks.cpu_count() if workers is None else workers,
                                n_tasks)


def start_method() -> str:
    """How a study's own pool starts its worker processes: ``"fork"`` or ``"spawn"``.

    ``"fork"`` on Linux when the calling thread is the main thread and the process
    runs no other Python thread: a worker is then a copy of the parent, with
    gyroctl imported and the compiled kernels loaded, and starts in milliseconds.
    Anywhere else ``"spawn"``: a fresh interpreter per worker, which imports
    gyroctl (about 1.5 s), safe in a parent that has threads (a fork there can
    copy a lock another thread holds and deadlock) and on macOS, where fork is
    unsafe. The numbers do not depend on it: each run is rebuilt from its plain-
    data task and every random signal is seeded.

    Returns
    -------
    str
        A start method of :mod:`multiprocessing`.

    Examples
    --------
    >>> start_method() in ("fork", "spawn")
    True
    """
    if (sys.platform.startswith("linux")
            and "fork" in multiprocessing.get_all_start_methods()
            and threading.current_thread() is threading.main_thread()
            and threading.active_count() == 1):
        return "fork"
    return "spawn"


def _watch_parent(parent: int) -> None:
    while True:
        time.sleep(0.2)
        if os.getppid() != parent:  # re-parented: the study's process is gone
            os._exit(1)


def _worker_init(parent: int, plugins: tuple[str, ...] = ()) -> None:
    """Initializer of the runner's own pool's worker: it ends when the parent process
    dies, and knows the plug-in laws of its parent (their files are loaded).

    A watchdog thread polls the parent's pid, so a worker never outlives a parent
    killed even by SIGKILL (no cleanup code of the parent runs then). Ctrl-C
    reaches the whole process group: the parent handles it and ends the workers,
    which therefore ignore SIGINT (no traceback of theirs is printed). SIGTERM
    ends a worker at once, forked or spawned.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    # A forked worker inherits its parent's handlers (the command line's SIGTERM
    # handler raises, for its cleanup): the pool's terminate() must end it.
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    threading.Thread(target=_watch_parent, args=(parent,), daemon=True,
                     name="gyroctl-parent-watchdog").start()
    ensure_registered(plugins, ())


def _own_pool(workers: int) -> ProcessPoolExecutor:
    return ProcessPoolExecutor(max_workers=workers,
                               mp_context=multiprocessing.get_context(start_method()),
                               initializer=_worker_init,
                               initargs=(os.getpid(), plugin_files()))


def _check_picklable(laws: Iterable[str], field: str) -> None:
    """The runner's pool pickles the tasks: an unpicklable law is refused now, not in a
    worker."""
    for law in portable_laws(laws):
        try:
            pickle.dumps(law)
        except Exception as exc:
            raise ParameterError(field, f"{law.name}: the law cannot be sent to worker "
                                 f"processes ({type(exc).__name__}: {exc}); define it in an "
                                 "importable module or a plug-in file (load_plugin), or "
                                 "pass an executor of threads") from None


@contextlib.contextmanager
def _workers_ignore_sigint(own: bool):
    """Workers started within ignore SIGINT from their first instruction.

    A submit may start a worker process; an ignored SIGINT stays ignored across
    exec, and Python then installs no KeyboardInterrupt handler, so a Ctrl-C during
    a worker's start-up prints no traceback. The parent ignores SIGINT only for the
    few milliseconds of the submit (a Ctrl-C exactly then is not seen).
    """
    if not own or threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def _end_workers(pool: ProcessPoolExecutor) -> None:
    # shutdown() waits for running tasks; after a failure or Ctrl-C, end them now.
    processes = getattr(pool, "_processes", None) or {}
    for process in list(processes.values()):
        if process.is_alive():
            process.terminate()


# ------------------------------------------------------------------ running the tasks

class _Ticks:
    """``progress(done, total)`` over the tasks: whole tasks, or a weight each."""

    def __init__(self, progress: Callable | None, n_tasks: int, weight: float | None):
        self.progress, self.n, self.weight, self.done = progress, n_tasks, weight, 0

    def task_done(self) -> None:
        self.done += 1
        if self.progress is not None:
            if self.weight is None:
                self.progress(self.done, self.n)
            else:
                self.progress(self.done * self.weight, self.n * self.weight)

    def within(self) -> Callable[[float, float], None] | None:
        """``report(t, T)`` of the running task (in this process), or None."""
        if self.progress is None or self.weight is None:
            return None
        offset, total = self.done * self.weight, self.n * self.weight
        return lambda t, _T: self.progress(offset + t, total)


def run_tasks(function: Callable, tasks: Iterable[dict], n_tasks: int | None = None, *,
              executor: Executor | None = None, workers: int | None = None,
              field: str = "workers", progress: Callable | None = None,
              weight: float | None = None, plan: bool = False) -> list[Outcome]:
    """The outcomes of ``function`` over ``tasks``, in the tasks' order (module notes).

    Parameters
    ----------
    function : callable
        A module-level task function ``function(task, report=None)``.
    tasks : iterable of dict
        From :func:`make_task`; made as they are submitted when an iterator.
    n_tasks : int, optional
        How many (default ``len(tasks)``).
    executor : concurrent.futures.Executor, optional
        Run on it, used as given and not shut down; ``workers`` then only bounds the
        tasks in flight.
    workers : int, optional
        Without ``executor``: the workers (default one per CPU), capped to the CPUs
        and to the tasks; one runs the tasks in this process.
    field : str
        The name of ``workers`` in the study, for errors.
    progress : callable, optional
        ``progress(done, total)`` after each task: counts of tasks, or with ``weight``
        ``done`` in the units of ``weight`` per task (and, in this process, ``done``
        also as a run advances: ``report(t, T)`` adds ``t``).
    weight : float, optional
        Each task's share of the progress total.
    plan : bool
        First :func:`prepare_tasks` (the tasks a list): each law's loop built and its
        kernels compiled here, for the work of all its tasks.

    Returns
    -------
    list of Outcome

    Raises
    ------
    ParameterError
        For a bad ``workers`` or ``executor``, or a law that cannot be sent to the
        runner's own worker processes.

    Examples
    --------
    >>> from gyroctl import load_scenario
    >>> task = make_task(load_scenario("benchmark").with_overrides(
    ...     {"simulation": {"t_final": 0.1}}), "adaptive")
    >>> [o.value.controller for o in run_tasks(simulate_task, [task], workers=1)]
    ['adaptive']
    """
    if n_tasks is None:
        tasks = list(tasks)
        n_tasks = len(tasks)
    executor = check_executor(executor)
    if plan:
        prepare_tasks(tasks)  # type: ignore[arg-type]
    count = resolve_workers(workers, n_tasks, field) if executor is None or \
        workers is not None else None
    ticks = _Ticks(progress, n_tasks, weight)
    if executor is None and count == 1:
        return _run_here(function, tasks, ticks)
    own = executor is None
    if own:
        tasks = _picklable_tasks(tasks, field)
    pool = _own_pool(count) if own else executor
    size = getattr(pool, "_max_workers", None) or count or _checks.cpu_count()
    return _run_pooled(function, tasks, n_tasks, pool, own, max(1, _IN_FLIGHT_PER_WORKER
                                                                * int(size)), ticks)


def _picklable_tasks(tasks: Iterable[dict], field: str):
    # Each law is checked once, on its first task, before that task is submitted.
    seen: set[str] = set()
    for task in tasks:
        law = task.get("law")
        if law is not None and law not in seen:
            seen.add(law)
            _check_picklable([law], field)
        yield task


def _run_here(function: Callable, tasks: Iterable[dict], ticks: _Ticks) -> list[Outcome]:
    outcomes = []
    for task in tasks:
        outcomes.append(_run_task(function, task, ticks.within()))
        ticks.task_done()
    return outcomes


def _run_pooled(function: Callable, tasks: Iterable[dict], n_tasks: int, pool: Executor,
                own: bool, limit: int, ticks: _Ticks) -> list[Outcome]:
    """Tasks submitted lazily, ``limit`` in flight; the runner's own pool is shut down."""
    futures: dict[Future, int] = {}
    outcomes: list[Outcome | None] = [None] * n_tasks
    failed = True
    try:
        pending = enumerate(tasks)
        exhausted = False
        while not exhausted or futures:
            while not exhausted and len(futures) < limit:
                item = next(pending, None)
                if item is None:
                    exhausted = True
                    break
                # Positional arguments only: some executors (Dask's) take keywords.
                with _workers_ignore_sigint(own):
                    futures[pool.submit(_run_task, function, item[1])] = item[0]
            if not futures:
                break
            finished, _ = wait(list(futures), return_when=FIRST_COMPLETED)
            for future in finished:
                outcomes[futures.pop(future)] = future.result()
                ticks.task_done()
        failed = False
    finally:
        if own:
            # The pool's own manager thread cancels the pending futures (shutdown's
            # cancel_futures). Cancelling them here instead races with it: once a
            # terminated worker breaks the pool, the manager thread sets an exception on
            # every pending future, and on one cancelled from this thread that raises
            # InvalidStateError, printed as a thread's traceback (issue 19).
            if failed:
                _end_workers(pool)  # type: ignore[arg-type]
            pool.shutdown(wait=True, cancel_futures=True)
        else:  # a user's executor: its workers are its own, only our futures are ours
            for future in futures:
                future.cancel()
    return outcomes  # type: ignore[return-value]


# ------------------------------------------------------------------ the compile plan

def prepare(builds: Iterable[tuple[Scenario, str]], steps: Mapping[str, float], *,
            sampled_walk: bool = False) -> list[ClosedLoop]:
    """Build the loops of ``builds`` here, before any worker starts.

    A design error surfaces now, not in a worker, and each law's compiled kernels are
    loaded or compiled here, judged by the study's whole work: ``steps``, the solver
    steps of all its runs of each law (:class:`gyroctl.warmup.planned`); forked
    workers inherit them, others find them in numba's cache.

    Parameters
    ----------
    builds : iterable of (Scenario, str)
        The scenarios and laws to build.
    steps : mapping of str to float
        Per law, the estimated solver steps of the study's runs of it.
    sampled_walk : bool or str
        Also load or compile the exact sampled loop's walk of a compiled sampled law
        (:mod:`gyroctl.sampled`, cached on disk per law) by a run of a few samples:
        the tables' walk of :func:`~gyroctl.sampled.run_sampled` (True), or
        ``"stream"``: the chunk loop of :func:`~gyroctl.sampled.stream_sampled`
        (the tables' walk where the scenario cannot stream).

    Returns
    -------
    list of ClosedLoop
        In the order of ``builds``.
    """
    builds = list(builds)
    with warmup.planned(steps):
        with warmup.overlapped():  # the laws' kernels compiled side by side, if at all
            loops = [build_closed_loop(scenario, law) for scenario, law in builds]
        walks = [functools.partial(_walk_run, scenario, law, sampled_walk)
                 for (scenario, law), loop in zip(builds, loops, strict=True)
                 if sampled_walk and loop.sample_time and loop.compiled is not None
                 and not scenario.rate.varies]
        warmup.in_children(walks)  # the walks compiled into the cache side by side
        for run in walks:  # here: loaded from the cache (or compiled)
            run()
    return loops


def _walk_run(scenario: Scenario, law: str, walk: bool | str) -> None:
    """A run of 8 samples of ``law`` on ``scenario``: its sampled walk compiled or loaded
    (:func:`prepare`)."""
    Ts = scenario.controller.sample_time
    short = scenario.with_overrides({"simulation": {"t_final": 8 * Ts, "n_points": 2}})
    try:
        if walk == "stream" and streams(scenario):
            stream_sampled(build_closed_loop(short, law), 1, lambda *_: None)
        else:
            simulate(short, law)
    except DivergenceError:  # compiled all the same; the study's own run records it
        pass


def prepare_tasks(tasks: Sequence[dict]) -> None:
    """:func:`prepare` of a list of tasks: each law's first compiled scenario, planned
    by the work of all its tasks (the sampled walk compiled too: the one its first
    task names as ``task["walk"]``, ``"stream"`` or by default the tables').

    Parameters
    ----------
    tasks : sequence of dict
        From :func:`make_task`, with a scenario.
    """
    steps: dict[str, float] = {}
    first: dict[str, Scenario] = {}
    for task in tasks:
        scenario = task_scenario(task)
        steps[task["law"]] = steps.get(task["law"], 0.0) + work_estimate(scenario)[0]
        first.setdefault(task["law"], scenario)
    walk = tasks[0].get("walk", True) if tasks else True
    prepare([(s, law) for law, s in first.items() if s.simulation.engine == "compiled"],
            steps, sampled_walk=walk)
