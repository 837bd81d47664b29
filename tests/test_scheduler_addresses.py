"""``--scheduler ADDRESS`` (issue 19): every address connects or fails within 10 s with
exit 2 and a one-line message naming ``--scheduler``. Loopback addresses only."""

from __future__ import annotations

import os
import socket
import threading
import time

import pytest

from gyroctl.cli import EXIT_USAGE, main
from gyroctl.errors import ParameterError
from gyroctl.studies import cluster

pytest.importorskip("distributed")

COMMANDS = {
    "compare": ["compare", "--preset", "benchmark", "--controller", "adaptive",
                "--scenarios", "nominal", "--t-final", "0.1", "--no-plots"],
    "monte-carlo": ["monte-carlo", "--preset", "benchmark", "--controller", "adaptive",
                    "--runs", "1", "--t-final", "0.1"],
}

BAD = {
    "tls://127.0.0.1:1": "TLS configuration",
    "wss://127.0.0.1:1": "TLS configuration",
    "ucx://127.0.0.1:1": "UCX-Py",
    "tcp://127.0.0.1:1": "connection refused",
    "127.0.0.1:1": "connection refused",
    "ws://127.0.0.1:1": "connection refused",
    "tcp://[::1]:1": "",  # refused, or no IPv6 loopback at all
    "inproc://": "in-process",
    "inproc://127.0.0.1/1/1": "in-process",
    "": "empty",
    "   ": "empty",
    "garbage": "HOST:PORT",
    "tcp://": "HOST:PORT",
    "tcp://127.0.0.1": "HOST:PORT",
    "tcp://127.0.0.1:0": "port 1-65535",
    "tcp://127.0.0.1:99999": "port 1-65535",
    "tcp://127.0.0.1:" + "9" * 40: "port 1-65535",
    "tcp://127.0.0.1:-1": "HOST:PORT",
    "tcp://127.0.0.1:abc": "HOST:PORT",
    "tcp://127.0.0.1:1/path": "HOST:PORT",
    "tcp://[::1:1": "HOST:PORT",
    "foo://127.0.0.1:1": "unknown protocol",
    "tcp://127.0.0.1:1\n": "",
    "tcp://127.0.0.1:1\x00": "not a scheduler address",
    "\u00e9://x:1": "unknown protocol",
}


def _run(capsys, argv):
    start = time.monotonic()
    code = main(argv)
    return code, capsys.readouterr().err, time.monotonic() - start


@pytest.mark.parametrize("address", sorted(BAD))
@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_bad_scheduler_addresses_exit_2_at_once(capsys, tmp_path, command, address):
    out = tmp_path / "out"
    code, err, seconds = _run(capsys, [*COMMANDS[command], "--scheduler", address,
                                       "--out", str(out)])
    assert code == EXIT_USAGE, err
    assert err.startswith("gyroctl: error: --scheduler: ") and err.count("\n") == 1, err
    assert BAD[address] in err and "Traceback" not in err
    assert seconds < 5.0, seconds  # none of these waits for anything
    assert not (out / "comparison.json").exists()


@pytest.fixture
def peer():
    """``peer(mode)``: the loopback address of a listener that never speaks
    (``"silent"``) or answers with bytes that are not Dask's protocol."""
    sockets = []

    def start(mode: str) -> str:
        server = socket.socket()
        server.bind(("127.0.0.1", 0))
        server.listen(8)
        sockets.append(server)

        def serve():
            while True:
                try:
                    conn, _ = server.accept()
                except OSError:
                    return
                sockets.append(conn)
                if mode == "http":
                    conn.sendall(b"HTTP/1.1 400 Bad Request\r\nContent-Length: 0\r\n\r\n")
                elif mode == "garbage":
                    conn.sendall(os.urandom(1024))

        threading.Thread(target=serve, daemon=True).start()
        return f"tcp://127.0.0.1:{server.getsockname()[1]}"

    yield start
    for s in sockets:
        s.close()


@pytest.mark.parametrize("mode", ["silent", "http", "garbage"])
def test_a_peer_that_is_not_a_scheduler_is_refused_in_bounded_time(capsys, tmp_path, peer,
                                                                    monkeypatch, mode):
    monkeypatch.setattr(cluster, "CONNECT_DEADLINE", 1.0)  # 6 s in use; a fast test
    code, err, seconds = _run(capsys, [*COMMANDS["compare"], "--scheduler", peer(mode),
                                       "--out", str(tmp_path / "out")])
    assert code == EXIT_USAGE, err
    assert err.startswith("gyroctl: error: --scheduler: cannot reach the scheduler at "), err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert seconds < 5.0, seconds


def test_the_deadline_is_below_ten_seconds():
    assert cluster.CONNECT_DEADLINE + 1.0 < 10.0  # the answer's thread joins 1 s later


@pytest.mark.parametrize("address", [None, 8786, b"tcp://127.0.0.1:1", ["tcp://x:1"]])
def test_the_library_refuses_what_is_not_an_address(address, raises_field):
    with raises_field(ParameterError, "scheduler"), \
            cluster.scheduler_executor(address, field="scheduler"):
        pass
