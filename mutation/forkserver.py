"""A test runner for the mutation lanes that imports the heavy libraries once per lane.

    python mutation/forkserver.py serve SOCKET         # started by run.py in the lane
    python mutation/forkserver.py run SOCKET ARGS...   # cosmic-ray's test command

Each mutant's test subset used to start a fresh interpreter that imported pytest,
numpy, scipy and numba and set up numba's compiler: about a second before the first
test, times some three thousand mutants. The server does that once. It imports those
libraries and compiles one trivial function (so numba's compiler is set up), but no
module of this project. For each ``run`` it forks a child that takes the client's
stdout and stderr, and runs ``pytest.main(ARGS)`` in the client's directory. The
child imports the project fresh, from the mutated source on disk, as a new
interpreter would. Its exit status is the client's.

When the client goes away before the child is done (cosmic-ray's timeout kills it),
the child's process group is killed. When the server cannot be reached, the client
runs pytest itself, so a dead server costs time, never a wrong verdict.
"""

from __future__ import annotations

import json
import os
import select
import signal
import socket
import sys


def serve(path: str) -> None:
    import numba
    import numpy  # noqa: F401
    import pytest  # noqa: F401
    import scipy.linalg  # noqa: F401
    import yaml  # noqa: F401

    numba.njit(lambda x: x + 1)(1)          # sets up numba's compiler and LLVM
    if os.path.exists(path):
        os.unlink(path)
    server = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    server.bind(path)
    server.listen(4)
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(0))
    while True:
        conn, _ = server.accept()
        with conn:
            handle(conn)


def handle(conn: socket.socket) -> None:
    msg, fds, _, _ = socket.recv_fds(conn, 65536, 3)
    request = json.loads(msg)
    pid = os.fork()
    if pid == 0:                                   # the child: one test run
        code = 70
        try:
            os.setpgid(0, 0)
            for fd, target in zip(fds, (0, 1, 2)):
                os.dup2(fd, target)
            os.chdir(request["cwd"])
            import pytest
            sys.argv = ["pytest", *request["args"]]
            code = int(pytest.main(request["args"]))
        finally:
            sys.stdout.flush()
            sys.stderr.flush()
            os._exit(code)
    for fd in fds:
        os.close(fd)
    status = None
    while status is None:
        done, st = os.waitpid(pid, os.WNOHANG)
        if done:
            status = os.waitstatus_to_exitcode(st)
            break
        readable, _, _ = select.select([conn], [], [], 0.05)
        if readable and not conn.recv(1):          # the client is gone: stop its run
            try:
                os.killpg(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            os.waitpid(pid, 0)
            return
    try:
        conn.sendall(bytes([status if 0 <= status < 256 else 128 - status]))
    except OSError:
        pass


def run(path: str, args: list[str]) -> int:
    conn = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    try:
        conn.connect(path)
        socket.send_fds(conn, [json.dumps({"cwd": os.getcwd(), "args": args}).encode()],
                        [0, 1, 2])
        reply = conn.recv(1)
    except OSError:
        reply = b""
    if not reply:                                 # no server: run the tests here
        os.execv(sys.executable, [sys.executable, "-m", "pytest", *args])
    return reply[0]


if __name__ == "__main__":
    if len(sys.argv) < 3 or sys.argv[1] not in ("serve", "run"):
        sys.exit(__doc__)
    if sys.argv[1] == "serve":
        serve(sys.argv[2])
    else:
        sys.exit(run(sys.argv[2], sys.argv[3:]))
