"""Seeded fuzzing of the two untrusted inputs: walk records and URDF files.

Each of 200 random mutations of a valid record (bytes flipped, the file cut, entries
dropped, resized or of another dtype, pickled objects, metadata fields deleted or of
another type) and of a valid URDF (bytes flipped, spans cut or repeated, numbers
replaced by odd values, elements dropped) is read in-process: the only exception allowed
to escape is a ``RabbitPinError``, and each read stays under 5 s and 500 MB of traced
allocations. A handful of each also go through the command line in a bounded child
process: exit status 0, or 2 with exactly one error line.
"""

from __future__ import annotations

import json
import re
import time
import tracemalloc
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from bounded import MAX_RSS_MB, MAX_SECONDS, record_entries, run_cli, write_record

from rabbit_pin import load_biped
from rabbit_pin.exceptions import RabbitPinError
from rabbit_pin.info import format_info
from rabbit_pin.resources import urdf_path
from rabbit_pin.sim import load_result
from rabbit_pin.sim.result import load_record_robot
from rabbit_pin.viewer import animation_frames, frame_count

N_CASES = 200
N_CLI = 5
Rng = np.random.Generator


# --- record mutations --------------------------------------------------------------------


def _flip_bytes(data: bytes, rng: Rng) -> bytes:
    raw = bytearray(data)
    for i in rng.integers(0, len(raw), size=int(rng.integers(1, 20))):
        raw[i] = int(rng.integers(0, 256))
    return bytes(raw)


def _odd_value(rng: Rng) -> Any:
    choices: list[Any] = [None, True, -1, 0, 1e308, float("nan"), "x" * 5000, [], {}, [[[[1]]]],
                          "0" * 64, 2**70, -0.0, "1.0"]
    return choices[int(rng.integers(0, len(choices)))]


def _edit_metadata(entries: dict[str, np.ndarray], rng: Rng) -> None:
    meta = json.loads(str(entries["metadata"][()]))
    target = meta if rng.random() < 0.4 else meta["metadata"]
    key = sorted(target)[int(rng.integers(0, len(target)))]
    if rng.random() < 0.3:
        del target[key]
    else:
        target[key] = _odd_value(rng)
    entries["metadata"] = np.array(json.dumps(meta))


def _resize(arr: np.ndarray, rng: Rng) -> np.ndarray:
    if arr.ndim == 0:
        return np.zeros(int(rng.integers(1, 4)))
    if rng.random() < 0.5:
        rows = max(0, arr.shape[0] + int(rng.integers(-3, 4)))
        return np.resize(arr, (rows, *arr.shape[1:]))
    return np.zeros((arr.shape[0], int(rng.integers(1, 12))), dtype=arr.dtype)


def _retype(arr: np.ndarray, rng: Rng) -> np.ndarray:
    if arr.dtype.kind == "U":  # the metadata: its bytes as numbers
        return np.frombuffer(arr.tobytes()[:400], dtype=np.uint8).copy()
    kinds: list[Any] = [np.float32, np.int32, np.int8, np.complex128, np.uint64, "U3", bool]
    return arr.astype(kinds[int(rng.integers(0, len(kinds)))])


def _flip_zip_structure(data: bytes, rng: Rng) -> bytes:
    """Flip 1-3 bytes in the zip headers: a local header, or the central directory."""
    raw = bytearray(data)
    starts = [m.start() for m in re.finditer(rb"PK\x03\x04|PK\x01\x02|PK\x05\x06", data)]
    for _ in range(int(rng.integers(1, 4))):
        at = starts[int(rng.integers(0, len(starts)))] + int(rng.integers(0, 80))
        raw[min(at, len(raw) - 1)] = int(rng.integers(0, 256))
    return bytes(raw)


def mutate_record(valid: Path, out: Path, rng: Rng) -> str:
    """Write one random mutation of ``valid`` to ``out``; return what was done."""
    kind = int(rng.integers(0, 9))
    if kind == 0:
        out.write_bytes(_flip_bytes(valid.read_bytes(), rng))
        return "flip"
    if kind == 8:
        out.write_bytes(_flip_zip_structure(valid.read_bytes(), rng))
        return "flip-zip-headers"
    if kind == 1:
        data = valid.read_bytes()
        out.write_bytes(data[: int(rng.integers(0, len(data)))])
        return "cut"
    entries = record_entries(valid)
    name = sorted(entries)[int(rng.integers(0, len(entries)))]
    pickle = False
    if kind == 2:
        del entries[name]
    elif kind == 3:
        entries[name] = _resize(entries[name], rng)
    elif kind == 4:
        entries[name] = _retype(entries[name], rng)
    elif kind == 5:
        entries[name] = np.array([{"evil": 1}, None], dtype=object)
        pickle = True
    elif kind == 6:
        _edit_metadata(entries, rng)
        name = "metadata"
    else:
        entries[f"unknown_{name}"] = entries[name]  # harmless: not read
        if entries[name].ndim:
            entries[name] = entries[name][::-1].copy()  # reversed rows
    write_record(out, entries, allow_pickle=pickle)
    return f"{['flip', 'cut', 'drop', 'resize', 'retype', 'pickle', 'meta', 'extra'][kind]}:{name}"


def view_in_process(path: Path) -> None:
    """What ``rabbit-pin view`` does, without the HTML: load, bound, robot, frames."""
    result = load_result(path)
    frame_count(float(result.time[-1] - result.time[0]))
    biped = load_record_robot(result)
    animation_frames(result, nq=biped.nq)


