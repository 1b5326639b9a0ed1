"""Reading a walk record as untrusted input: what is checked, and before what."""

from __future__ import annotations

import dataclasses
import json
import zipfile
from pathlib import Path

import numpy as np
import pytest
from bounded import record_entries, write_record

from rabbit_pin.exceptions import ResultFileError
from rabbit_pin.sim import load_result
from rabbit_pin.sim.result import MAX_RECORD_SAMPLES, RECORD_ENTRIES, load_record_robot


class _Planted:
    """Unpickling this writes a file: proof that a pickle was (or was not) loaded."""

    def __init__(self, target: str) -> None:
        self.target = target

    def __reduce__(self):  # type: ignore[no-untyped-def]
        return (Path(self.target).write_text, ("unpickled",))


def test_a_pickled_entry_is_refused_and_never_unpickled(saved_walk, tmp_path) -> None:
    planted = tmp_path / "planted.txt"
    entries = record_entries(saved_walk)
    entries["touchdowns"] = np.array([_Planted(str(planted))], dtype=object)
    record = write_record(tmp_path / "pickled.npz", entries, allow_pickle=True)
    with pytest.raises(ResultFileError, match=r"entry 'touchdowns' has dtype \|O.*never read"):
        load_result(record)
    assert not planted.exists()


def test_an_archive_of_many_members_is_refused_before_its_directory_is_parsed(
    saved_walk, tmp_path
) -> None:
    entries = record_entries(saved_walk)
    entries.update({f"pad{i}": np.zeros(1) for i in range(300)})
    record = write_record(tmp_path / "many.npz", entries)
    members = len(entries)
    with pytest.raises(ResultFileError, match=rf"has {members} members .* at most 256 members"):
        load_result(record)


@pytest.mark.parametrize(
    ("version", "dropped_by", "reason"),
    [(2, "torque_limit", "which does not record the time spent at a torque limit"),
     (3, "pushes", "which does not record the pushes applied to the robot"),
     (4, "", r"which does not record how its robot was loaded \(locked joints, feet\)")],
)
def test_a_record_of_an_older_version_names_its_version(
    saved_walk, tmp_path, version, dropped_by, reason
) -> None:
    """An older version lacks an entry: the error says the version and why, in one line."""
    from rabbit_pin.sim.result import FORMAT_VERSION

    entries = record_entries(saved_walk)
    meta = json.loads(str(entries["metadata"][()]))
    meta["format_version"] = version
    if dropped_by:  # an entry it lacks
        dropped = [name for name in entries if dropped_by in name]
        assert dropped, f"the entry that version {version} lacks"
        for name in dropped:
            del entries[name]
    else:  # metadata fields it lacks
        for key in ("locked", "feet", "dropped"):
            del meta["metadata"][key]
    entries["metadata"] = np.array(json.dumps(meta))
    record = write_record(tmp_path / f"v{version}.npz", entries)
    with pytest.raises(ResultFileError, match=rf"is a version {version} walk record, {reason}; "
                                              rf"this rabbit-pin reads version {FORMAT_VERSION}: "
                                              "run the walk again") as info:
        load_result(record)
    assert "\n" not in str(info.value)


def test_a_record_of_a_later_version_names_its_version(saved_walk, tmp_path) -> None:
    from rabbit_pin.sim.result import FORMAT_VERSION

    entries = record_entries(saved_walk)
    meta = json.loads(str(entries["metadata"][()]))
    meta["format_version"] = FORMAT_VERSION + 1
    entries["metadata"] = np.array(json.dumps(meta))
    with pytest.raises(ResultFileError, match=rf"walk record of version {FORMAT_VERSION + 1}; "
                                              rf"this rabbit-pin reads version {FORMAT_VERSION} "
                                              "only"):
        load_result(write_record(tmp_path / "later.npz", entries))


def test_a_header_that_disagrees_with_the_zip_directory_is_refused(saved_walk, tmp_path) -> None:
    record = tmp_path / "lying.npz"
    with zipfile.ZipFile(saved_walk) as src, zipfile.ZipFile(record, "w") as dst:
        for info in src.infolist():
            data = src.read(info)
            if info.filename == "time.npy":
                data = data + b"\0" * 80  # more bytes than the header's shape describes
            dst.writestr(info.filename, data)
    with pytest.raises(ResultFileError, match=r"entry 'time' holds \d+ bytes, but its header"):
        load_result(record)


