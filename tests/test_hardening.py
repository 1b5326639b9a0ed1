"""Issue #10: bad input is refused before it costs anything; a saved record is never trusted.

One test (or one parametrized case) per row of the issue's table. Command-line cases run
``python -m rabbit_pin.app.cli`` in a child process under an address-space limit and a
timeout (``run_cli``, see ``bounded.py``) and assert exit status 2, nothing on stdout,
exactly one ``rabbit-pin: error:`` line, and the bounds: under 500 MB of resident memory
and 5 s. For scale, ``rabbit-pin info`` itself (importing Pinocchio) takes about 0.9 s and
175 MB (``test_baseline_of_a_good_command``). In-process cases assert the typed exception
and the same bounds on time and on traced allocations.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import signal
import time
import tracemalloc
import zipfile
import zlib
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
import psutil
import pytest
from bounded import (
    MAX_RSS_MB,
    MAX_SECONDS,
    finish,
    read_output,
    record_entries,
    run_cli,
    start_cli,
)

from rabbit_pin import load_biped, viewer
from rabbit_pin.app import MAX_STEPS, simulation_options, walk
from rabbit_pin.app.cli import build_parser
from rabbit_pin.exceptions import (
    InertialParameterError,
    ParameterError,
    ParameterTypeError,
    RabbitPinError,
    ResultFileError,
    RobotMismatchError,
    URDFError,
)
from rabbit_pin.gait import MAX_SAMPLES_PER_STEP, GaitParameters
from rabbit_pin.info import format_info
from rabbit_pin.model import MAX_URDF_BYTES
from rabbit_pin.resources import urdf_path
from rabbit_pin.scenario import standing_start
from rabbit_pin.sim import load_result
from rabbit_pin.sim.result import load_record_robot

RABBIT = urdf_path()
WESTERVELT = urdf_path("westervelt_example.urdf")


@contextmanager
def bounded_in_process() -> Iterator[None]:
    """The block takes under 5 s and allocates (Python and NumPy) under 500 MB at its peak."""
    tracemalloc.start()
    start = time.perf_counter()
    try:
        yield
    finally:
        seconds = time.perf_counter() - start
        peak = tracemalloc.get_traced_memory()[1] / 2**20
        tracemalloc.stop()
    assert seconds < MAX_SECONDS, f"took {seconds:.2f} s"
    assert peak < MAX_RSS_MB, f"allocated {peak:.0f} MB at the peak"


# --- records to damage --------------------------------------------------------------------


def _meta(arrays: dict[str, np.ndarray]) -> dict[str, Any]:
    meta: dict[str, Any] = json.loads(str(arrays["metadata"][()]))
    return meta


def rewrite(record: Path, out: Path, edit_meta: Callable[[dict[str, Any]], Any] | None = None,
            **arrays: np.ndarray) -> Path:
    """Copy ``record`` with some arrays replaced and the metadata JSON edited in place."""
    data = record_entries(record)
    data.update(arrays)
    if edit_meta is not None:
        meta = _meta(data)
        edit_meta(meta)
        data["metadata"] = np.array(json.dumps(meta))
    np.savez(out, **data)
    return out


def add_zero_bomb(record: Path, out: Path, member: str, gib: int) -> Path:
    """Append a deflated member of ``gib`` GiB of zeros (about 1 MB per GiB in the file).

    The compressed stream is one 16 MiB block of zeros after a full flush, repeated: the
    same bytes each time, so the file is written in milliseconds. The member's CRC is left
    at 0: a reader that decompressed it would spend the memory and time first.
    """
    chunk = b"\0" * (1 << 24)
    deflate = zlib.compressobj(9, zlib.DEFLATED, -15)
    first = deflate.compress(chunk) + deflate.flush(zlib.Z_FULL_FLUSH)
    rest = deflate.compress(chunk) + deflate.flush(zlib.Z_FULL_FLUSH)
    n = gib * 64
    shutil.copy(record, out)
    with zipfile.ZipFile(out, "a") as archive:
        info = zipfile.ZipInfo(member)
        info.compress_type = zipfile.ZIP_DEFLATED
        with archive.open(info, "w", force_zip64=True) as w:
            raw: Any = w
            raw._fileobj.write(first)
            for _ in range(n - 1):
                raw._fileobj.write(rest)
            raw._file_size = n << 24
            raw._compress_size = len(first) + (n - 1) * len(rest)
    return out


def test_baseline_of_a_good_command(tmp_path: Path) -> None:
    """What importing Pinocchio and loading RABBIT costs: the floor under every bound."""
    done = run_cli("info", cwd=tmp_path)
    assert done.returncode == 0 and "total mass: 32.0000 kg" in done.stdout
    done.assert_bounded()


# --- 1. bounded cost, checked before any work -------------------------------------------------


@pytest.mark.parametrize("sample_time", [1e-3, 1e-6])
def test_too_fine_a_sample_time_is_refused_by_the_gait(sample_time: float) -> None:
    with bounded_in_process(), pytest.raises(ParameterError) as info:
        GaitParameters(sample_time=sample_time)
    assert info.value.name == "step_time/sample_time"
    assert f"at most {MAX_SAMPLES_PER_STEP} controller samples" in str(info.value)


def test_the_sample_bound_is_exactly_n_max() -> None:
    assert GaitParameters(sample_time=1.2 / MAX_SAMPLES_PER_STEP).samples_per_step == 240
    with pytest.raises(ParameterError, match="at most 240"):
        GaitParameters(step_time=1.205, sample_time=0.005)  # N = 241


@pytest.mark.parametrize(("sample_time", "suggested"), [(0.07, (17, 18)), (0.045, (26, 27)),
                                                       (0.9, (2,)), (1.2 / 240.3, (240,))])
def test_a_sample_time_that_does_not_divide_the_step_names_ones_that_do(
        sample_time: float, suggested: tuple[int, ...]) -> None:
    with pytest.raises(ParameterError, match="must be an integer of at least 2") as info:
        GaitParameters(step_time=1.2, sample_time=sample_time)
    assert f"(N = {' or '.join(map(str, suggested))})" in str(info.value)
    for N in suggested:  # each one suggested, and accepted
        assert f"{1.2 / N:.12g} s" in str(info.value)
        assert GaitParameters(step_time=1.2, sample_time=float(f"{1.2 / N:.12g}")
                              ).samples_per_step == N


def test_the_torso_rate_is_refused_in_the_unit_it_was_typed_in(tmp_path: Path) -> None:
    done = run_cli("walk", "--torso-rate", "1e3", "--steps", "1", cwd=tmp_path)
    done.assert_one_error_line(r"--torso-rate=1000\.0: must be at most 360°/s in magnitude")
    done = run_cli("walk", "--torso-rate", "nan", "--steps", "1", cwd=tmp_path)
    done.assert_one_error_line(r"--torso-rate=nan: must be a finite number \[°/s\]")


def test_walk_with_a_1ms_sample_time_is_refused_at_once(tmp_path: Path) -> None:
    done = run_cli("walk", "--sample-time", "0.001", "--steps", "1", cwd=tmp_path)
    done.assert_one_error_line(r"step_time/sample_time=1200\.0: at most 240 .*at least 0\.005 s")


def test_a_frame_count_beyond_the_bound_is_refused_before_the_walk(tmp_path) -> None:
    html = tmp_path / "f.html"
    done = run_cli("walk", "--steps", "1", "--rate", "1e-9", "--html", str(html), cwd=tmp_path)
    done.assert_one_error_line(r"rate=1e-09: .* frames, more than the 20000 allowed")
    assert not html.exists()


def test_a_record_lasting_1e9_s_is_refused_by_view(saved_walk, tmp_path) -> None:
    time_ = record_entries(saved_walk)["time"].copy()
    time_[-1] = 1e9
    record = rewrite(saved_walk, tmp_path / "long.npz", time=time_)
    done = run_cli("view", str(record), "--html", str(tmp_path / "f.html"), cwd=tmp_path)
    done.assert_one_error_line(r"would have 30000000001 frames, more than the 20000 allowed")


def test_a_zip_bomb_entry_is_never_read(saved_walk, tmp_path: Path) -> None:
    """An extra 4 GiB entry in a 4.3 MB record: the known entries are read, and only them."""
    bomb = add_zero_bomb(saved_walk, tmp_path / "bomb.npz", "extra.npy", gib=4)
    assert bomb.stat().st_size < 8e6
    with bounded_in_process():
        assert load_result(bomb) == load_result(saved_walk)
    html = tmp_path / "f.html"
    done = run_cli("view", str(bomb), "--html", str(html), cwd=tmp_path)
    done.assert_bounded()
    assert done.returncode == 0 and html.stat().st_size > 1000, done.stderr


def test_a_zip_bomb_in_a_known_entry_is_refused_from_its_header(saved_walk, tmp_path) -> None:
    """A known entry whose zip directory declares 4 GiB is refused before it is read."""
    source = record_entries(saved_walk)
    record = tmp_path / "without_time.npz"
    np.savez(record, **{k: v for k, v in source.items() if k != "time"})
    bomb = add_zero_bomb(record, tmp_path / "bomb.npz", "time.npy", gib=4)
    refused = "entry 'time' holds 4294967296 bytes"
    with bounded_in_process(), pytest.raises(ResultFileError, match=refused):
        load_result(bomb)


@pytest.mark.parametrize(
    ("edit", "fragment"),
    [
        (lambda m: m.__setitem__("metadata", "a string"), "metadata must be an object"),
        (lambda m: m["metadata"].__setitem__("urdf", 123), "metadata.urdf must be a non-empty"),
        (lambda m: m["metadata"].__setitem__("urdf", ["a"]), "metadata.urdf must be a non-empty"),
        (lambda m: m["metadata"].pop("urdf"), "metadata has no field 'urdf'"),
        (lambda m: m["metadata"].pop("urdf_sha256"), "no field 'urdf_sha256'"),
    ],
    ids=["metadata-string", "urdf-123", "urdf-list", "no-urdf", "no-sha256"],
)
def test_bad_metadata_is_one_line(saved_walk, tmp_path, edit, fragment) -> None:
    record = rewrite(saved_walk, tmp_path / "bad.npz", edit)
    done = run_cli("view", str(record), "--html", str(tmp_path / "f.html"), cwd=tmp_path)
    done.assert_one_error_line("is a damaged walk record .*" + fragment)


@pytest.fixture
def own_robot(tmp_path: Path) -> Path:
    """A URDF of its own (RABBIT plus a comment, so not byte-identical to the shipped one)."""
    path = tmp_path / "robots" / "my_rabbit.urdf"
    path.parent.mkdir()
    path.write_text(RABBIT.read_text() + "<!-- my copy -->\n")
    return path


@pytest.fixture
def own_record(own_robot: Path, tmp_path: Path) -> Path:
    record = tmp_path / "mine.npz"
    walk(load_biped(own_robot), steps=1).result.save(record)
    return record


def test_a_record_naming_another_robot_draws_its_own(saved_walk, tmp_path: Path) -> None:
    """The record's path points at Westervelt, its SHA-256 is RABBIT's: RABBIT is drawn."""
    record = rewrite(
        saved_walk, tmp_path / "renamed.npz", lambda m: m["metadata"].update(urdf=str(WESTERVELT))
    )
    biped = load_record_robot(load_result(record))
    assert biped.name == "rabbit" and biped.urdf == RABBIT
    page = tmp_path / "f.html"
    done = run_cli("view", str(record), "--html", str(page), cwd=tmp_path)
    done.assert_bounded()
    # the command accepts the record (the robot it loads is load_record_robot's, asserted
    # above; both URDFs draw 7 visuals, so the page alone would not tell them apart)
    assert done.returncode == 0 and page.is_file(), done.stderr


def test_a_changed_urdf_is_refused(own_robot, own_record, tmp_path) -> None:
    heavier = own_robot.read_text().replace('<mass value="12.0"/>', '<mass value="13"/>')
    own_robot.write_text(heavier)
    with pytest.raises(RobotMismatchError, match="has changed since the walk"):
        load_record_robot(load_result(own_record))
    done = run_cli("view", str(own_record), "--html", str(tmp_path / "f.html"), cwd=tmp_path)
    done.assert_one_error_line(r"my_rabbit\.urdf' has changed since the walk .*--urdf PATH")


def test_another_robot_given_with_urdf_is_refused(own_record, tmp_path) -> None:
    done = run_cli("view", str(own_record), "--urdf", str(WESTERVELT), "--html",
                   str(tmp_path / "f.html"), cwd=tmp_path)
    done.assert_one_error_line(r"westervelt_example\.urdf' .* is not the robot of this record")


def test_a_moved_urdf_is_found_with_urdf(own_robot, own_record, tmp_path) -> None:
    moved = tmp_path / "elsewhere.urdf"
    own_robot.rename(moved)
    html = tmp_path / "f.html"
    done = run_cli("view", str(own_record), "--html", str(html), cwd=tmp_path)
    done.assert_one_error_line(r"my_rabbit\.urdf' is missing; .*--urdf PATH")
    done = run_cli("view", str(own_record), "--urdf", str(moved), "--html", str(html),
                   cwd=tmp_path)
    done.assert_bounded()
    assert done.returncode == 0 and html.stat().st_size > 1000, done.stderr


def test_the_shipped_robot_is_found_after_the_install_moved(saved_walk, tmp_path) -> None:
    record = rewrite(saved_walk, tmp_path / "old_install.npz",
                     lambda m: m["metadata"].update(urdf="/old/site-packages/rabbit.urdf"))
    assert load_record_robot(load_result(record)).urdf == RABBIT


def test_a_record_of_bolt_loads_bolt_as_it_was_loaded(tmp_path: Path) -> None:
    """Bolt needs its hip abductions locked: the record says so, and the viewer needs nothing."""
    from rabbit_pin.robots import load_robot

    bolt = load_robot("bolt")
    record = tmp_path / "bolt.npz"
    walk(bolt, steps=1).result.save(record)
    meta = load_result(record).metadata
    assert meta["locked"] == [["FL_HAA", 0.0], ["FR_HAA", 0.0]]
    assert meta["feet"] == ["FL_FOOT", "FR_FOOT"] and meta["dropped"] == list(bolt.dropped)
    again = load_record_robot(load_result(record))
    assert (again.urdf_sha256, again.locked, again.nq) == (bolt.urdf_sha256, bolt.locked, 7)
    assert [leg.foot_frame_name for leg in again.legs] == ["FL_FOOT", "FR_FOOT"]
    assert again.total_mass == bolt.total_mass
    html = tmp_path / "bolt.html"
    done = run_cli("view", str(record), "--html", str(html), cwd=tmp_path, timeout=60)
    assert done.returncode == 0 and html.stat().st_size > 1000, done.stderr
    # an installation that moved: Bolt comes from example-robot-data, not from urdf/
    moved = rewrite(record, tmp_path / "moved.npz", lambda m: m["metadata"].update(
        urdf="/old/venv/bolt_description/robots/bolt.urdf"))
    assert load_record_robot(load_result(moved)).urdf_sha256 == bolt.urdf_sha256
    # the record says how its robot was reduced: --feet alone would load another robot
    done = run_cli("view", str(record), "--feet", "FL_FOOT,FR_FOOT", "--html", str(html),
                   cwd=tmp_path)
    done.assert_one_error_line(r"--lock/--feet.*apply to the robot given by --robot or --urdf")
    # with the locks removed from the record, the loader says what is missing
    bare = rewrite(record, tmp_path / "bare.npz", lambda m: m["metadata"].update(locked=[]))
    with pytest.raises(RabbitPinError, match="lock the joints that do not turn about"):
        load_record_robot(load_result(bare))


def test_a_version_1_record_says_why_it_is_refused(saved_walk, tmp_path: Path) -> None:
    def to_version_1(meta: dict[str, Any]) -> None:
        meta["format_version"] = 1
        del meta["metadata"]["urdf_sha256"]

    record = rewrite(saved_walk, tmp_path / "v1.npz", to_version_1)
    with pytest.raises(ResultFileError, match="version 1 walk record, which does not name its"):
        load_result(record)


def test_a_300_mb_urdf_is_refused_without_reading_it(tmp_path: Path) -> None:
    text = RABBIT.read_text()
    head, tail = text.split("</robot>")
    path = tmp_path / "huge.urdf"
    with open(path, "w") as f:
        f.write(head + "<!--")
        block = "x" * 2**20
        for _ in range(300):
            f.write(block)
        f.write("-->\n</robot>" + tail)
    done = run_cli("info", "--urdf", str(path), cwd=tmp_path)
    done.assert_one_error_line(r"has 31\d{7} bytes, more than the 10485760 \(10 MiB\)")
    path.unlink()


def test_a_urdf_just_under_the_size_bound_loads(tmp_path: Path) -> None:
    text = RABBIT.read_text()
    filler = "x" * (MAX_URDF_BYTES - len(text.encode()) - 20)
    path = tmp_path / "big.urdf"
    path.write_text(text.replace("</robot>", f"<!--{filler}-->\n</robot>"))
    assert MAX_URDF_BYTES - 30 < path.stat().st_size <= MAX_URDF_BYTES
    done = run_cli("info", "--urdf", str(path), cwd=tmp_path)
    done.assert_bounded()
    assert done.returncode == 0 and "total mass: 32.0000 kg" in done.stdout, done.stderr


def test_a_doctype_in_a_comment_is_not_a_declaration(tmp_path: Path) -> None:
    path = tmp_path / "commented.urdf"
    path.write_text(RABBIT.read_text().replace(
        '<robot name="rabbit">', '<!-- <!DOCTYPE robot> <!ENTITY x "y"> -->\n<robot name="rabbit">'
    ))
    assert load_biped(path).name == "rabbit"
    done = run_cli("info", "--urdf", str(path), cwd=tmp_path)
    done.assert_bounded()
    assert done.returncode == 0 and done.stderr == "", done.stderr


def _rabbit_with(old: str, new: str) -> str:
    text = RABBIT.read_text()
    assert old in text
    return text.replace(old, new, 1)


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        (lambda: _rabbit_with('<mass value="12.0"/>', '<mass value="nan"/>'),
         r"link 'torso': <mass value='nan'> must be a finite number"),
        (lambda: _rabbit_with('iyy="1.33"', 'iyy="nan"'),
         r"link 'torso': <inertia iyy='nan'> must be a finite number"),
        (lambda: _rabbit_with('<axis xyz="0 1 0"/>', '<axis xyz="0 inf 0"/>'),
         r"joint 'left_hip': <axis xyz='0 inf 0'> must be 3 finite numbers"),
        (lambda: _rabbit_with("</robot>", "<a>" * 100_000 + "</a>" * 100_000 + "</robot>"),
         r"nested more than 64 deep"),
        (lambda: _rabbit_with('<mass value="12.0"/>', '<mass value="1e30"/>'),
         r"link 'torso': the body has mass 1e\+30 kg .*outside \[1e-06, 1e\+06\] kg"),
        (lambda: _rabbit_with('<mass value="3.2"/>', '<mass value="1e-6"/>').replace(
            'ixx="0.20" ixy="0" ixz="0" iyy="0.20" iyz="0" izz="0.01"',
            'ixx="1e-9" ixy="0" ixz="0" iyy="1e-9" iyz="0" izz="1e-9"', 1),
         r"mass matrix at q = 0 has condition number [\d.e+]+, more than 1e\+08"),
        (lambda: _rabbit_with('iyy="1.33"', 'iyy="1e308"'),
         r"mass matrix at q = 0 has condition number inf"),
        (lambda: _rabbit_with('ixx="0.20" ixy="0" ixz="0" iyy="0.20"',
                              'ixx="1e308" ixy="1e308" ixz="0" iyy="1e308"'),
         r"link 'left_tibia': inertia tensor is not positive definite"),
    ],
    ids=["nan-mass", "nan-inertia", "inf-axis", "deep-nesting", "torso-1e30", "ill-conditioned",
         "inertia-1e308", "inertia-overflow"],
)
def test_bad_numbers_and_nesting_are_one_line(tmp_path, text, fragment) -> None:
    """Refused by the loader's own checks, before urdfdom or lxml can print their lines."""
    path = tmp_path / "bad.urdf"
    path.write_text(text())
    with pytest.raises((URDFError, InertialParameterError), match=fragment):
        load_biped(path)
    run_cli("info", "--urdf", str(path), cwd=tmp_path).assert_one_error_line(fragment)


