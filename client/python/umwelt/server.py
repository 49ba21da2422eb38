"""An umwelt-server of this process's own, on 127.0.0.1 (the envs' default).

    with umwelt.EmbeddedServer() as server:
        client = umwelt.Client(server.address)

The binary is, in this order: the `binary` argument, $UMWELT_SERVER_BIN,
build/bin/umwelt-server of the build tree the package was imported from or
of the clone it was built from, then umwelt-server on PATH.
"""

from __future__ import annotations

import atexit
import os
import select
import shutil
import signal
import subprocess
import tempfile
import threading
import time

from umwelt import errors

__all__ = ["EmbeddedServer", "find_server_binary"]

_NAME = "umwelt-server"


def _candidates():
    """(where, path) pairs to look at after the argument and the variable."""
    here = os.path.dirname(os.path.abspath(__file__))
    # A build tree's copy of the package: <build>/client/python/lib/umwelt.
    if here.endswith(os.path.join("client", "python", "lib", "umwelt")):
        yield "the build tree", os.path.join(here, "..", "..", "..", "..", "bin", _NAME)
    try:
        from umwelt import _build_info  # pylint: disable=import-outside-toplevel
        yield "the clone the package was built from", os.path.join(
            _build_info.SOURCE_ROOT, "build", "bin", _NAME)
    except ImportError:
        pass
    yield "PATH", shutil.which(_NAME) or _NAME


def find_server_binary(binary=None) -> str:
    """The umwelt-server to start; FileNotFoundError saying where it looked
    and how to point at one."""
    if binary is not None:
        path = os.fspath(binary)
        if not (os.path.isfile(path) and os.access(path, os.X_OK)):
            raise FileNotFoundError(f"umwelt-server: {path} is not an executable file")
        return path
    variable = os.environ.get("UMWELT_SERVER_BIN")
    if variable:
        if not (os.path.isfile(variable) and os.access(variable, os.X_OK)):
            raise FileNotFoundError(f"umwelt-server: UMWELT_SERVER_BIN={variable} is not an "
                                    "executable file")
        return variable
    looked = []
    for where, path in _candidates():
        path = os.path.normpath(path)
        if os.path.isfile(path) and os.access(path, os.X_OK):
            return path
        looked.append(f"{path} ({where})")
    raise FileNotFoundError(
        "umwelt-server not found: build it (cmake --build --preset release --target "
        "umwelt-server), then set UMWELT_SERVER_BIN=/path/to/umwelt-server, put it on PATH, "
        "or pass server=HOST:PORT of a running server; looked at " + ", ".join(looked or ["PATH"]))


class EmbeddedServer:
    """An umwelt-server child process listening on 127.0.0.1:<a free port>,
    started by the constructor, which returns once it listens (`address`).
    It records nothing unless given a record_dir.

    The object owns the process: stop() (or leaving a `with` block, or this
    process's exit through atexit) ends it with SIGTERM, then SIGKILL after
    `grace` seconds; should this process die without that, the server's
    --parent-pid ends it. stop() twice is harmless, and a forked child of
    this process never stops its parent's server. Thread-safe.

    args: further umwelt-server flags. The defaults suit one process's own
    use: --max-experiments-per-second 0 (a vector env sends many),
    --max-sessions 4096, --session-ttl 30 (an ended session is forgotten
    after 30 s).
    """

    def __init__(self, binary=None, *, args=(), record_dir=None,
                 startup_timeout: float = 15.0, log_level: str = "warn"):
        self.binary = find_server_binary(binary)
        self._lock = threading.Lock()
        self._owner = os.getpid()
        self._stderr = tempfile.TemporaryFile()  # pylint: disable=consider-using-with
        recording = ["--no-record"] if record_dir is None else ["--record-dir",
                                                                os.fspath(record_dir)]
        command = [self.binary, "--listen", "127.0.0.1:0", *recording,
                   "--parent-pid", str(os.getpid()), "--log-level", log_level,
                   "--max-experiments-per-second", "0", "--max-sessions", "4096",
                   "--session-ttl", "30", *map(str, args)]
        # A session of its own: a Ctrl-C at the terminal reaches this process,
        # which stops the server in order, and not the server first.
        self._process = subprocess.Popen(  # pylint: disable=consider-using-with
            command, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=self._stderr,
            start_new_session=True)
        self.pid = self._process.pid
        atexit.register(self.stop)
        try:
            self.address = self._read_address(startup_timeout)
        except BaseException:
            self.stop()
            raise

    def _read_address(self, timeout: float) -> str:
        """The HOST:PORT of the first stdout line, "listening on HOST:PORT"."""
        fd = self._process.stdout.fileno()
        line = b""
        deadline = time.monotonic() + timeout
        while not line.endswith(b"\n"):
            left = deadline - time.monotonic()
            if left <= 0:
                raise errors.ServerExited(_NAME, f"{self.binary} did not say where it listens "
                                                 f"within {timeout:g} s")
            ready, _, _ = select.select([fd], [], [], left)
            if not ready:
                continue
            chunk = os.read(fd, 256)
            if not chunk:
                self._process.wait(timeout=5)
                raise errors.ServerExited(_NAME, f"{self.binary} exited with status "
                                                 f"{self._process.returncode} before listening: "
                                                 f"{self.stderr_tail()}")
            line += chunk
        first = line.split(b"\n", 1)[0].decode(errors="replace")
        if not first.startswith("listening on "):
            raise errors.ServerExited(_NAME, f"{self.binary} printed {first!r} instead of "
                                             "'listening on HOST:PORT'")
        return first[len("listening on "):].strip()

    def running(self) -> bool:
        """Whether the process is still running."""
        return self._process.poll() is None

    @property
    def returncode(self):
        """The exit status once it has ended (negative: the signal), else None."""
        return self._process.poll()

    def stderr_tail(self, limit: int = 2000) -> str:
        """The end of what the server wrote to stderr."""
        try:
            self._stderr.seek(0, os.SEEK_END)
            size = self._stderr.tell()
            self._stderr.seek(max(0, size - limit))
            return self._stderr.read().decode(errors="replace").strip()
        except (OSError, ValueError):
            return ""

    def stop(self, grace: float = 5.0) -> None:
        """SIGTERM, then SIGKILL after `grace` seconds; waits for the end."""
        with self._lock:
            if os.getpid() != self._owner:
                return
            atexit.unregister(self.stop)
            if self._process.poll() is None:
                self._process.send_signal(signal.SIGTERM)
                try:
                    self._process.wait(timeout=grace)
                except subprocess.TimeoutExpired:
                    self._process.kill()
                    self._process.wait()
            if self._process.stdout is not None:
                self._process.stdout.close()
            self._stderr.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.stop()

    def __repr__(self):
        state = "running" if self.running() else f"ended ({self.returncode})"
        return f"umwelt.EmbeddedServer({self.address if hasattr(self, 'address') else '?'}, " \
               f"pid {self.pid}, {state})"
