"""Helpers of the tests of bad input: bounded child processes of the CLI, raw record files.

:func:`run_cli` runs ``python -m rabbit_pin.app.cli ARGS`` in a child process under an
address-space limit (``RLIMIT_AS``) and a wall-clock timeout, and returns its exit status,
output, wall time and peak resident memory: ``os.wait4``'s ``ru_maxrss`` for that child
alone (``RUSAGE_CHILDREN`` would mix every child the test process ever had). Tests import
it as ``from bounded import run_cli`` (pytest puts ``tests/`` on the path).

:func:`record_entries` and :func:`write_record` read and write the entries of a record
file as they are, so that tests can damage them in any way (other dtypes, pickles).

A child starts with SIGINT at its default disposition (:func:`sigint_as_in_a_terminal`),
as a command typed at a terminal does: a test process started with SIGINT ignored (a
background job of a non-interactive shell) passes that on to its children through
``exec``, and a child that ignores SIGINT never sees the Ctrl-C a test sends it.
"""

from __future__ import annotations

import os
import re
import resource
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import IO

import numpy as np

#: The bounds every bad input must stay within (the issue's rule): resident memory and time.
MAX_RSS_MB = 500.0
MAX_SECONDS = 5.0
#: Address space given to a child: a safety net far above MAX_RSS_MB (Python, NumPy and
#: Pinocchio reserve much more virtual memory than they touch), so that a runaway
#: allocation fails in the child instead of swapping the machine.
CHILD_ADDRESS_SPACE = 3 * 2**30


@dataclass(frozen=True)
class Finished:
    """A child process that ran to its end (or was killed at its timeout)."""

    returncode: int
    stdout: str
    stderr: str
    seconds: float
    peak_rss_mb: float
    timed_out: bool

    @property
    def error_lines(self) -> list[str]:
        return self.stderr.splitlines()

    def assert_bounded(self) -> None:
        assert not self.timed_out, f"still running after {self.seconds:.1f} s"
        assert self.seconds < MAX_SECONDS, f"took {self.seconds:.2f} s"
        assert self.peak_rss_mb < MAX_RSS_MB, f"peak RSS {self.peak_rss_mb:.0f} MB"
        assert "Traceback" not in self.stderr, self.stderr[-2000:]

    def assert_one_error_line(self, pattern: str = "") -> str:
        """Exit status 2, nothing on stdout, exactly one ``rabbit-pin: error:`` line."""
        self.assert_bounded()
        assert self.returncode == 2, (self.returncode, self.stderr[-2000:])
        assert self.stdout == "", self.stdout[-2000:]
        lines = self.error_lines
        assert len(lines) == 1 and lines[0].startswith("rabbit-pin: error: "), lines[:6]
        assert re.search(pattern, lines[0], re.IGNORECASE), (pattern, lines[0])
        return lines[0]


@dataclass
class Child:
    """A started child process and the files its output goes to."""

    proc: subprocess.Popen[bytes]
    out: IO[bytes]
    err: IO[bytes]
    started: float


def sigint_as_in_a_terminal() -> None:
    """In a child, before ``exec``: SIGINT at its default, so that Python turns it into
    ``KeyboardInterrupt`` whatever disposition the test process inherited."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def start_cli(*args: str, cwd: Path, env: dict[str, str] | None = None) -> Child:
    """Start ``python -m rabbit_pin.app.cli ARGS`` under :data:`CHILD_ADDRESS_SPACE`,
    SIGINT at its default (:func:`sigint_as_in_a_terminal`)."""

    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (CHILD_ADDRESS_SPACE, CHILD_ADDRESS_SPACE))
        sigint_as_in_a_terminal()

    out, err = tempfile.TemporaryFile(), tempfile.TemporaryFile()
    proc = subprocess.Popen(
        [sys.executable, "-m", "rabbit_pin.app.cli", *args],
        cwd=cwd,
        env={**os.environ, **(env or {})},
        stdin=subprocess.DEVNULL,
        stdout=out,
        stderr=err,
        preexec_fn=limit,
    )
    return Child(proc, out, err, time.monotonic())


def read_output(stream: IO[bytes]) -> str:
    stream.flush()
    stream.seek(0)
    return stream.read().decode("utf-8", "replace")


def finish(child: Child, timeout: float) -> Finished:
    """Wait for the child (killing it at ``timeout``); its own peak RSS from ``os.wait4``."""
    deadline = child.started + timeout
    timed_out = False
    while True:
        pid, status, usage = os.wait4(child.proc.pid, os.WNOHANG)
        if pid:
            break
        if time.monotonic() > deadline:
            timed_out = True
            os.kill(child.proc.pid, signal.SIGKILL)
            _, status, usage = os.wait4(child.proc.pid, 0)
            break
        time.sleep(0.01)
    seconds = time.monotonic() - child.started
    child.proc.returncode = os.waitstatus_to_exitcode(status)
    stdout, stderr = read_output(child.out), read_output(child.err)
    child.out.close()
    child.err.close()
    return Finished(
        returncode=child.proc.returncode,
        stdout=stdout,
        stderr=stderr,
        seconds=seconds,
        peak_rss_mb=usage.ru_maxrss / 1024.0,
        timed_out=timed_out,
    )


def run_cli(
    *args: str, cwd: Path, timeout: float = 3 * MAX_SECONDS, env: dict[str, str] | None = None
) -> Finished:
    """Run the command line to its end in a bounded child; see :class:`Finished`."""
    return finish(start_cli(*args, cwd=cwd, env=env), timeout)


def record_entries(record: Path) -> dict[str, np.ndarray]:
    """The entries of a (valid) record file, by name."""
    with np.load(record, allow_pickle=False) as npz:
        return {k: npz[k] for k in npz.files}


def write_record(path: Path, entries: dict[str, np.ndarray], allow_pickle: bool = False) -> Path:
    """Write ``entries`` as an ``.npz`` archive, whatever they are (pickles if allowed)."""
    import zipfile

    with zipfile.ZipFile(path, "w") as archive:
        for key, value in entries.items():
            with archive.open(f"{key}.npy", "w") as member:
                np.lib.format.write_array(member, value, allow_pickle=allow_pickle)
    return path
