"""Fixtures of the umwelt package's tests: real umwelt-servers on 127.0.0.1.

Environment (CTest sets it, client/python/CMakeLists.txt):
  UMWELT_PY_PACKAGE   a directory holding the built package (put first on
                      sys.path); unset: the installed package
  UMWELT_SERVER_BIN   the umwelt-server to start
  UMWELT_CLI_BIN      the umwelt CLI (the rendering comparison)
  UMWELT_SOURCE_DIR   the clone (the examples, the flaky proxy)

Every test is bounded: SIGALRM fails one that runs for more than
TEST_SECONDS, so that nothing hangs.

    UMWELT_PY_PACKAGE=build/client/python/lib UMWELT_SERVER_BIN=build/bin/umwelt-server \\
        /usr/bin/python3 -m pytest -q -p no:cacheprovider client/python/tests
"""

import os
import signal
import subprocess
import sys
import time

import pytest

if os.environ.get("UMWELT_PY_PACKAGE"):
    sys.path.insert(0, os.path.abspath(os.environ["UMWELT_PY_PACKAGE"]))

import umwelt  # noqa: E402  pylint: disable=wrong-import-position

TEST_SECONDS = 90
HERE = os.path.dirname(os.path.abspath(__file__))
SOURCE_DIR = os.environ.get("UMWELT_SOURCE_DIR") or os.path.normpath(
    os.path.join(HERE, "..", "..", ".."))


class Overran(Exception):
    pass


@pytest.fixture(autouse=True)
def bounded():
    """Fails the test after TEST_SECONDS (SIGALRM in the main thread)."""
    def expire(_signum, _frame):
        raise Overran(f"the test ran for more than {TEST_SECONDS} s")

    previous = signal.signal(signal.SIGALRM, expire)
    signal.alarm(TEST_SECONDS)
    yield
    signal.alarm(0)
    signal.signal(signal.SIGALRM, previous)


def server_bin():
    path = os.environ.get("UMWELT_SERVER_BIN")
    if path:
        return path
    return umwelt.find_server_binary()


@pytest.fixture(scope="module")
def server():
    """An umwelt-server of the module's own (umwelt.EmbeddedServer)."""
    with umwelt.EmbeddedServer(server_bin()) as running:
        yield running


@pytest.fixture
def client(server):
    with umwelt.Client(server.address, timeout=10) as c:
        yield c


def start_server(*args):
    """An umwelt-server with flags of the test's own; the caller stops it."""
    return umwelt.EmbeddedServer(server_bin(), args=args)


def children_of(pid: int) -> list:
    """The pids of the live child processes of `pid` (from /proc)."""
    out = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat", encoding="utf-8") as f:
                fields = f.read().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid and fields[0] != "Z":
            out.append(int(entry))
    return out


def wait_for(condition, seconds: float = 5.0, what: str = "the condition"):
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        if condition():
            return
        time.sleep(0.02)
    raise AssertionError(f"{what} did not hold within {seconds} s")


def cli(address: str, *args) -> str:
    """The umwelt CLI's stdout."""
    binary = os.environ.get("UMWELT_CLI_BIN") or os.path.join(
        os.path.dirname(server_bin()), "umwelt")
    return subprocess.run([binary, "--server", address, *args], check=True, timeout=20,
                          capture_output=True, text=True).stdout
