"""When a law's compiled kernels are compiled: from numba's cache, now, or in the background.

``compiled`` is the default engine. Its kernels are compiled by numba at their first
use and kept in numba's disk cache, so every later process loads them in a fraction
of a second. The first use on an empty cache, though, costs some seconds per law
(:data:`COMPILE_SECONDS`, measured by ``benchmarks/profile_compile.py``), more than
a short run costs on the ``fused`` engine. So that no command waits for a compilation
longer than the same work takes on ``fused`` (issue 21), a law whose kernels are not
in the cache is judged by the work the command asks of it:

- if its ``fused`` cost (:func:`fused_seconds`, from the solver steps that
  :func:`gyroctl.simulation.work_estimate` counts) is at least its compile time, the
  kernels are compiled now and the runs go compiled;
- otherwise the runs go on ``fused`` (the outputs record ``engine = "fused"``) and a
  background process compiles the kernels into the cache for the next command
  (:func:`start_background`), at a low priority; the command line says so in one
  line.

Within :class:`overlapped` (``gyroctl simulate`` of several laws), a law compiled now
is compiled by a forked child while this process goes on with the laws before it
(e.g. one running on ``fused``); its first run waits for the child (:func:`settle`).

``GYROCTL_COMPILE=wait`` in the environment (:data:`MODE_VARIABLE`) always compiles
now: the same engine whatever the cache holds (the test suite runs so).
``GYROCTL_COMPILE=never`` runs such a law on ``fused`` without starting a background
compile.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Iterable, Sequence

from .kernels import HAVE_NUMBA, compiled

__all__ = ["COMPILE_SECONDS", "UNKNOWN_COMPILE_SECONDS", "FUSED_SECONDS_PER_STEP",
           "UNKNOWN_FUSED_SECONDS_PER_STEP",
           "MODE_VARIABLE", "MODES", "mode", "fused_seconds", "compile_now", "load_cached",
           "start_background", "compiling", "release", "planned", "engine_for", "overlapped",
           "settle", "pending", "in_children", "deferred_background"]

#: CPU seconds of the first compiled run of each built-in law on an empty numba cache
#: (``benchmarks/profile_compile.py --repeat 3`` on 2 shared cores in a quiet moment, the
#: largest of the three rounded up; benchmarks/PROFILE.md, docs/performance).
COMPILE_SECONDS = {"adaptive": 1.9, "sliding": 2.5, "composite": 2.7}
#: The same for a law not measured (a plug-in with compiled kernels).
UNKNOWN_COMPILE_SECONDS = 15.0
#: CPU seconds the ``fused`` engine takes per solver step that ``work_estimate`` counts,
#: per built-in law: the least over both presets, 20 time units under the paper's
#: conditions, on an idle machine (``benchmarks/bench_defaults.py --only fused``; fei2012:
#: adaptive 4.3-4.5 ms, sliding 15.4-15.7, composite 8.9-10.0; benchmark: 4.8, 10.3-14.5,
#: 12.8-14.1 ms over two runs). Rounded down, so that a law errs towards running on
#: ``fused``: never waiting longer than it would.
FUSED_SECONDS_PER_STEP = {"adaptive": 4.0e-3, "sliding": 10.0e-3, "composite": 8.5e-3}
#: The same for a law not measured (a plug-in with compiled kernels): a low bound.
UNKNOWN_FUSED_SECONDS_PER_STEP = 1.0e-3
#: The environment variable that sets the policy (:data:`MODES`; default ``auto``).
MODE_VARIABLE = "GYROCTL_COMPILE"
#: The policies: compile as the work decides, always first, never in the background.
MODES = ("auto", "wait", "never")
#: A background compile older than this is taken as dead (its lock is ignored).
_LOCK_AGE = 900.0


def mode() -> str:
    """The compile policy of this process: ``auto`` (default), ``wait`` or ``never``.

    Returns
    -------
    str
        ``$GYROCTL_COMPILE``; an unknown value is ``auto``.

    Examples
    --------
    >>> mode() in MODES
    True
    """
    value = os.environ.get(MODE_VARIABLE, "auto").strip().lower()
    return value if value in MODES else "auto"


def fused_seconds(law: str, steps: float) -> float:
    """A lower bound of the ``fused`` engine's time for ``steps`` estimated solver steps.

    Parameters
    ----------
    law : str
        The law's name (:data:`FUSED_SECONDS_PER_STEP`; another law costs
        :data:`UNKNOWN_FUSED_SECONDS_PER_STEP` a step).
    steps : float
        As :func:`gyroctl.simulation.work_estimate` counts them.

    Returns
    -------
    float

    Examples
    --------
    >>> round(fused_seconds("sliding", 600.0), 6), fused_seconds("mine", 600.0)
    (6.0, 0.6)
    """
    return float(steps) * FUSED_SECONDS_PER_STEP.get(law, UNKNOWN_FUSED_SECONDS_PER_STEP)


def compile_now(law: str, steps: float) -> bool:
    """Whether law ``law``'s kernels, absent from the cache, are compiled now.

    Parameters
    ----------
    law : str
        The law's name.
    steps : float
        The estimated solver steps the command asks of this law, over all its runs.

    Returns
    -------
    bool
        True under ``GYROCTL_COMPILE=wait``, or where the ``fused`` runs would take at
        least the compile time; False sends the runs to ``fused``.

    Examples
    --------
    >>> import os
    >>> os.environ.get("GYROCTL_COMPILE", "auto") != "auto" or (
    ...     compile_now("sliding", 100), compile_now("sliding", 600)) == (False, True)
    True
    """
    policy = mode()
    if policy != "auto":
        return policy == "wait"
    return fused_seconds(law, steps) >= COMPILE_SECONDS.get(law, UNKNOWN_COMPILE_SECONDS)


def load_cached(calls: Iterable[tuple[Callable, tuple]]) -> bool:
    """Load kernels' compiled versions from numba's disk cache, compiling nothing.

    Parameters
    ----------
    calls : iterable of (kernel, args)
        Each kernel with arguments of the types it will be called with.

    Returns
    -------
    bool
        True when every kernel is compiled for its arguments' types (already in the
        process, or loaded from the cache now); False when one would need compiling.
        Without numba, True (there is nothing to compile).
    """
    if not HAVE_NUMBA:
        return True
    # deferred: numba (0.6 s), an optional dependency loaded at the first compile
    from numba import typeof

    ready = True
    for function, args in calls:
        dispatcher = compiled(function)
        signature = tuple(typeof(a) for a in args)
        if signature in dispatcher.overloads:
            continue
        try:  # numba's own cache lookup (Dispatcher.compile's first step), compiling nothing
            cres = dispatcher._cache.load_overload(signature, dispatcher.targetctx)
        except Exception:  # noqa: BLE001 - an unreadable cache is an empty one
            cres = None
        if cres is None:
            ready = False
            continue
        try:  # the cache-hit path of numba's Dispatcher.compile, without loading twice
            # deferred: numba (0.6 s), an optional dependency loaded at the first compile
            from numba.core.compiler_lock import global_compiler_lock

            with global_compiler_lock:
                if not cres.objectmode:
                    dispatcher.targetctx.insert_user_function(
                        cres.entry_point, cres.fndesc, [cres.library])
                dispatcher.add_overload(cres)
        except Exception:  # noqa: BLE001 - numba's internals moved: load it its own way
            dispatcher.compile(signature)
    return ready


#: Laws this process runs on ``fused`` while their kernels compile in the background,
#: with the reason: every run of one command goes on the same engine.
_ON_FUSED: dict[str, str] = {}
#: Estimated solver steps the running command asks of each law (:func:`planned`).
_PLANNED: dict[str, float] = {}


class planned:
    """Within this context, judge each law's compile by the command's whole work.

    Parameters
    ----------
    steps : dict
        Estimated solver steps per law, over all the command's runs of it.
    """

    def __init__(self, steps: dict[str, float]):
        self.steps = dict(steps)

    def __enter__(self):
        self.saved = dict(_PLANNED)
        for law, n in self.steps.items():
            _PLANNED[law] = _PLANNED.get(law, 0.0) + float(n)
        return self

    def __exit__(self, *exc):
        _PLANNED.clear()
        _PLANNED.update(self.saved)
        return False


def engine_for(law: str, calls: Iterable[tuple[Callable, tuple]], steps: float,
               plugins: Sequence[str] = ()) -> str:
    """The engine a compiled run of ``law`` goes on, by the policy of the module notes.

    Parameters
    ----------
    law : str
        The law's name.
    calls : iterable of (kernel, args)
        Its kernels with arguments of their call types (as for :func:`load_cached`).
    steps : float
        This run's estimated solver steps (the command's plan, :class:`planned`,
        counts instead where it is larger).
    plugins : sequence of str
        Plug-in files to load in a background compile.

    Returns
    -------
    (str, str or None)
        ``("compiled", None)`` (kernels loaded from the cache, or compiled now) or
        ``("fused", why)``, ``why`` the clause the note gives.
    """
    if law in _ON_FUSED:
        return "fused", _ON_FUSED[law]
    calls = list(calls)
    if load_cached(calls):
        return "compiled", None
    if law in _FORKED:
        return "compiled", None
    if compile_now(law, max(steps, _PLANNED.get(law, 0.0))):
        # Now, in this process: a study's workers then find the kernels in the cache
        # (or, forked, in their memory) instead of each compiling them. Or in a forked
        # child, where the command overlaps it with its other work (overlapped).
        if not (_OVERLAP and mode() == "auto" and _fork_compile(law, calls)):
            _compile(calls)
        return "compiled", None
    if mode() == "never":
        why = f"its kernels are not in numba's cache and {MODE_VARIABLE}=never"
    elif start_background([law], plugins) or compiling(law):
        why = "first use: its kernels are being compiled in the background for the next runs"
    else:
        why = "its kernels are not in numba's cache and a background compile could not start"
    _ON_FUSED[law] = why
    return "fused", why


def _compile(calls: Iterable[tuple[Callable, tuple]]) -> None:
    # deferred: numba (0.6 s), an optional dependency loaded at the first compile
    from numba import typeof


    for function, args in calls:
        compiled(function).compile(tuple(typeof(a) for a in args))


#: Laws whose kernels a forked child is compiling: (the forking process, the child,
#: the kernel calls), for :func:`settle`.
_FORKED: dict[str, tuple[int, int, list]] = {}
#: Depth of :class:`overlapped` contexts (non-empty: compiles now go to forked children).
_OVERLAP: list[None] = []


def _fork_compile(law: str, calls: list) -> bool:
    """Compile ``calls`` into numba's disk cache in a forked child; False if it can't."""
    # A fork copies no lock that another thread holds only when there is no other thread.
    if not HAVE_NUMBA or not hasattr(os, "fork") or threading.active_count() > 1:
        return False
    sys.stdout.flush()
    sys.stderr.flush()
    try:
        pid = os.fork()
    except OSError:
        return False
    if pid == 0:  # the child: compile, and leave without running the parent's exit code
        code = 1
        try:
            _compile(calls)
            code = 0
        except BaseException:  # noqa: BLE001, S110 - the parent compiles it then
            pass
        finally:
            os._exit(code)
    _FORKED[law] = (os.getpid(), pid, calls)
    return True


def in_children(jobs: Sequence[Callable[[], object]]) -> None:
    """Run each of ``jobs`` in a forked child of its own, all at once, and wait for them.

    For compiles whose product is numba's disk cache (each law's sampled walk,
    :func:`gyroctl.studies.runner.prepare`): the caller then runs the jobs itself and
    loads what the children compiled, so that laws compile side by side on the CPUs
    instead of one after the other. A child's failure is ignored (the caller's own run
    compiles, or raises). Nothing is forked for fewer than two jobs, under
    ``GYROCTL_COMPILE`` other than ``auto``, without ``fork`` or with another thread
    running (as :class:`overlapped`).

    Parameters
    ----------
    jobs : sequence of callables
        Each called without arguments in its child.
    """
    if len(jobs) < 2 or not HAVE_NUMBA or mode() != "auto" or not hasattr(os, "fork") \
            or threading.active_count() > 1:
        return
    sys.stdout.flush()
    sys.stderr.flush()
    children = []
    for job in jobs:
        try:
            pid = os.fork()
        except OSError:
            break
        if pid == 0:  # the child: run the job, and leave without the parent's exit code
            code = 1
            try:
                job()
                code = 0
            except BaseException:  # noqa: BLE001, S110 - the parent runs it then
                pass
            finally:
                os._exit(code)
        children.append(pid)
    for pid in children:
        try:
            os.waitpid(pid, 0)
        except ChildProcessError:
            pass


def pending(law: str) -> bool:
    """Whether ``law``'s kernels are being compiled by a forked child (:class:`overlapped`).

    Its first run then waits for the child (:func:`settle`): a command runs its other
    laws first.

    Parameters
    ----------
    law : str
        The law's name.

    Returns
    -------
    bool
    """
    return law in _FORKED


def settle(law: str) -> None:
    """Wait for the forked compile of ``law``, if any, and load its kernels.

    Where the child failed, they are compiled here. A no-op for a law with no forked
    compile.

    Parameters
    ----------
    law : str
        The law's name.
    """
    entry = _FORKED.pop(law, None)
    if entry is None:
        return
    owner, pid, calls = entry
    if owner == os.getpid() and pid > 0:  # waitpid(0 or -1) would wait for any child
        try:
            os.waitpid(pid, 0)
        except ChildProcessError:
            pass
    if not load_cached(calls):
        _compile(calls)


class overlapped:
    """Within this context, a law compiled now is compiled by a forked child.

    The process goes on meanwhile (building and running the laws before it); the
    law's first run waits for the child (:func:`settle`, called by
    :func:`gyroctl.simulation.run_closed_loop`), and leaving the context waits for
    every child (except on an error, which is not kept waiting: the children go on
    filling the cache alone). Only under ``GYROCTL_COMPILE=auto``, where ``fork`` exists and the
    process runs no other thread; otherwise the compile happens in this process.
    """

    def __enter__(self):
        _OVERLAP.append(None)
        return self

    def __exit__(self, exc_type, *exc):
        _OVERLAP.pop()
        if not _OVERLAP:
            for law in list(_FORKED):
                if exc_type is None:
                    settle(law)
                else:  # the error is not kept waiting: the child fills the cache alone
                    _FORKED.pop(law)
        return False


def _lock_path(law: str) -> str:
    user = os.getuid() if hasattr(os, "getuid") else os.getlogin()
    return os.path.join(tempfile.gettempdir(), f"gyroctl-compile-{user}-{law}.lock")


def compiling(law: str) -> bool:
    """Whether a background compile of ``law`` is under way (its lock is fresh).

    Parameters
    ----------
    law : str
        The law's name.

    Returns
    -------
    bool
    """
    try:
        return time.time() - os.path.getmtime(_lock_path(law)) < _LOCK_AGE
    except OSError:
        return False


def start_background(laws: Sequence[str], plugins: Sequence[str] = ()) -> list[str]:
    """Compile ``laws``' kernels into the cache in a detached low-priority process.

    A law whose background compile is already under way is left to it. Nothing is
    started under ``GYROCTL_COMPILE=never``.

    Parameters
    ----------
    laws : sequence of str
        Registered laws with compiled kernels.
    plugins : sequence of str
        Plug-in files the laws come from (``gyroctl --plugin``), loaded by the process.

    Returns
    -------
    list of str
        The laws it compiles.
    """
    if mode() == "never":
        return []
    started = []
    for law in laws:
        try:
            fd = os.open(_lock_path(law), os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o600)
        except FileExistsError:
            if compiling(law):
                continue
            try:  # a stale lock: a dead compile's
                os.unlink(_lock_path(law))
                fd = os.open(_lock_path(law), os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o600)
            except OSError:
                continue
        except OSError:
            continue
        os.close(fd)
        started.append(law)
    if not started:
        return []
    if _DEFERRED and _DEFERRED[0][0] == os.getpid():  # started when the command ends
        _DEFERRED[0][1].append((started, tuple(plugins)))
        return started
    _spawn(started, plugins)
    return started


def _spawn(started: Sequence[str], plugins: Sequence[str]) -> None:
    """The detached process that compiles ``started`` (their locks taken)."""
    argv = [sys.executable, "-m", "gyroctl._warm_child"]
    for plugin in plugins:
        argv += ["--plugin", os.path.abspath(plugin)]
    env = dict(os.environ, **{MODE_VARIABLE: "wait"})
    # Started in the directory that holds this gyroctl package, so that ``-m`` imports
    # this very package (not one in the user's current directory): numba's cache is
    # kept per source file.
    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    try:
        subprocess.Popen(argv + list(started), stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                         stderr=subprocess.DEVNULL, env=env, start_new_session=True,
                         close_fds=True, cwd=here)
    except OSError:
        for law in started:
            release(law)


#: Within :class:`deferred_background`: (the process, the compiles it put off).
_DEFERRED: list[tuple[int, list]] = []


class deferred_background:
    """Within this context, :func:`start_background` starts its process at the exit.

    For a command line's command: the background compile is for the next command, and
    started at once it would take a CPU from this one (its low priority counts for
    little where the scheduler groups processes by session, as Linux's autogroup
    does). The locks are taken at once, so that :func:`compiling` says so meanwhile.
    A process forked within the context starts its own compiles at once.
    """

    def __enter__(self):
        if not _DEFERRED:
            _DEFERRED.append((os.getpid(), []))
            self.owner = True
        else:
            self.owner = False
        return self

    def __exit__(self, *exc):
        if self.owner:
            _, pending = _DEFERRED.pop()
            for started, plugins in pending:
                _spawn(started, plugins)
        return False


def release(law: str) -> None:
    """Remove ``law``'s background-compile lock (the compile ended or failed).

    Parameters
    ----------
    law : str
        The law's name.
    """
    try:
        os.unlink(_lock_path(law))
    except OSError:
        pass
