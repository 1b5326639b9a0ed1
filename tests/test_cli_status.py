"""Ctrl-C in ``rabbit-pin``, in process: one line on stderr and exit status 130; output
whose reader has gone (``| head``): quietly, status 141.

(Status 2 for a refused input is tested in ``test_cli_info.py``; a real SIGINT to a child
process in ``test_hardening.py``.)
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys

import pytest

from rabbit_pin.app import cli


def test_ctrl_c_exits_130(capsys) -> None:
    def run(args: argparse.Namespace) -> int:
        raise KeyboardInterrupt

    registry = {"demo": cli.Subcommand(lambda parser: None, run, "interrupted at once")}
    assert cli.main(["demo"], subcommands=registry) == 130  # 128 + SIGINT (2), as a shell says
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err == "rabbit-pin: interrupted\n"


def test_a_closed_output_pipe_exits_141_quietly(monkeypatch, capfd) -> None:
    # stdout is a pipe whose reader is gone: writing to it fails with EPIPE
    read_end, write_end = os.pipe()
    os.close(read_end)
    closed = os.fdopen(write_end, "w")
    monkeypatch.setattr(sys, "stdout", closed)

    def run(args: argparse.Namespace) -> int:
        for i in range(100):
            print(f"line {i}")
        return 0

    registry = {"demo": cli.Subcommand(lambda parser: None, run, "prints into a closed pipe")}
    assert cli.main(["demo"], subcommands=registry) == 141  # 128 + SIGPIPE (13)
    closed.write("still going nowhere\n")  # the pipe's descriptor now leads to /dev/null
    closed.flush()
    closed.close()
    assert capfd.readouterr().err == ""


def test_check_into_head_has_no_traceback(tmp_path) -> None:
    # the real command, its output cut after one line by the reader
    proc = subprocess.Popen([sys.executable, "-m", "rabbit_pin.app.cli", "check",
                             "--no-reach-check"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=tmp_path)
    assert proc.stdout is not None and proc.stderr is not None
    proc.stdout.close()  # before it writes anything: every write fails
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=120) == 141
    assert "Traceback" not in err and "BrokenPipeError" not in err, err


# --- a Ctrl-C while the command's modules are still importing ---------------------------

#: A child that runs the console script's main, with SIGINT sent to itself when Pinocchio
#: starts to import (half-way through the command's imports, at the same point every run).
_INTERRUPTED_IMPORT = """
import os, signal, sys
signal.signal(signal.SIGINT, signal.default_int_handler)

class Interrupt:
    def find_spec(self, name, path=None, target=None):
        if name == "pinocchio":
            os.kill(os.getpid(), signal.SIGINT)
        return None

from rabbit_pin._entry import main
assert "numpy" not in sys.modules and "pinocchio" not in sys.modules, "the entry is light"
sys.meta_path.insert(0, Interrupt())
sys.exit(main())
"""


def test_ctrl_c_while_the_command_imports_exits_130_in_one_line(tmp_path) -> None:
    proc = subprocess.run([sys.executable, "-c", _INTERRUPTED_IMPORT, "info"],
                          capture_output=True, text=True, cwd=tmp_path, timeout=120)
    assert proc.returncode == 130, proc.stderr
    assert proc.stderr == "rabbit-pin: interrupted\n" and proc.stdout == ""


def test_the_console_entry_agrees_with_the_command_line() -> None:
    from rabbit_pin import _entry

    assert (_entry.PROG, _entry.EXIT_INTERRUPTED) == (cli.PROG, cli.EXIT_INTERRUPTED)


def test_the_package_s_names_load_on_first_use() -> None:
    import rabbit_pin

    assert set(rabbit_pin.__all__) <= set(dir(rabbit_pin))
    for name in rabbit_pin.__all__:
        assert getattr(rabbit_pin, name) is not None
    with pytest.raises(AttributeError, match="no_such_name"):
        rabbit_pin.no_such_name  # noqa: B018
    assert rabbit_pin.model.load_biped is rabbit_pin.load_biped  # submodules, as before