# --- URDF mutations ----------------------------------------------------------------------

_NUMBER = re.compile(r'(?<=")-?\d+(?:\.\d+)?(?:e-?\d+)?(?=[" ])')
_ODD_NUMBERS = ("nan", "inf", "-inf", "1e308", "-1e308", "1e-320", "", "abc", "0x10", "1,5",
                "-0", "1e30", "0 0", "1 2 3 4")


def mutate_urdf(text: str, rng: Rng) -> tuple[bytes, str]:
    kind = int(rng.integers(0, 6))
    if kind == 0:
        return _flip_bytes(text.encode(), rng), "flip"
    a, b = sorted(int(x) for x in rng.integers(0, len(text), size=2))
    if kind == 1:
        return (text[:a] + text[b:]).encode(), "cut"
    if kind == 2:
        return (text[:b] + text[a:b] + text[b:]).encode(), "repeat"
    if kind == 3:
        numbers = list(_NUMBER.finditer(text))
        out = text
        for m in sorted((numbers[int(i)] for i in rng.integers(0, len(numbers), size=3)),
                        key=lambda m: -m.start()):
            odd = _ODD_NUMBERS[int(rng.integers(0, len(_ODD_NUMBERS)))]
            out = out[: m.start()] + odd + out[m.end() :]
        return out.encode(), "numbers"
    if kind == 4:
        blocks = list(re.finditer(r"  <(link|joint) .*?</\1>\n", text, flags=re.S))
        m = blocks[int(rng.integers(0, len(blocks)))]
        return (text[: m.start()] + text[m.end() :]).encode(), "drop"
    tags = ("<!DOCTYPE robot>", "<!ENTITY a 'b'>", "<" * 5, "&lol;", "<![CDATA[x]]>", "\0")
    tag = tags[int(rng.integers(0, len(tags)))]
    return (text[:a] + tag + text[a:]).encode(), "insert"


# --- the tests ----------------------------------------------------------------------------


def _survives(action: Callable[[], object], label: str) -> str:
    """Run ``action``; only a RabbitPinError may escape; time and memory stay bounded."""
    tracemalloc.reset_peak()
    start = time.perf_counter()
    try:
        action()
        outcome = "ok"
    except RabbitPinError as exc:
        assert "\n" not in str(exc), f"{label}: a message of several lines: {exc!r}"
        outcome = type(exc).__name__
    seconds = time.perf_counter() - start
    peak = tracemalloc.get_traced_memory()[1] / 2**20
    assert seconds < MAX_SECONDS, f"{label}: {seconds:.2f} s"
    assert peak < MAX_RSS_MB, f"{label}: {peak:.0f} MB"
    return outcome


@pytest.fixture
def traced():
    tracemalloc.start()
    yield
    tracemalloc.stop()


def test_mutated_records_raise_only_rabbit_pin_errors(saved_walk, tmp_path, traced) -> None:
    rng = np.random.default_rng(20240610)
    outcomes: dict[str, int] = {}
    for i in range(N_CASES):
        path = tmp_path / f"m{i}.npz"
        label = f"record mutation {i} ({mutate_record(saved_walk, path, rng)})"
        outcome = _survives(lambda p=path: view_in_process(p), label)
        outcomes[outcome] = outcomes.get(outcome, 0) + 1
        path.unlink()
    print("record mutations:", outcomes)
    # the mutations reach the checks: most are refused, a few (an extra entry) are harmless
    assert outcomes.get("ResultFileError", 0) > N_CASES // 2, outcomes
    assert set(outcomes) <= {"ok", "ResultFileError", "RobotMismatchError"}, outcomes


def test_mutated_urdfs_raise_only_rabbit_pin_errors(tmp_path, traced) -> None:
    rng = np.random.default_rng(20240611)
    text = urdf_path().read_text()
    path = tmp_path / "m.urdf"
    outcomes: dict[str, int] = {}
    for i in range(N_CASES):
        data, what = mutate_urdf(text, rng)
        path.write_bytes(data)
        label = f"URDF mutation {i} ({what})"
        outcome = _survives(lambda p=path: format_info(load_biped(p)), label)
        outcomes[outcome] = outcomes.get(outcome, 0) + 1
    print("URDF mutations:", outcomes)
    assert sum(n for k, n in outcomes.items() if k != "ok") > N_CASES // 2, outcomes


def _one_line_or_success(done: Any, label: str) -> None:
    done.assert_bounded()
    if done.returncode == 0:
        return
    assert done.returncode == 2, (label, done.returncode, done.stderr[-500:])
    lines = done.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("rabbit-pin: error: "), (label, lines[:5])


def test_a_few_mutated_records_through_the_command_line(saved_walk, tmp_path) -> None:
    rng = np.random.default_rng(7)
    for i in range(N_CLI):
        path = tmp_path / f"m{i}.npz"
        what = mutate_record(saved_walk, path, rng)
        done = run_cli("view", str(path), "--html", str(tmp_path / "f.html"), cwd=tmp_path)
        _one_line_or_success(done, f"record mutation {i} ({what})")


def test_a_few_mutated_urdfs_through_the_command_line(tmp_path) -> None:
    rng = np.random.default_rng(8)
    text = urdf_path().read_text()
    for i in range(N_CLI):
        data, what = mutate_urdf(text, rng)
        path = tmp_path / f"m{i}.urdf"
        path.write_bytes(data)
        _one_line_or_success(run_cli("info", "--urdf", str(path), cwd=tmp_path),
                             f"URDF mutation {i} ({what})")
