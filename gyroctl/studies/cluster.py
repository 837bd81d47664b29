"""Running a study's runs on a Dask cluster: the executor of a ``distributed.Client``.

The studies take any :class:`concurrent.futures.Executor`; this module makes one
from the address of a Dask ``distributed`` scheduler, for ``--scheduler ADDRESS``
(``gyroctl monte-carlo``, ``gyroctl compare``, the design search of
``examples/design_identifying_gains.py``). The runs go to the cluster's workers,
which must have gyroctl installed (``pip install "gyroctl[dask]"``). Start a
cluster with::

    dask scheduler                              # on one machine: prints tcp://HOST:8786
    dask worker tcp://HOST:8786 --nworkers 4    # on each machine that runs simulations

and pass ``--scheduler tcp://HOST:8786``. The numbers are those of the local process
pool, bit for bit (every run is seeded by its index, never by where it runs).
"""

from __future__ import annotations

import contextlib
import importlib.util
import socket
import threading
import time
from collections.abc import Iterator
from concurrent.futures import Executor

from .. import _checks
from ..errors import ParameterError

__all__ = ["scheduler_executor", "CONNECT_DEADLINE"]

#: The longest :func:`scheduler_executor` waits, in seconds, before it gives up on an
#: address: the reachability probe and the scheduler's answer together.
CONNECT_DEADLINE = 6.0
# The probe of the scheduler's port (name resolution and TCP connection) takes at most
# this much of the deadline; what is left bounds the question to the scheduler.
_PROBE_TIMEOUT = 4.0
# Schemes the client reaches; ucx needs UCX-Py, tls and wss a TLS configuration.
_SCHEMES = ("tcp", "tls", "ws", "wss", "ucx")
_EXAMPLE = "tcp://HOST:8786"


def _parse(address: object, field: str) -> tuple[str, str, int]:
    """``(scheme, host, port)`` of a scheduler address, or raise naming ``field``."""
    if not isinstance(address, str):
        raise ParameterError(field, f"expected a scheduler address such as {_EXAMPLE}, "
                             f"got {type(address).__name__} {_checks.show(address)}")
    text = address.strip()
    if not text:
        raise ParameterError(field, f"expected a scheduler address such as {_EXAMPLE}, "
                             "got an empty string")
    if not text.isprintable() or any(c.isspace() for c in text) or len(text) > 300:
        raise ParameterError(field, f"not a scheduler address: {_checks.show(address)}")
    scheme, sep, location = text.partition("://")
    if not sep:
        scheme, location = "tcp", text  # Dask's default protocol
    scheme = scheme.lower()
    if scheme == "inproc":
        raise ParameterError(field, f"{_checks.show(address)} is an in-process address "
                             "(a scheduler inside this very process, which the command "
                             f"line never has); give a running scheduler's, {_EXAMPLE}")
    if scheme not in _SCHEMES:
        raise ParameterError(field, f"unknown protocol {scheme + '://'!r} in "
                             f"{_checks.show(address)}; known: "
                             f"{', '.join(s + '://' for s in _SCHEMES)} (e.g. {_EXAMPLE})")
    host, colon, port_text = location.rpartition(":")
    if host.startswith("[") and host.endswith("]"):
        host = host[1:-1]  # an IPv6 address
    if "[" in host or "]" in host:
        host = ""  # unbalanced brackets: malformed
    if not colon or not host or "/" in location or not port_text.isascii() \
            or not port_text.isdigit() or len(port_text) > 5 \
            or not 1 <= int(port_text) <= 65535:
        raise ParameterError(field, f"expected {scheme}://HOST:PORT with a port 1-65535, "
                             f"got {_checks.show(address)}")
    return scheme, host, int(port_text)


def _check_protocol(scheme: str, address: str, field: str, distributed) -> None:
    if scheme == "ucx" and importlib.util.find_spec("ucp") is None \
            and importlib.util.find_spec("distributed_ucxx") is None:
        raise ParameterError(field, f"{address!r} needs UCX-Py, which is not installed "
                             f"(pip install ucx-py); or use {_EXAMPLE}")
    if scheme in ("tls", "wss"):
        try:
            context = distributed.Security().get_connection_args("client")["ssl_context"]
        except (OSError, ValueError, TypeError, KeyError) as exc:
            raise ParameterError(field, f"{scheme}:// needs a TLS configuration, and "
                                 f"Dask's cannot be used: {exc}") from None
        if context is None:
            raise ParameterError(field, f"{address!r} needs a TLS configuration (the "
                                 "certificates in Dask's distributed.comm.tls settings), "
                                 f"and none is set; or use {_EXAMPLE}")


