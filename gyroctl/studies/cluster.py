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
from collections.abc import Iterator
from concurrent.futures import Executor

from ..errors import ParameterError

__all__ = ["scheduler_executor"]


@contextlib.contextmanager
def scheduler_executor(address: str, field: str = "--scheduler") -> Iterator[Executor]:
    """The executor of a Dask ``distributed.Client`` connected to ``address``.

    Parameters
    ----------
    address : str
        The scheduler's address, e.g. ``"tcp://10.0.0.5:8786"``.
    field : str
        Name of the option, for error messages.

    Yields
    ------
    concurrent.futures.Executor
        ``distributed.Client(address).get_executor()``; the client is closed on exit.

    Raises
    ------
    ParameterError
        If ``distributed`` is not installed or the scheduler cannot be reached.
    """
    try:
        import distributed
    except ImportError:
        raise ParameterError(field, "needs Dask's distributed package: pip install "
                             "'gyroctl[dask]'") from None
    try:
        client = distributed.Client(address, timeout=30)
    except (OSError, TimeoutError, ValueError) as exc:
        raise ParameterError(field, f"cannot reach the scheduler at {address!r}: {exc}"
                             ) from None
    try:
        yield client.get_executor()
    finally:
        client.close()