def test_a_missing_mesh_is_found_before_the_walk(tmp_path: Path) -> None:
    path = tmp_path / "meshy.urdf"
    visual = '<visual><geometry><mesh filename="meshes/torso.stl"/></geometry></visual>'
    path.write_text(_rabbit_with("</link>", visual + "</link>"))
    html = tmp_path / "out.html"
    done = run_cli("walk", "--urdf", str(path), "--html", str(html), cwd=tmp_path)
    done.assert_one_error_line(r"cannot read the <visual> elements .*torso\.stl")
    assert not html.exists()


# --- 3. one exception tree ------------------------------------------------------------------


@pytest.mark.parametrize(
    "words",
    [["-1e3"], ["-1E-2"], ["-.5"], ["-2.5e+1"], ["-7"]],
    ids=lambda w: w[0],
)
def test_negative_numbers_with_exponents_are_values(words: list[str]) -> None:
    args = build_parser().parse_args(["walk", "--torso-rate", *words])
    assert args.torso_rate == float(words[0])
    args = build_parser().parse_args(["walk", "--impact-velocity", *words, "--steps", "2"])
    assert args.impact_velocity == float(words[0]) and args.steps == 2


def test_a_negative_torso_rate_reaches_the_walk(tmp_path: Path) -> None:
    """-1.5e2 deg/s tips the robot over (without the check it falls at t = 0.24 s): the
    reach check refuses the gait (exit 2, one line); without it the walk runs and fails
    (exit 1). (-1e3 deg/s is beyond the gait's bound of 360 deg/s: refused before any of
    this.) -3e2 deg/s, refused as well, costs the check 51 LPs against 36 here: 2.8 to 5.3 s
    on this host, at MAX_SECONDS on a slow spell: the reach check's LPs are its known limit."""
    done = run_cli("walk", "--steps", "1", "--torso-rate", "-1.5e2", cwd=tmp_path)
    # not input the parser can refuse at once: the check solves LPs (about 2 s here: the
    # cycle's step is not searched once the first is beyond the robot)
    done.assert_one_error_line()
    assert "the gait is beyond the robot (the first step from rest" in done.error_lines[0]
    assert done.error_lines[0].endswith("(rabbit-pin walk --no-reach-check walks it anyway, "
                                        "to see where it fails))")  # and what to change
    done = run_cli("walk", "--steps", "1", "--torso-rate", "-1.5e2", "--no-reach-check",
                   cwd=tmp_path)
    assert done.returncode == 1, done.stderr
    assert "walk FAILED" in done.stdout and done.stderr == ""