def _probe(host: str, port: int, timeout: float) -> str | None:
    """Why ``host:port`` cannot be reached (None: a TCP connection was accepted)."""
    outcome: list[str | None] = []

    def connect() -> None:
        try:
            with socket.create_connection((host, port), timeout=timeout):
                outcome.append(None)
        except ConnectionRefusedError:
            outcome.append("connection refused (no scheduler listens there)")
        except socket.gaierror as exc:
            outcome.append(f"unknown host {host!r} ({exc.strerror})")
        except TimeoutError:
            outcome.append(f"no answer within {timeout:g} s")
        except (OSError, ValueError, UnicodeError) as exc:
            outcome.append(getattr(exc, "strerror", None) or str(exc))

    # In a thread: name resolution does not honour a socket timeout.
    thread = threading.Thread(target=connect, daemon=True, name="gyroctl-scheduler-probe")
    thread.start()
    thread.join(timeout)
    return outcome[0] if outcome else f"no answer within {timeout:g} s"


def _ask_identity(address: str, timeout: float, connection_args: dict) -> str | None:
    """Why ``address`` is not a Dask scheduler that answers within ``timeout`` seconds
    (None: it is one).

    The client alone does not bound its wait for a peer that accepts the connection
    and never speaks (its handshake read has no timeout), and a peer that speaks
    another protocol can make it fail in any way: this asks the peer who it is, on
    its own event loop in a thread, cancelled at the timeout.
    """
    # deferred: dask.distributed (0.8 s), an optional dependency; asyncio only serves it
    import asyncio

    from distributed.core import rpc

    outcome: list[str | None] = []

    async def ask() -> str | None:
        r = rpc(address, timeout=timeout, connection_args=connection_args)
        try:
            identity = await r.identity()
        finally:
            await r.close_rpc()
        kind = identity.get("type") if isinstance(identity, dict) else None
        return None if kind == "Scheduler" else \
            f"it is not a scheduler (it says it is a {_checks.show(kind)})"

    def run() -> None:
        try:
            outcome.append(asyncio.run(asyncio.wait_for(ask(), timeout)))
        except (TimeoutError, asyncio.TimeoutError):
            outcome.append(f"no answer within {timeout:.2g} s")
        except Exception as exc:  # whatever the peer sent: not Dask's protocol
            text = "its answer announced an impossible size" if isinstance(
                exc, MemoryError) else " ".join(str(exc).split())[:200]
            outcome.append(f"it does not answer as a Dask scheduler "
                           f"({type(exc).__name__}: {text})")

    thread = threading.Thread(target=run, daemon=True, name="gyroctl-scheduler-identity")
    thread.start()
    thread.join(timeout + 1.0)
    return outcome[0] if outcome else f"no answer within {timeout:.2g} s"


@contextlib.contextmanager
def scheduler_executor(address: str, field: str = "--scheduler") -> Iterator[Executor]:
    """The executor of a Dask ``distributed.Client`` connected to ``address``.

    Parameters
    ----------
    address : str
        The scheduler's address, e.g. ``"tcp://10.0.0.5:8786"`` (``HOST:PORT`` alone
        means ``tcp://``; ``tls://`` and ``wss://`` need Dask's TLS configuration,
        ``ucx://`` UCX-Py).
    field : str
        Name of the option, for error messages.

    Yields
    ------
    concurrent.futures.Executor
        ``distributed.Client(address).get_executor()``; the client is closed on exit.

    Raises
    ------
    ParameterError
        If ``distributed`` is not installed, the address is malformed, its protocol
        unknown or unusable here, or the scheduler cannot be reached: within
        ``CONNECT_DEADLINE`` seconds (6).
    """
    scheme, host, port = _parse(address, field)
    try:
        # deferred: dask.distributed (0.8 s), an optional dependency
        import distributed
    except ImportError:
        raise ParameterError(field, "needs Dask's distributed package: pip install "
                             "'gyroctl[dask]'") from None
    address = address.strip()
    _check_protocol(scheme, address, field, distributed)
    start = time.monotonic()
    # A refused port or an unknown host fails at once, not after the client's retries.
    problem = None if scheme == "ucx" else _probe(host, port, _PROBE_TIMEOUT)
    if problem is None:
        left = max(0.5, CONNECT_DEADLINE - (time.monotonic() - start))
        problem = _ask_identity(address, left, distributed.Security().get_connection_args(
            "client"))
    if problem is not None:
        raise ParameterError(field, f"cannot reach the scheduler at {address!r}: {problem}")
    try:
        # A scheduler that has just answered: its handshake takes milliseconds.
        client = distributed.Client(address, timeout=max(1.0, CONNECT_DEADLINE / 3))
    except (OSError, TimeoutError, ValueError, TypeError) as exc:
        raise ParameterError(field, f"cannot reach the scheduler at {address!r}: {exc}"
                             ) from None
    try:
        yield client.get_executor()
    finally:
        client.close()