def _patch_directory(record: Path, member: str, offset: int, value: bytes) -> None:
    """Overwrite bytes of ``member``'s central-directory header (what zipfile trusts)."""
    data = bytearray(record.read_bytes())
    at = data.find(b"PK\x01\x02")
    while at >= 0:
        length = int.from_bytes(data[at + 28 : at + 30], "little")
        if data[at + 46 : at + 46 + length] == member.encode():
            data[at + offset : at + offset + len(value)] = value
            record.write_bytes(bytes(data))
            return
        at = data.find(b"PK\x01\x02", at + 46)
    raise AssertionError(f"no {member} in the directory")


@pytest.mark.parametrize(
    ("offset", "value", "fragment"),
    [(8, b"\x01\x00", "is encrypted"), (10, b"\x0c\x00", "uses zip compression method 12")],
    ids=["encrypted", "bzip2"],
)
def test_encrypted_or_foreign_compression_is_refused(
    saved_walk, tmp_path, offset, value, fragment
) -> None:
    record = tmp_path / "odd.npz"
    record.write_bytes(saved_walk.read_bytes())
    _patch_directory(record, "q.npy", offset, value)
    with pytest.raises(ResultFileError, match=f"entry 'q' {fragment}"):
        load_result(record)


def test_rows_beyond_the_bound_are_refused_from_the_header(saved_walk, tmp_path) -> None:
    """A header announcing 500 001 rows is refused; the data behind it is never needed."""
    entries = record_entries(saved_walk)
    record = tmp_path / "long.npz"
    write_record(record, {k: v for k, v in entries.items() if k != "swing_height"})
    with zipfile.ZipFile(record, "a") as archive:
        header = {"descr": "<f8", "fortran_order": False, "shape": (MAX_RECORD_SAMPLES + 1,)}
        with archive.open("swing_height.npy", "w") as member:
            np.lib.format.write_array_header_1_0(member, header)
    with pytest.raises(ResultFileError, match=r"'swing_height' has 500001 rows, more than"):
        load_result(record)


def _at(a: np.ndarray, index: tuple[int, int], value: float) -> np.ndarray:
    out = a.copy()
    out[index] = value
    return out


@pytest.mark.parametrize(
    ("name", "value", "fragment"),
    [
        ("q", lambda a: a.astype(np.float32), r"entry 'q' has dtype <f4, expected float64"),
        ("q", lambda a: a[:, :6], r"entry 'q' has shape \(\d+, 6\), expected \(n, 7\)"),
        ("stance_leg", lambda a: a + 2, "leg index is not 0 or 1"),
        ("time", lambda a: a[::-1].copy(), "'time' is not finite and non-decreasing"),
        ("z", lambda a: a[:-1], r"entry 'z' has \d+ rows, expected \d+"),
        ("steps_index", lambda a: a + 1, "'steps_index' is not 0, 1, 2"),
        ("q", lambda a: _at(a, (3, 2), np.nan), r"'q' is not finite in row 3 \(only the last"),
        ("z", lambda a: _at(a, (-1, 0), np.inf), r"'z' is not finite in row \d+ \(only"),
        ("torque", lambda a: _at(a, (0, 1), np.nan), "'torque' is not finite in row 0"),
        ("steps_z_post_impact_start", lambda a: _at(a, (0, 9), np.nan),
         "'steps_z_post_impact_start' is not finite"),
        ("steps_v_post", lambda a: _at(a, (0, 0), np.inf), "'steps_v_post' is not finite where"),
        ("touchdowns", lambda a: _at(a, (0, 2), np.nan), "'touchdowns' is not finite"),
        ("steps_duration", lambda a: np.full_like(a, np.nan), "'steps_duration' is not finite"),
        ("steps_max_abs_torque", lambda a: np.full_like(a, np.inf),
         "'steps_max_abs_torque' is infinite"),
        ("steps_max_friction_ratio", lambda a: np.full_like(a, -np.inf),
         "'steps_max_friction_ratio' is -inf"),
    ],
    ids=["dtype", "shape", "legs", "time", "rows", "indices", "nan-q", "inf-z-last",
         "nan-torque", "nan-start", "inf-present", "nan-touchdown", "nan-duration",
         "inf-torque-peak", "minus-inf-ratio"],
)
def test_each_entry_is_checked(saved_walk, tmp_path, name, value, fragment) -> None:
    entries = record_entries(saved_walk)
    entries[name] = value(entries[name])
    with pytest.raises(ResultFileError, match=fragment):
        load_result(write_record(tmp_path / "bad.npz", entries))


def test_other_byte_orders_read_as_the_same_numbers(saved_walk, tmp_path) -> None:
    entries = record_entries(saved_walk)
    entries["q"] = entries["q"].astype(">f8")
    big_endian = write_record(tmp_path / "big_endian.npz", entries)
    assert load_result(big_endian) == load_result(saved_walk)


def test_every_entry_the_writer_writes_is_known_and_no_other(saved_walk) -> None:
    assert set(record_entries(saved_walk)) == set(RECORD_ENTRIES)