def test_negative_infinity_is_read_then_refused(tmp_path: Path) -> None:
    done = run_cli("walk", "--speed", "-inf", cwd=tmp_path)
    done.assert_one_error_line(r"speed=-inf: must be a finite number")


def _controller(biped_arg: Any, gait_arg: Any) -> Any:
    from rabbit_pin.controller import ChemoriController

    return ChemoriController(biped_arg, gait_arg)


@pytest.mark.parametrize(
    ("call", "name"),
    [
        (lambda b, r: GaitParameters(speed=None), "speed"),
        (lambda b, r: GaitParameters(speed=True), "speed"),
        (lambda b, r: GaitParameters(step_time="1.2"), "step_time"),
        (lambda b, r: load_biped(123), "urdf"),
        (lambda b, r: load_biped(["rabbit.urdf"]), "urdf"),
        (lambda b, r: load_result(123), "path"),
        (lambda b, r: standing_start("biped", GaitParameters()), "dyn"),
        (lambda b, r: standing_start(b, {"speed": 0.1}), "gait"),
        (lambda b, r: walk(b, GaitParameters(), steps="x"), "steps"),
        (lambda b, r: walk(b, GaitParameters(), steps=2.0), "steps"),
        (lambda b, r: walk("biped", GaitParameters()), "biped"),
        (lambda b, r: walk(b, {"speed": 0.1}), "gait"),
        (lambda b, r: walk(b, GaitParameters(), options={}), "options"),
        (lambda b, r: simulation_options({"speed": 0.1}), "gait"),
        (lambda b, r: format_info("rabbit.urdf"), "biped"),
        (lambda b, r: r.save(123), "path"),
        (lambda b, r: load_record_robot("walk.npz"), "result"),
        (lambda b, r: load_record_robot(r, urdf=7), "urdf"),
        (lambda b, r: viewer.export_html("rabbit", r, "x.html"), "biped"),
        (lambda b, r: viewer.export_html(b, r, 7), "path"),
        (lambda b, r: viewer.animation_frames(r, rate="fast"), "rate"),
        (lambda b, r: viewer.frame_count(None), "duration"),
        (lambda b, r: viewer.check_drawable(str(RABBIT)), "biped"),
    ],
    ids=["speed-None", "speed-True", "step_time-str", "urdf-123", "urdf-list", "record-123",
         "start-str", "start-dict-gait", "steps-str", "steps-float", "walk-str-biped",
         "walk-dict-gait", "walk-dict-options", "options-dict-gait", "info-str", "save-123",
         "robot-of-str", "robot-urdf-7", "html-str-biped", "html-path-7", "frames-rate-str",
         "frame-count-None", "drawable-str"],
)
def test_wrong_types_are_typed_errors(biped, saved_walk, call, name: str) -> None:
    record = load_result(saved_walk)
    with bounded_in_process(), pytest.raises(ParameterTypeError) as info:
        call(biped, record)
    assert info.value.name == name
    assert isinstance(info.value, RabbitPinError) and isinstance(info.value, TypeError)
    assert "must be" in str(info.value) and "got" in str(info.value)


