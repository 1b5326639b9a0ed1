"""Ctrl-C in ``rabbit-pin``, in process: one line on stderr and exit status 130.

(Status 2 for a refused input is tested in ``test_cli_info.py``; a real SIGINT to a child
process in ``test_hardening.py``.)
"""

from __future__ import annotations

import argparse

from rabbit_pin.app import cli


def test_ctrl_c_exits_130(capsys) -> None:
    def run(args: argparse.Namespace) -> int:
        raise KeyboardInterrupt

    registry = {"demo": cli.Subcommand(lambda parser: None, run, "interrupted at once")}
    assert cli.main(["demo"], subcommands=registry) == 130  # 128 + SIGINT (2), as a shell says
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err == "rabbit-pin: interrupted\n"
