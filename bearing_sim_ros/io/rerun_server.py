"""The ``rerun`` server that ``serve`` mode starts: alive as long as the rig, never longer.

Two lifetimes matter:

* **As long as the rig.** The server is started with ``PR_SET_PDEATHSIG`` so
  that it gets SIGTERM when the rig dies, however it dies (SIGKILL included).
  Linux sends that signal when the *thread* that forked the child ends, not
  the process. A server started from a short-lived thread (the node opens its
  dashboard off the pacing thread) would be killed a moment after it started.
  So :class:`RerunServer` forks the server from a thread of its own, which
  then waits on it and lives exactly as long as it does.
* **Never longer.** That same thread ends with the process, so the death
  signal still comes when the rig is killed.

The waiting thread also learns at once when the server exits on its own;
:attr:`RerunServer.exit_status` says so, and the sink stops sending to it.
"""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

__all__ = ["RerunServer", "ServerError", "RERUN_MODES", "rerun_cli", "port_free", "SERVER_NICE",
           "QUIET_RUST_LOG"]

SERVER_NICE = 10      # the served viewer buffer runs below the rig's priority
#: The values of the ``rerun`` key (the dashboard's modes).
RERUN_MODES = ("off", "serve", "save", "connect")

# The SDK's own log lines for a connection that broke: the sink reports that itself, once,
# in words (RerunError), so rerun's repeated ERROR lines stay out of the rig's log unless
# the user set RUST_LOG. rerun reads it once, when first imported, and this module is
# imported before rerun is (by the sink, which the node imports at start).
QUIET_RUST_LOG = "warn,re_grpc_client=off,re_sdk::recording_stream=off"
os.environ.setdefault("RUST_LOG", QUIET_RUST_LOG)


class ServerError(RuntimeError):
    """The server could not be started (no binary, a port in use, no listening)."""


def port_free(port: int) -> bool:
    """Whether ``port`` can be bound on 127.0.0.1 now."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind(("127.0.0.1", port))
        except OSError:
            return False
    return True


def rerun_cli() -> str | None:
    """Path of the ``rerun`` binary that ships with rerun-sdk.

    The binary itself, not the ``bin/rerun`` Python wrapper: the wrapper runs
    the binary as a child of its own, which terminate() and the parent-death
    signal would not reach.
    """
    if os.environ.get("RERUN_CLI_PATH"):
        return os.environ["RERUN_CLI_PATH"]
    try:
        import rerun_cli as _package
        binary = Path(_package.__file__).parent / "rerun"
        if binary.exists():
            return str(binary)
    except ImportError:
        pass
    beside = Path(sys.executable).parent / "rerun"
    return str(beside) if beside.exists() else shutil.which("rerun")


def _in_child() -> None:
    """In the child: get SIGTERM when the thread that forked it ends (Linux), and yield
    the CPU to the rig (the server only buffers for viewers, while the rig's pacing
    thread has a deadline every block)."""
    try:
        os.nice(SERVER_NICE)
    except OSError:
        pass
    try:
        import ctypes
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


class RerunServer:
    """``rerun --serve-grpc`` (or ``--serve-web``) bound to 127.0.0.1.

    Args:
        port: the gRPC port SDKs and viewers connect to.
        web_port: also serve the web viewer at this port (0 = no).
        memory_limit: what the server buffers for viewers that connect late
            (rerun's ``--server-memory-limit``; it drops the oldest data past it).
        listen_timeout: seconds to wait for the server to listen.

    Raises:
        ServerError: no ``rerun`` binary, a port in use, or no listening in time.
    """

    def __init__(self, port: int, web_port: int = 0, memory_limit: str = "512MiB",
                 listen_timeout: float = 20.0):
        exe = rerun_cli()
        if exe is None:
            raise ServerError("the rerun executable (from rerun-sdk) was not found")
        for p in (port, web_port):
            if p and not port_free(p):
                raise ServerError(f"port {p} on 127.0.0.1 is in use (rerun_port / "
                                  "rerun_web_port)")
        self.port, self.web_port = int(port), int(web_port)
        self.cmd = [exe, "--bind", "127.0.0.1", "--port", str(port), "--server-memory-limit",
                    memory_limit]
        self.cmd += (["--serve-web", "--web-viewer-port", str(web_port)] if web_port else
                     ["--serve-grpc"])
        self.proc: subprocess.Popen | None = None
        self.exit_status: int | None = None     # set when the server has exited
        self._stopping = False
        self._started = threading.Event()
        self._start_error: BaseException | None = None
        self._thread = threading.Thread(target=self._run, name="rerun-server", daemon=True)
        self._thread.start()
        self._started.wait()
        if self._start_error is not None:
            raise ServerError(f"cannot start {exe}: {self._start_error}")
        try:
            self._wait_listening(listen_timeout)
        except ServerError:
            self.stop()
            raise

    @property
    def url(self) -> str:
        return f"rerun+http://127.0.0.1:{self.port}/proxy"

    @property
    def web_url(self) -> str:
        return (f"http://127.0.0.1:{self.web_port}/?url=rerun%2Bhttp://127.0.0.1:{self.port}"
                "/proxy" if self.web_port else "")

    @property
    def pid(self) -> int:
        return self.proc.pid

    @property
    def died(self) -> str:
        """Why the server is gone, if it went on its own while in use; "" while it runs."""
        status = self.exit_status
        if status is None or self._stopping:
            return ""
        how = (f"killed by {signal.Signals(-status).name}" if status < 0 and
               -status in signal.valid_signals() else f"exit status {status}")
        return f"the rerun server on 127.0.0.1:{self.port} stopped ({how})"

    def _run(self) -> None:
        # This thread forks the server and waits on it: the parent-death signal fires
        # when it ends, which is when the server has exited or the process is gone.
        try:
            # Its own session: a Ctrl-C at the terminal must not kill the server before the
            # sink has flushed into it; stop() ends it.
            self.proc = subprocess.Popen(self.cmd, stdin=subprocess.DEVNULL,
                                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                         start_new_session=True, preexec_fn=_in_child)
        except OSError as exc:
            self._start_error = exc
            self._started.set()
            return
        self._started.set()
        self.exit_status = self.proc.wait()

    def _wait_listening(self, timeout: float) -> None:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if self.exit_status is not None:
                raise ServerError(f"the rerun server exited with status {self.exit_status}")
            with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
                if s.connect_ex(("127.0.0.1", self.port)) == 0:
                    return
            time.sleep(0.05)
        raise ServerError(f"the rerun server did not listen on 127.0.0.1:{self.port} within "
                          f"{timeout:g} s")

    def stop(self, timeout: float = 5.0) -> None:
        """End the server (SIGTERM, then SIGKILL after ``timeout`` s) and wait for it."""
        self._stopping = True
        if self.proc is not None and self.exit_status is None:
            try:
                self.proc.terminate()
            except OSError:
                pass
            self._thread.join(timeout)
            if self._thread.is_alive():
                self.proc.kill()
        self._thread.join(timeout)