@pytest.mark.parametrize("args", [("x", None), (None, {"speed": 0.1})], ids=["str", "dict"])
def test_the_controller_refuses_wrong_types(biped, args) -> None:
    robot, gait = args
    with pytest.raises(ParameterTypeError) as info:
        _controller(biped if robot is None else robot, GaitParameters() if gait is None else gait)
    # the message names the argument, what it wants and what it got
    name, wants, got = ("biped", "must be a Biped", "got str") if robot else (
        "gait", "must be a GaitParameters", "got dict")
    assert str(info.value).startswith(f"{name}=") and wants in str(info.value)
    assert str(info.value).endswith(got)


def test_the_controller_estimates_its_memory_before_it_allocates(biped, monkeypatch) -> None:
    """The estimate of HorizonCost.estimated_bytes is what the controller's matrices take
    (measured by tracemalloc over the construction, within 25 % for N = 24 and 96), and a
    budget below it refuses the gait before anything is allocated."""
    import tracemalloc

    import rabbit_pin.controller as controller_module
    from rabbit_pin.exceptions import ParameterError
    from rabbit_pin.horizon import HorizonCost

    for gait in (GaitParameters(), GaitParameters(sample_time=0.0125)):
        estimate = HorizonCost.estimated_bytes(gait)
        tracemalloc.start()
        try:
            made = _controller(biped, gait)
            used, _ = tracemalloc.get_traced_memory()
        finally:
            tracemalloc.stop()
        assert made.N == gait.samples_per_step
        assert 0.75 * estimate <= used <= 1.25 * estimate, (gait.samples_per_step, used, estimate)
        del made
    gait = GaitParameters()
    monkeypatch.setattr(controller_module, "MEMORY_BUDGET", HorizonCost.estimated_bytes(gait) - 1)
    tracemalloc.start()
    try:
        with pytest.raises(ParameterError, match="budget of .* use fewer samples per step"):
            _controller(biped, gait)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak < 0.01 * HorizonCost.estimated_bytes(gait)  # refused before allocating