@pytest.mark.parametrize(
    ("edit", "fragment"),
    [
        (lambda m: m["metadata"].update(urdf_sha256="ABC"), "urdf_sha256 must be 64 lowercase"),
        (lambda m: m["metadata"]["options"].update(mu0=-1), "mu0=-1: must be a finite number > 0"),
        (lambda m: m["metadata"]["options"].update(colour=1), "unexpected keyword"),
        (lambda m: m["metadata"].update(sample_time=True), "sample_time=True: must be a finite"),
        (lambda m: m["metadata"].update(initial_stance=2), "initial_stance=2: must be at most 1"),
        (lambda m: m["metadata"].update(locked=[["FL_HAA"]]), r"locked\[0\] must be a pair"),
        (lambda m: m["metadata"].update(locked=[["x", "0"]]), r"locked\[0\]\[1\]='0': must be"),
        (lambda m: m["metadata"].update(feet=["a"]), "feet must be the two foot frame names"),
        (lambda m: m["metadata"].pop("dropped"), "has no field 'dropped'"),
        (lambda m: m["metadata"].update(stop_reason="bored"), "stop_reason must be one of"),
        (lambda m: m.update(failure={"kind": "fall"}), "failure must be null or an object"),
        (lambda m: m.update(failure={"kind": "x", "time": 0, "step": 0, "message": "m"}),
         "failure.kind must be one of"),
        (lambda m: m.update(n_steps_records=-1), "n_steps_records=-1: must be at least 0"),
    ],
    ids=["sha", "options-value", "options-key", "bool-number", "stance", "locked-pair",
         "locked-value", "feet", "dropped", "stop", "failure-keys", "failure-kind", "steps"],
)
def test_metadata_is_checked_field_by_field(saved_walk, tmp_path, edit, fragment) -> None:
    entries = record_entries(saved_walk)
    meta = json.loads(str(entries["metadata"][()]))
    edit(meta)
    entries["metadata"] = np.array(json.dumps(meta))
    with pytest.raises(ResultFileError, match=fragment) as info:
        load_result(write_record(tmp_path / "bad.npz", entries))
    assert "\n" not in str(info.value)


def test_a_folder_is_not_a_walk_record(tmp_path) -> None:
    with pytest.raises(ResultFileError, match=r"is a folder, not a walk record: give the "
                       r"\.npz file that --save"):
        load_result(tmp_path)


def test_feet_the_robot_does_not_have_are_the_record_s_fault(saved_walk, tmp_path) -> None:
    # the URDF is the recorded one (same SHA-256): what the record says of it is wrong
    entries = record_entries(saved_walk)
    meta = json.loads(str(entries["metadata"][()]))
    meta["metadata"]["feet"] = ["a", "b"]
    entries["metadata"] = np.array(json.dumps(meta))
    result = load_result(write_record(tmp_path / "feet.npz", entries))
    with pytest.raises(ResultFileError, match=r"cannot be loaded as the record says \(feet "
                       r"\['a', 'b'\], locked \{\}\): .*'a'.*; the record's metadata is "
                       r"damaged") as info:
        load_record_robot(result)
    assert "\n" not in str(info.value)


def test_deeply_nested_metadata_json_is_refused(saved_walk, tmp_path) -> None:
    entries = record_entries(saved_walk)
    entries["metadata"] = np.array("[" * 100_000 + "]" * 100_000)
    with pytest.raises(ResultFileError, match="metadata is not valid JSON"):
        load_result(write_record(tmp_path / "deep.npz", entries))


def test_save_refuses_what_load_would_refuse(saved_walk, tmp_path) -> None:
    result = load_result(saved_walk)
    anonymous = dataclasses.replace(result, metadata={**result.metadata, "urdf_sha256": ""})
    with pytest.raises(ResultFileError, match="cannot save .*urdf_sha256 must be 64"):
        anonymous.save(tmp_path / "x.npz")
    chatty = dataclasses.replace(result, metadata={**result.metadata, "note": "x" * 2**20})
    with pytest.raises(ResultFileError, match="metadata has \\d+ characters, more than"):
        chatty.save(tmp_path / "y.npz")
    assert not (tmp_path / "x.npz").exists() and not (tmp_path / "y.npz").exists()


def test_an_unwritable_record_or_summary_is_a_result_file_error(saved_walk, tmp_path) -> None:
    result = load_result(saved_walk)
    with pytest.raises(ResultFileError, match="cannot save the walk record .*: Is a directory"):
        result.save(tmp_path)
    with pytest.raises(ResultFileError, match="cannot write the JSON summary"):
        result.write_json(tmp_path / "no" / "such" / "dir.json")