def test_numbers_of_every_kind_but_bool() -> None:
    gait = GaitParameters(speed=np.float32(0.132), step_time=np.int64(1), sample_time=0.05)
    assert type(gait.speed) is float and gait.speed == pytest.approx(0.132, rel=1e-7)
    assert type(gait.step_time) is float and gait.samples_per_step == 20
    with pytest.raises(ParameterTypeError, match="speed=True: must be a finite number, got bool"):
        GaitParameters(speed=True)
    with pytest.raises(ParameterTypeError, match=r"mu0=np.True_: must be a finite number, got"):
        GaitParameters(mu0=np.bool_(True))


@pytest.mark.parametrize("steps", [-1, 0, MAX_STEPS + 1])
def test_steps_out_of_bounds_are_refused_before_the_walk(biped, steps: int) -> None:
    with bounded_in_process(), pytest.raises(ParameterError) as info:
        walk(biped, GaitParameters(), steps=steps)
    assert info.value.name == "steps" and info.value.value == steps


def test_a_walk_longer_than_the_time_bound_is_refused(biped) -> None:
    with pytest.raises(ParameterError, match="more than the 600 s a walk may take"):
        walk(biped, GaitParameters(), steps=400)  # 400 · 1.2 s · 1.5 + 1 s = 721 s


def test_a_record_too_fine_for_its_bound_is_refused_before_the_walk(biped) -> None:
    gait = GaitParameters()
    with pytest.raises(ParameterError, match="options.output_step"):
        walk(biped, gait, steps=100, options=simulation_options(gait, output_step=1e-4))
    # a sample time so short that its interval ends are most of the record: it is named
    fine = GaitParameters(step_time=1e-6 * 24, sample_time=1e-6)
    with pytest.raises(ParameterError, match=r"sample_time=1e-06: .* use a larger sample time"):
        walk(biped, fine, steps=10)


def test_a_step_longer_than_a_walk_may_take_says_what_step_time_would_do(biped) -> None:
    with pytest.raises(ParameterError, match="a step time of at most 399.3 s walks 1$"):
        walk(biped, GaitParameters(step_time=1e3, sample_time=10.0), steps=1)
    with pytest.raises(ParameterError, match="a step time of at most 39.93 s walks 10$"):
        walk(biped, GaitParameters(step_time=1e3, sample_time=10.0), steps=10)


@pytest.mark.timeout(120)
def test_sigint_to_walk_view_exits_130(tmp_path: Path) -> None:
    """Ctrl-C while the live viewer plays: the server is stopped and the status is 130."""
    child = start_cli("walk", "--steps", "1", "--view", cwd=tmp_path,
                      env={"PYTHONUNBUFFERED": "1"})
    try:
        deadline = time.monotonic() + 60.0
        while "Meshcat viewer:" not in read_output(child.out):
            if child.proc.poll() is not None or time.monotonic() > deadline:
                pytest.skip(f"the meshcat server did not start here: {read_output(child.err)}")
            time.sleep(0.05)
        servers = psutil.Process(child.proc.pid).children()
        assert servers, "no meshcat server process"
        time.sleep(0.5)  # let it play
        sent = time.monotonic()
        os.kill(child.proc.pid, signal.SIGINT)
        done = finish(child, timeout=child.started - sent + 60.0)
    finally:
        if child.proc.returncode is None:
            child.proc.kill()
            child.proc.wait()
    assert done.returncode == 130, done.stderr
    assert time.monotonic() - sent < MAX_SECONDS
    assert done.error_lines == ["rabbit-pin: interrupted"]
    assert done.peak_rss_mb < MAX_RSS_MB
    for server in servers:
        assert not server.is_running() or server.status() == psutil.STATUS_ZOMBIE


def test_finite_bound_names_are_consistent() -> None:
    """The walk bound, the record bound and the frame bound fit together (see their docs)."""
    from rabbit_pin.app import MAX_WALK_DURATION
    from rabbit_pin.sim.result import MAX_RECORD_SAMPLES
    from rabbit_pin.sim.simulator import MAX_DURATION
    from rabbit_pin.viewer import DEFAULT_FPS, MAX_FRAMES, frame_count

    # every walk the application runs is a run the simulator accepts, and no longer
    assert MAX_WALK_DURATION == MAX_DURATION

    # the longest walk plays at real time, and records fewer samples than a record may hold
    assert frame_count(MAX_WALK_DURATION, 1.0) <= MAX_FRAMES
    finest = 1.2 / MAX_SAMPLES_PER_STEP
    assert MAX_WALK_DURATION * (1 / 0.005 + 2 / finest) < MAX_RECORD_SAMPLES
    assert math.isclose(DEFAULT_FPS, 30.0)
