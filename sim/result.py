"""The record of a simulated walk: sampled trajectories, per-step records, the failure.

A :class:`WalkResult` is written to a single ``.npz`` file by :meth:`WalkResult.save` and
read back by :func:`load_result`, bit for bit. The file holds only numeric arrays and
one JSON string (``metadata``).

A record file is untrusted input. :func:`load_result` reads only the entries it knows,
and checks each one's declared size, dtype and shape from the zip directory and the
``.npy`` header *before* reading its data; object dtypes (pickles) are never read. The
metadata is checked field by field. Every bound is a module constant below.

The record names its robot by the path *and* the SHA-256 of the URDF's bytes
(``metadata["urdf_sha256"]``), and says how the loader reduced that URDF to the biped
(``locked`` joints, the ``feet``, the ``dropped`` root links); :func:`load_record_robot`
loads that robot the same way and refuses another one.
"""

from __future__ import annotations

import json
import math
import struct
import zipfile
import zlib
from collections.abc import Sequence
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import IO, Any, cast

import numpy as np

from rabbit_pin.exceptions import (
    ParameterError,
    RabbitPinError,
    ResultFileError,
    RobotMismatchError,
    short_repr,
)
from rabbit_pin.model import Biped, load_biped, urdf_file_sha256
from rabbit_pin.robots import robot_with_sha256
from rabbit_pin.validation import require_instance, require_int, require_number, require_path

from .failure import FAILURE_KINDS, Failure
from .options import SimulationOptions
from .pushes import PUSH_COLUMNS

#: ``format`` tag of the metadata; a file without it is not a walk record.
FORMAT = "rabbit-pin-walk"
#: Version of the file layout. Version 2 names the robot by the SHA-256 of its URDF;
#: version 4 records the pushes applied (``pushes``); version 5 how the robot was loaded
#: (``locked``, ``feet``, ``dropped``). Older records are refused with the reason
#: (:data:`_OLDER_VERSIONS`): re-run the walk to record it again.
FORMAT_VERSION = 5
#: What each older version lacks, for the message that refuses it.
_OLDER_VERSIONS = {
    1: "does not name its robot by the SHA-256 of its URDF",
    2: "does not record the time spent at a torque limit",
    3: "does not record the pushes applied to the robot",
    4: "does not record how its robot was loaded (locked joints, feet)",
}
#: Most locked joints and dropped links a record may name.
_MAX_LOAD_ITEMS = 64

#: Largest record file read, and largest total of its entries [bytes]: 256 MiB.
MAX_RECORD_BYTES = 256 * 2**20
#: Most samples (rows of ``time``) and most step records a record may have. The
#: paper's 10-step walk has 2 863 samples (240 per simulated second); the longest walk
#: that ``rabbit_pin.app.walk`` runs (600 s) at its finest sampling has about 240 000.
#: 500 000 samples are 190 MB of arrays.
MAX_RECORD_SAMPLES = 500_000
#: Longest metadata JSON [characters]; a record's is about 1 000.
MAX_METADATA_CHARS = 2**20
#: Most members of the zip archive, and largest central directory [bytes]; a record has
#: 34 members and a 2.2 kB directory.
_MAX_MEMBERS = 256
_MAX_DIRECTORY_BYTES = 2**20
_STOP_REASONS = ("duration", "max_steps", "failure")

#: The sampled arrays of a :class:`WalkResult`, with their trailing shapes.
SAMPLED_ARRAYS: dict[str, tuple[int, ...]] = {
    "time": (),
    "q": (7,),
    "v": (7,),
    "paper_q": (7,),
    "paper_v": (7,),
    "z": (10,),
    "stance_leg": (),
    "torque": (4,),
    "contact_force": (2,),
    "swing_height": (),
}

_STEP_OPTIONAL = ("z_pre_impact", "z_post_impact", "q_pre", "v_pre", "v_post", "impulse")
_STEP_OPTIONAL_SIZE = {
    "z_pre_impact": 10,
    "z_post_impact": 10,
    "q_pre": 7,
    "v_pre": 7,
    "v_post": 7,
    "impulse": 2,
}
_STEP_SCALARS = (
    "index",
    "start_time",
    "duration",
    "stance_leg",
    "max_abs_torque",
    "min_normal_force",
    "max_friction_ratio",
    "min_swing_clearance",
    "torque_saturated",
    "time_at_torque_limit",
)


def _frozen(a: Any) -> np.ndarray:
    arr = np.array(a, copy=True)
    arr.setflags(write=False)
    return arr


def _same(a: Any, b: Any) -> bool:
    """Equality that treats arrays bit for bit (NaN equal to NaN) and ``None`` as a value."""
    if a is None or b is None:
        return a is None and b is None
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        a, b = np.asarray(a), np.asarray(b)
        return a.shape == b.shape and a.dtype == b.dtype and a.tobytes() == b.tobytes()
    if isinstance(a, float) and isinstance(b, float):
        return a == b or (math.isnan(a) and math.isnan(b))
    return bool(a == b)


@dataclass(frozen=True, eq=False)
class StepRecord:
    """One step: from its start (``t = 0`` or an impact) to the next impact or the end.

    Attributes
    ----------
    index
        Step number, 0 for the first.
    start_time
        [s].
    duration
        Time to the touchdown that ends it, or to the end of the run [s].
    stance_leg
        True index of the stance leg during the step.
    z_post_impact_start
        ``Z`` at the start of the step (after the previous impact and relabeling; the
        initial state for step 0), in this step's labels (10,).
    z_pre_impact
        ``Z`` just before the touchdown that ends the step, in this step's labels, or
        ``None`` if no impact ended it.
    z_post_impact
        ``Z`` just after that impact and the relabeling (the next step's labels), or ``None``.
    q_pre, v_pre, v_post
        Pinocchio state at the impact (true legs): configuration, velocity before and
        velocity after (the output of the impact map), or ``None``.
    impulse
        ``(λn, λt)`` impulse on the new stance foot [N·s], or ``None``.
    max_abs_torque
        Largest applied ``|u_i|`` over the step's samples [N·m]. The samples include both
        sides of every command jump (see :class:`WalkResult`), so the statistics see the
        torque and force right after each jump.
    min_normal_force
        Smallest stance-foot ``λn`` over the step's samples [N].
    max_friction_ratio
        Largest ``|λt| / λn`` over the step's samples [-].
    min_swing_clearance
        Smallest swing-foot height over the middle half of the step,
        ``start + duration/4 ≤ t ≤ start + 3·duration/4`` (away from lift-off and
        touchdown, where it is 0 by definition) [m]: over the output samples there and at
        the window's two ends (interpolated, so that it does not move with the output
        grid; ``docs/simulator.md``); NaN if no sample falls there.
    torque_saturated
        Whether the controller asked for a torque beyond its effort limit during the step
        (policy ``"saturate"``; the torque was clipped).
    time_at_torque_limit
        Time during which some torque was at its effort limit (``|u_i| ≥ limit_i·(1 −
        1e-9)``), located by the simulator's torque-at-limit event [s].
    """

    index: int
    start_time: float
    duration: float
    stance_leg: int
    z_post_impact_start: np.ndarray
    z_pre_impact: np.ndarray | None
    z_post_impact: np.ndarray | None
    q_pre: np.ndarray | None
    v_pre: np.ndarray | None
    v_post: np.ndarray | None
    impulse: np.ndarray | None
    max_abs_torque: float
    min_normal_force: float
    max_friction_ratio: float
    min_swing_clearance: float
    torque_saturated: bool
    time_at_torque_limit: float = 0.0

    def __post_init__(self) -> None:
        for name in ("z_post_impact_start", *_STEP_OPTIONAL):
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, _frozen(np.asarray(value, dtype=float)))

    @property
    def ended_by_impact(self) -> bool:
        """Whether a touchdown ended this step."""
        return self.z_pre_impact is not None

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, StepRecord):
            return NotImplemented
        return all(_same(getattr(self, f.name), getattr(other, f.name)) for f in fields(self))

    __hash__ = None  # type: ignore[assignment]


@dataclass(frozen=True, eq=False)
class WalkResult:
    """Everything a simulated walk produced.

    Samples are taken on the grid ``t = j · output_step``, plus the exact event times, plus
    both ends of every controller interval. ``time`` is non-decreasing; equal neighbours
    mark a jump at one instant:

    * an impact: the pre- and the post-impact sample (``stance_leg`` changes);
    * a controller sample ``t_step + k·sample_time`` (``k ≥ 1``): the end of the previous
      interval with the old command, then the start of the next with the new one (same
      state, the torque and contact force of each command).

    Attributes
    ----------
    time
        (T,) [s].
    q, v
        (T, 7) true Pinocchio state; the legs are never relabeled.
    paper_q, paper_v
        (T, 7) the paper's ``(q31, q41, q32, q42, q1, x, y)`` and rates, stance-relative
        (:func:`rabbit_pin.conventions.paper_coordinates`).
    z
        (T, 10) controller state ``Z`` in the labels of the current stance leg.
    stance_leg
        (T,) int, true index of the stance leg.
    torque
        (T, 4) applied torques in joint order ``(hip₀, knee₀, hip₁, knee₁)``, URDF signs
        [N·m].
    contact_force
        (T, 2) ``(λn, λt)`` on the stance foot [N].
    swing_height
        (T,) height of the swing foot [m].
    touchdowns
        (n, 4) rows ``(time [s], leg, x [m], z [m])``: the leg that touched down and where.
    pushes
        (p, 5) rows ``(time [s], Px, Pz [N·s], Λn, Λt [N·s])``: each push of
        ``SimulationOptions.pushes`` that was applied (a run that stops earlier applies
        fewer), the impulse on the torso and the ground's impulse on the stance foot
        (:mod:`rabbit_pin.sim.pushes`); ``(0, 5)`` without pushes.
    steps
        One :class:`StepRecord` per step begun.
    failure
        Why the walk stopped early, or ``None``.
    metadata
        ``urdf`` (path), ``options`` (dict of :class:`SimulationOptions`), ``controller``
        (class name), ``duration`` [s], ``max_steps``, ``initial_stance``,
        ``stop_reason`` (``"duration"``, ``"max_steps"`` or ``"failure"``).
    """

    time: np.ndarray
    q: np.ndarray
    v: np.ndarray
    paper_q: np.ndarray
    paper_v: np.ndarray
    z: np.ndarray
    stance_leg: np.ndarray
    torque: np.ndarray
    contact_force: np.ndarray
    swing_height: np.ndarray
    touchdowns: np.ndarray
    steps: list[StepRecord] = field(default_factory=list)
    failure: Failure | None = None
    metadata: dict[str, Any] = field(default_factory=dict)
    pushes: np.ndarray = field(default_factory=lambda: np.zeros((0, 5)))

    def __post_init__(self) -> None:
        n = None
        for name, trailing in SAMPLED_ARRAYS.items():
            dtype = np.int64 if name == "stance_leg" else np.float64
            arr = np.asarray(getattr(self, name), dtype=dtype)
            if n is None:
                n = arr.shape[0] if arr.ndim else 0
            if arr.shape != (n, *trailing):
                raise ParameterError(name, arr.shape, f"expected shape {(n, *trailing)}")
            object.__setattr__(self, name, _frozen(arr))
        td = np.asarray(self.touchdowns, dtype=float).reshape(-1, 4)
        object.__setattr__(self, "touchdowns", _frozen(td))
        pushes = np.asarray(self.pushes, dtype=float).reshape(-1, 5)
        object.__setattr__(self, "pushes", _frozen(pushes))
        object.__setattr__(self, "steps", list(self.steps))

    # --- summary -------------------------------------------------------------------------
    @property
    def succeeded(self) -> bool:
        """``True`` when the walk stopped without a failure (duration or ``max_steps``)."""
        return self.failure is None

    @property
    def n_steps(self) -> int:
        """Number of *completed* steps, i.e. of touchdowns (the last step may be unfinished)."""
        return int(self.touchdowns.shape[0])

    @property
    def options(self) -> SimulationOptions:
        """The :class:`SimulationOptions` of the run.

        A record made before the simulator checked joint ranges has no ``range_policy``:
        it was run as ``"ignore"`` does, and says so.
        """
        values = {"range_policy": "ignore", **self.metadata["options"]}
        return SimulationOptions.from_dict(values)

    def summary(self) -> dict[str, Any]:
        """Headline numbers of the walk, JSON-serialisable (NaN becomes ``None``).

        ``mean_speed`` is the base's x displacement over the whole run divided by its final
        time [m/s], the start included; :func:`rabbit_pin.app.walk`'s summary gives the
        mean speed over the last steps instead (the walk's speed once started).
        """
        td = self.touchdowns
        lengths = np.diff(np.concatenate([[_first_foot_x(self)], td[:, 2]]))
        done = [s for s in self.steps if s.ended_by_impact]
        out: dict[str, Any] = {
            "succeeded": self.succeeded,
            "failure": None if self.failure is None else self.failure.to_dict(),
            "stop_reason": self.metadata.get("stop_reason"),
            "final_time": float(self.time[-1]) if self.time.size else 0.0,
            "n_steps": self.n_steps,
            "step_lengths": [float(x) for x in lengths],
            "step_durations": [s.duration for s in done],
            "mean_step_length": float(np.mean(lengths)) if lengths.size else None,
            "mean_step_duration": float(np.mean([s.duration for s in done])) if done else None,
            "distance": float(self.q[-1, 0] - self.q[0, 0]) if self.time.size else 0.0,
            "max_abs_torque": max((s.max_abs_torque for s in self.steps), default=None),
            "min_normal_force": min((s.min_normal_force for s in self.steps), default=None),
            "max_friction_ratio": max((s.max_friction_ratio for s in self.steps), default=None),
            "min_swing_clearance": _nanmin([s.min_swing_clearance for s in self.steps]),
            "torque_saturated": any(s.torque_saturated for s in self.steps),
            "time_at_torque_limit": sum(s.time_at_torque_limit for s in self.steps),
            "pushes": [dict(zip(PUSH_COLUMNS, (float(x) for x in row), strict=True))
                       for row in self.pushes],
            "urdf": self.metadata.get("urdf"),
            "options": self.metadata.get("options"),
            "controller": self.metadata.get("controller"),
        }
        if self.time.size and out["final_time"] > 0:
            out["mean_speed"] = out["distance"] / out["final_time"]
        return _json_clean(out)

    def write_json(self, path: str | Path) -> None:
        """Write :meth:`summary` to ``path`` as indented JSON.

        Raises
        ------
        ResultFileError
            The file cannot be written.
        """
        target = require_path(path, "path")
        try:
            target.write_text(json.dumps(self.summary(), indent=2, allow_nan=False) + "\n")
        except OSError as exc:
            raise ResultFileError(
                f"cannot write the JSON summary {str(target)!r}: {exc.strerror or exc}"
            ) from None

    # --- files ---------------------------------------------------------------------------
    def save(self, path: str | Path) -> None:
        """Write the record to ``path`` (``.npz``; the name is used as given).

        Every array is stored as is, the steps as stacked arrays, the rest as a JSON string.

        Raises
        ------
        ResultFileError
            The file cannot be written, or the record is one that :func:`load_result`
            would refuse: more than
            :data:`MAX_RECORD_SAMPLES` samples or steps, metadata without the fields that
            name the robot, or metadata longer than :data:`MAX_METADATA_CHARS`.
        """
        where = f"cannot save the walk record {str(require_path(path, 'path'))!r}"
        for what, count in (("samples", self.time.shape[0]), ("step records", len(self.steps))):
            if count > MAX_RECORD_SAMPLES:
                raise ResultFileError(
                    f"{where}: it has {count} {what}, more than the {MAX_RECORD_SAMPLES} "
                    "a record may have"
                )
        _check_metadata(self.metadata, where)
        arrays: dict[str, np.ndarray] = {name: getattr(self, name) for name in SAMPLED_ARRAYS}
        arrays["touchdowns"] = self.touchdowns
        arrays["pushes"] = self.pushes
        n = len(self.steps)
        arrays["steps_z_post_impact_start"] = np.array(
            [s.z_post_impact_start for s in self.steps], dtype=float
        ).reshape(n, 10)
        for name in _STEP_OPTIONAL:
            size = _STEP_OPTIONAL_SIZE[name]
            stacked = np.full((n, size), np.nan)
            present = np.zeros(n, dtype=bool)
            for i, s in enumerate(self.steps):
                value = getattr(s, name)
                if value is not None:
                    stacked[i] = value
                    present[i] = True
            arrays[f"steps_{name}"] = stacked
            arrays[f"steps_{name}_present"] = present
        for name in _STEP_SCALARS:
            dtype = _DTYPE[RECORD_ENTRIES[f"steps_{name}"].kind]
            arrays[f"steps_{name}"] = np.array([getattr(s, name) for s in self.steps], dtype=dtype)
        meta = {
            "format": FORMAT,
            "format_version": FORMAT_VERSION,
            "metadata": self.metadata,
            "failure": None if self.failure is None else self.failure.to_dict(),
            "n_steps_records": n,
        }
        text = json.dumps(meta)
        if len(text) > MAX_METADATA_CHARS:
            raise ResultFileError(
                f"{where}: its metadata has {len(text)} characters, more than the "
                f"{MAX_METADATA_CHARS} a record may have"
            )
        arrays["metadata"] = np.array(text)
        try:
            with open(Path(path), "wb") as f:
                cast(Any, np.savez)(f, **arrays)
        except OSError as exc:
            raise ResultFileError(f"{where}: {exc.strerror or exc}") from None

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, WalkResult):
            return NotImplemented
        return (
            all(
                _same(getattr(self, n), getattr(other, n))
                for n in (*SAMPLED_ARRAYS, "touchdowns", "pushes")
            )
            and self.steps == other.steps
            and self.failure == other.failure
            and self.metadata == other.metadata
        )

    __hash__ = None  # type: ignore[assignment]


def _first_foot_x(result: WalkResult) -> float:
    """Ground point of the first stance foot [m] (stored in the metadata)."""
    return float(result.metadata.get("initial_foot_x", 0.0))


def _nanmin(values: list[float]) -> float | None:
    finite = [v for v in values if not math.isnan(v)]
    return min(finite) if finite else None


def _json_clean(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _json_clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_clean(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, np.generic):
        return _json_clean(value.item())
    return value


# --- reading an untrusted record ----------------------------------------------------------


@dataclass(frozen=True)
class _Entry:
    """What a record's entry must be: dtype kind, trailing shape, and what its rows count."""

    kind: str  # "f" float64, "i" int64, "b" bool, "U" the metadata string
    trailing: tuple[int, ...] = ()
    rows: str = "samples"  # "samples", "steps", "touchdowns", "pushes", or "" for a 0-d entry


def _entries() -> dict[str, _Entry]:
    entries = {
        name: _Entry("i" if name == "stance_leg" else "f", trailing)
        for name, trailing in SAMPLED_ARRAYS.items()
    }
    entries["touchdowns"] = _Entry("f", (4,), "touchdowns")
    entries["pushes"] = _Entry("f", (5,), "pushes")
    entries["steps_z_post_impact_start"] = _Entry("f", (10,), "steps")
    for name in _STEP_OPTIONAL:
        entries[f"steps_{name}"] = _Entry("f", (_STEP_OPTIONAL_SIZE[name],), "steps")
        entries[f"steps_{name}_present"] = _Entry("b", (), "steps")
    for name in _STEP_SCALARS:
        kind = {"index": "i", "stance_leg": "i", "torque_saturated": "b"}.get(name, "f")
        entries[f"steps_{name}"] = _Entry(kind, (), "steps")
    entries["metadata"] = _Entry("U", (), "")
    return entries


#: Every entry of a record file, and what it must be. Other entries are not read.
RECORD_ENTRIES: dict[str, _Entry] = _entries()
_ITEMSIZE = {"f": 8, "i": 8, "b": 1}
_DTYPE: dict[str, type] = {"f": np.float64, "i": np.int64, "b": np.bool_}


class _Damaged(Exception):
    """A record entry or field is not what it must be (turned into a ResultFileError)."""


class _Old(Exception):
    """A walk record of a format version this code does not read (the whole reason)."""


def _check_zip_directory(f: IO[bytes]) -> None:
    """Refuse an archive with too many members, or too large a directory, before parsing it.

    Reads the end-of-central-directory record (the last 22 bytes, plus up to 64 KiB of
    archive comment) so that ``zipfile`` never parses a directory of a million members.
    """
    f.seek(0, 2)
    size = f.tell()
    tail_size = min(size, 22 + 65535)
    f.seek(size - tail_size)
    tail = f.read(tail_size)
    at = tail.rfind(b"PK\x05\x06")
    if at < 0 or len(tail) - at < 22:
        raise _Damaged("not a zip archive (no end-of-directory record)")
    _, _, _, _, members, directory, _, _ = struct.unpack("<4s4H2LH", tail[at : at + 22])
    if members > _MAX_MEMBERS or directory > _MAX_DIRECTORY_BYTES:
        raise _Damaged(
            f"the archive has {members} members and a {directory}-byte directory; a walk "
            f"record has at most {_MAX_MEMBERS} members and a {_MAX_DIRECTORY_BYTES}-byte "
            "directory"
        )
    f.seek(0)


def _read_header(f: IO[bytes], name: str) -> tuple[tuple[int, ...], bool, np.dtype[Any]]:
    try:
        version = np.lib.format.read_magic(f)
        if version == (1, 0):
            shape, fortran, dtype = np.lib.format.read_array_header_1_0(f)
        elif version == (2, 0):
            shape, fortran, dtype = np.lib.format.read_array_header_2_0(f)
        else:
            raise _Damaged(f"entry {name!r}: .npy format version {version} is not read")
    except Exception as exc:  # NumPy's header parser raises several kinds on bad bytes
        raise _Damaged(f"entry {name!r}: no valid .npy header ({_one_line(exc)})") from None
    return tuple(int(n) for n in shape), bool(fortran), dtype


def _check_dtype(name: str, entry: _Entry, dtype: np.dtype[Any]) -> None:
    plain = not dtype.hasobject and dtype.fields is None and dtype.subdtype is None
    size_ok = entry.kind not in _ITEMSIZE or dtype.itemsize == _ITEMSIZE[entry.kind]
    if not plain or dtype.kind != entry.kind or not size_ok:
        wanted = {"f": "float64", "i": "int64", "b": "bool", "U": "a unicode string"}
        raise _Damaged(
            f"entry {name!r} has dtype {dtype.str}, expected {wanted[entry.kind]}"
            + (" (object arrays and pickles are never read)" if dtype.hasobject else "")
        )
    if entry.kind == "U" and dtype.itemsize > 4 * MAX_METADATA_CHARS:
        raise _Damaged(
            f"entry {name!r} has {dtype.itemsize // 4} characters, more than the "
            f"{MAX_METADATA_CHARS} a record's metadata may have"
        )


def _check_shape(name: str, entry: _Entry, shape: tuple[int, ...]) -> None:
    rank = 1 + len(entry.trailing) if entry.rows else 0
    if len(shape) != rank or shape[1:] != entry.trailing:
        wanted = str(tuple(["n", *entry.trailing])[:rank]).replace("'", "")
        raise _Damaged(f"entry {name!r} has shape {shape}, expected {wanted}")
    if shape and shape[0] > MAX_RECORD_SAMPLES:
        raise _Damaged(
            f"entry {name!r} has {shape[0]} rows, more than the {MAX_RECORD_SAMPLES} a "
            "record may have"
        )


def _read_entry(archive: zipfile.ZipFile, info: zipfile.ZipInfo, name: str) -> np.ndarray:
    """Read one known entry, its header checked before any of its data is read."""
    entry = RECORD_ENTRIES[name]
    if info.flag_bits & 0x1:
        raise _Damaged(f"entry {name!r} is encrypted")
    if info.compress_type not in (zipfile.ZIP_STORED, zipfile.ZIP_DEFLATED):
        raise _Damaged(
            f"entry {name!r} uses zip compression method {info.compress_type}; a record's "
            "entries are stored or deflated"
        )
    with archive.open(info) as f:
        shape, fortran, dtype = _read_header(f, name)
        _check_dtype(name, entry, dtype)
        _check_shape(name, entry, shape)
        nbytes = math.prod(shape) * dtype.itemsize
        if info.file_size != f.tell() + nbytes:
            raise _Damaged(
                f"entry {name!r} holds {info.file_size} bytes, but its header describes "
                f"{f.tell() + nbytes}"
            )
        data = f.read(nbytes)
    if len(data) != nbytes:
        raise _Damaged(f"entry {name!r} is truncated ({len(data)} of {nbytes} bytes)")
    arr = np.frombuffer(data, dtype=dtype).reshape(shape, order="F" if fortran else "C")
    return arr.astype(dtype.newbyteorder("="))


def _read_entries(p: Path) -> dict[str, np.ndarray]:
    with open(p, "rb") as f:
        _check_zip_directory(f)
        with zipfile.ZipFile(f) as archive:
            infos = {info.filename: info for info in archive.infolist()}
            missing = [n for n in RECORD_ENTRIES if f"{n}.npy" not in infos]
            if "metadata" in missing:
                raise _Damaged("it has no metadata entry")
            if missing:
                # an older format may lack entries: say which version it is, not "damaged"
                _read_meta({"metadata": _read_entry(archive, infos["metadata.npy"], "metadata")})
                raise _Damaged(f"missing entries {', '.join(missing[:4])}")
            sizes = {n: infos[f"{n}.npy"].file_size for n in RECORD_ENTRIES}
            largest = max(sizes, key=sizes.__getitem__)
            if sizes[largest] > MAX_RECORD_BYTES:
                raise _Damaged(
                    f"entry {largest!r} holds {sizes[largest]} bytes, more than the "
                    f"{MAX_RECORD_BYTES} a record may have"
                )
            declared = sum(sizes.values())
            if declared > MAX_RECORD_BYTES:
                raise _Damaged(
                    f"its entries hold {declared} bytes, more than the {MAX_RECORD_BYTES} a "
                    "record may have"
                )
            return {n: _read_entry(archive, infos[f"{n}.npy"], n) for n in RECORD_ENTRIES}


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())[:200] or type(exc).__name__


def _field(container: dict[str, Any], key: str, where: str) -> Any:
    if key not in container:
        raise _Damaged(f"{where} has no field {key!r}")
    return container[key]


def _check_string(value: Any, name: str, limit: int = 4096) -> str:
    if not isinstance(value, str) or not value or len(value) > limit:
        raise _Damaged(f"{name} must be a non-empty string of at most {limit} characters")
    return value


def _check_sha256(value: Any, name: str) -> str:
    ok = isinstance(value, str) and len(value) == 64
    if not ok or any(c not in "0123456789abcdef" for c in value):
        raise _Damaged(f"{name} must be 64 lowercase hexadecimal digits (a SHA-256)")
    return cast(str, value)


def _check_metadata(metadata: Any, where: str) -> None:
    """Check the walk's metadata field by field (used by both ``save`` and ``load_result``).

    Raises
    ------
    ResultFileError
        ``where`` followed by the field that is missing or wrong.
    """
    try:
        _check_metadata_fields(metadata)
    except (_Damaged, RabbitPinError, TypeError) as exc:
        raise ResultFileError(f"{where}: {_one_line(exc)}") from None


def _check_metadata_fields(metadata: Any) -> None:
    if not isinstance(metadata, dict):
        raise _Damaged(f"metadata must be an object, got {type(metadata).__name__}")
    m = "metadata"
    _check_string(_field(metadata, "urdf", m), "metadata.urdf")
    _check_sha256(_field(metadata, "urdf_sha256", m), "metadata.urdf_sha256")
    _check_string(_field(metadata, "robot", m), "metadata.robot", 256)
    _check_loading(metadata)
    _check_string(_field(metadata, "controller", m), "metadata.controller", 256)
    _check_string(_field(metadata, "rabbit_pin_version", m), "metadata.rabbit_pin_version", 64)
    options = _field(metadata, "options", m)
    if not isinstance(options, dict):
        raise _Damaged("metadata.options must be an object")
    SimulationOptions.from_dict(options)
    require_number(_field(metadata, "sample_time", m), "metadata.sample_time", positive=True)
    require_number(_field(metadata, "duration", m), "metadata.duration", positive=True)
    require_number(_field(metadata, "initial_foot_x", m), "metadata.initial_foot_x")
    max_steps = _field(metadata, "max_steps", m)
    if max_steps is not None:
        require_int(max_steps, "metadata.max_steps", minimum=1)
    require_int(
        _field(metadata, "initial_stance", m), "metadata.initial_stance", minimum=0, maximum=1
    )
    if _field(metadata, "stop_reason", m) not in _STOP_REASONS:
        raise _Damaged(f"metadata.stop_reason must be one of {_STOP_REASONS}")


def _check_loading(metadata: dict[str, Any]) -> None:
    """``locked`` ([name, value] pairs), ``feet`` (two frame names), ``dropped`` (names)."""
    locked = _field(metadata, "locked", "metadata")
    if not isinstance(locked, list) or len(locked) > _MAX_LOAD_ITEMS:
        raise _Damaged(f"metadata.locked must be a list of at most {_MAX_LOAD_ITEMS} pairs")
    for i, pair in enumerate(locked):
        if not isinstance(pair, list) or len(pair) != 2:
            raise _Damaged(f"metadata.locked[{i}] must be a pair [joint name, value]")
        _check_string(pair[0], f"metadata.locked[{i}][0]", 256)
        require_number(pair[1], f"metadata.locked[{i}][1]", "[rad or m]")
    feet = _field(metadata, "feet", "metadata")
    if not isinstance(feet, list) or len(feet) != 2:
        raise _Damaged("metadata.feet must be the two foot frame names")
    for i, name in enumerate(feet):
        _check_string(name, f"metadata.feet[{i}]", 256)
    dropped = _field(metadata, "dropped", "metadata")
    if not isinstance(dropped, list) or len(dropped) > _MAX_LOAD_ITEMS:
        raise _Damaged(f"metadata.dropped must be a list of at most {_MAX_LOAD_ITEMS} names")
    for i, name in enumerate(dropped):
        _check_string(name, f"metadata.dropped[{i}]", 1024)


def _check_failure(failure: Any) -> Failure | None:
    if failure is None:
        return None
    if not isinstance(failure, dict) or set(failure) != {"kind", "time", "step", "message"}:
        raise _Damaged("failure must be null or an object with kind, time, step and message")
    if failure["kind"] not in FAILURE_KINDS:
        raise _Damaged(f"failure.kind must be one of {FAILURE_KINDS}")
    require_number(failure["time"], "failure.time")
    require_int(failure["step"], "failure.step", minimum=0)
    _check_string(failure["message"], "failure.message", 10_000)
    return Failure(**failure)


def _read_meta(arrays: dict[str, np.ndarray]) -> dict[str, Any]:
    try:
        meta = json.loads(str(arrays["metadata"][()]))
    except (ValueError, RecursionError):
        raise _Damaged("its metadata is not valid JSON") from None
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        raise _Damaged(f"its metadata has no format tag {FORMAT!r}")
    version = meta.get("format_version")
    if type(version) is int and version in _OLDER_VERSIONS:
        raise _Old(
            f"is a version {version} walk record, which {_OLDER_VERSIONS[version]}; this "
            f"rabbit-pin reads version {FORMAT_VERSION}: run the walk again with --save (or "
            "WalkResult.save)"
        )
    if version != FORMAT_VERSION:
        raise _Old(
            f"is a walk record of version {short_repr(version)}; this rabbit-pin reads "
            f"version {FORMAT_VERSION} only"
        )
    return meta


def _check_values(arrays: dict[str, np.ndarray], n_steps: int, failure: Failure | None) -> None:
    """Row counts agree across entries; times, legs, indices and values are what a walk records.

    Every recorded value is finite, but in the last row of a walk that failed with a
    non-finite state (``failure.kind == "non-finite"``: the point where it stopped being
    finite, whose torque, force and height could not be evaluated), and a step's statistics
    where the walk leaves them NaN (no finite sample) or a friction ratio +inf (λn ≤ 0).
    """
    rows = {"samples": arrays["time"].shape[0], "steps": n_steps}
    for name, entry in RECORD_ENTRIES.items():
        if entry.rows in rows and arrays[name].shape[0] != rows[entry.rows]:
            raise _Damaged(
                f"entry {name!r} has {arrays[name].shape[0]} rows, expected {rows[entry.rows]}"
            )
    if rows["samples"] == 0:
        raise _Damaged("it has no samples")
    if arrays["touchdowns"].shape[0] > n_steps:
        raise _Damaged("it has more touchdowns than steps")
    pushes = arrays["pushes"]
    if not np.all(np.isfinite(pushes)) or np.any(np.diff(pushes[:, 0]) < 0.0):
        raise _Damaged("entry 'pushes' is not finite with non-decreasing times")
    time = arrays["time"]
    if not np.all(np.isfinite(time)) or np.any(np.diff(time) < 0.0):
        raise _Damaged("entry 'time' is not finite and non-decreasing")
    legs = (arrays["stance_leg"], arrays["steps_stance_leg"], arrays["touchdowns"][:, 1])
    if not all(np.all((leg == 0) | (leg == 1)) for leg in legs):
        raise _Damaged("a stance or touchdown leg index is not 0 or 1")
    if not np.array_equal(arrays["steps_index"], np.arange(n_steps)):
        raise _Damaged("entry 'steps_index' is not 0, 1, 2, ...")
    last = rows["samples"] - int(failure is not None and failure.kind == "non-finite")
    for name in SAMPLED_ARRAYS:
        finite = np.isfinite(arrays[name][:last])
        bad = np.flatnonzero(~finite.all(axis=tuple(range(1, finite.ndim))))
        if bad.size:
            raise _Damaged(
                f"entry {name!r} is not finite in row {bad[0]} (only the last row of a walk "
                "that failed with a non-finite state may be)"
            )
    if not np.all(np.isfinite(arrays["touchdowns"])):
        raise _Damaged("entry 'touchdowns' is not finite")
    for name in ("steps_start_time", "steps_duration", "steps_time_at_torque_limit",
                 "steps_z_post_impact_start"):
        if not np.all(np.isfinite(arrays[name])):
            raise _Damaged(f"entry {name!r} is not finite")
    # a step's statistics are NaN where none of its samples is finite, and a friction
    # ratio is +inf where λn ≤ 0; nothing else is infinite
    for name in ("steps_max_abs_torque", "steps_min_normal_force", "steps_min_swing_clearance"):
        if np.any(np.isinf(arrays[name])):
            raise _Damaged(f"entry {name!r} is infinite")
    if np.any(arrays["steps_max_friction_ratio"] == -np.inf):
        raise _Damaged("entry 'steps_max_friction_ratio' is -inf")
    for name in _STEP_OPTIONAL:
        present = arrays[f"steps_{name}_present"]
        if not np.all(np.isfinite(arrays[f"steps_{name}"][present])):
            raise _Damaged(f"entry 'steps_{name}' is not finite where present")


def load_result(path: str | Path) -> WalkResult:
    """Read a record written by :meth:`WalkResult.save`, trusting nothing in the file.

    Only the entries of :data:`RECORD_ENTRIES` are read; each one's size, dtype and shape
    are checked from the zip directory and its ``.npy`` header before its data is read,
    and the metadata is checked field by field.

    Parameters
    ----------
    path
        The ``.npz`` file (``str`` or ``os.PathLike``).

    Raises
    ------
    ParameterTypeError
        ``path`` is not a path.
    ResultFileError
        The file is missing, unreadable, larger than :data:`MAX_RECORD_BYTES`, not a
        rabbit-pin walk record, of another format version, or damaged: the message names
        the entry or field at fault.
    """
    p = require_path(path, "path")
    if p.is_dir():
        raise ResultFileError(f"{str(p)!r} is a folder, not a walk record: give the .npz file "
                              "that --save (WalkResult.save) wrote")
    if not p.is_file():
        raise ResultFileError(f"walk record {str(p)!r} not found")
    stage = "is not a rabbit-pin walk record"
    try:
        size = p.stat().st_size
        if size > MAX_RECORD_BYTES:
            raise _Damaged(
                f"the file has {size} bytes, more than the {MAX_RECORD_BYTES} a record may have"
            )
        arrays = _read_entries(p)
        meta = _read_meta(arrays)
        stage = "is a damaged walk record"
        n = require_int(
            _field(meta, "n_steps_records", "the record"),
            "n_steps_records",
            minimum=0,
            maximum=MAX_RECORD_SAMPLES,
        )
        failure = _check_failure(_field(meta, "failure", "the record"))
        _check_values(arrays, n, failure)
        _check_metadata_fields(_field(meta, "metadata", "the record"))
        steps = []
        for i in range(n):
            kw: dict[str, Any] = {}
            for name in _STEP_SCALARS:
                kw[name] = arrays[f"steps_{name}"][i].item()
            kw["z_post_impact_start"] = arrays["steps_z_post_impact_start"][i]
            for name in _STEP_OPTIONAL:
                present = bool(arrays[f"steps_{name}_present"][i])
                kw[name] = arrays[f"steps_{name}"][i] if present else None
            steps.append(StepRecord(**kw))
        return WalkResult(
            **{name: arrays[name] for name in SAMPLED_ARRAYS},
            touchdowns=arrays["touchdowns"],
            pushes=arrays["pushes"],
            steps=steps,
            failure=failure,
            metadata=meta["metadata"],
        )
    except _Old as exc:
        raise ResultFileError(f"{str(p)!r} {exc}") from None
    except (_Damaged, RabbitPinError, TypeError) as exc:
        raise ResultFileError(f"{str(p)!r} {stage} ({_one_line(exc)})") from None
    except (
        OSError,
        ValueError,
        EOFError,
        NotImplementedError,
        struct.error,
        zipfile.BadZipFile,
        zlib.error,
    ) as exc:  # what zipfile raises on a damaged archive
        raise ResultFileError(
            f"{str(p)!r} {stage} (cannot read it as .npz: {type(exc).__name__}: "
            f"{_one_line(exc)})"
        ) from None


# --- the robot of a record ------------------------------------------------------------------


def load_record_robot(
    result: WalkResult,
    urdf: str | Path | None = None,
    package_dirs: Sequence[str | Path] = (),
) -> Biped:
    """Load the robot a walk record was made with, and refuse any other.

    The record names its robot by the URDF's path and the SHA-256 of its bytes, and says
    how the loader reduced it (``metadata["locked"]`` and ``["feet"]``, given to
    :func:`~rabbit_pin.model.load_biped` again: Bolt's locked hip abductions). With ``urdf``
    given, that file is loaded and must have the recorded SHA-256. Without it, the recorded
    path is used; if that file is gone or has changed, the named robot
    (:func:`rabbit_pin.robots.robots`: shipped, or from an installed package such as Bolt's)
    with the recorded SHA-256 is used (the built-in robots move with the installation).

    Parameters
    ----------
    result
        The record.
    urdf
        Where the robot's URDF is now; ``None`` for the recorded path.
    package_dirs
        Folders for its ``package://`` meshes (:func:`~rabbit_pin.model.load_biped`).

    Returns
    -------
    Biped
        The robot, whose ``urdf_sha256``, ``locked`` joints and feet are the recorded ones.

    Raises
    ------
    RobotMismatchError
        ``urdf`` is another robot, or the recorded URDF is missing or changed and no
        named robot matches: give the URDF the walk was recorded with.
    ResultFileError
        The record's metadata does not name a robot.
    """
    result = require_instance(result, "result", WalkResult, "from load_result(path)")
    _check_metadata(result.metadata, "the walk record")
    meta = result.metadata
    recorded_path = str(meta["urdf"])
    recorded = str(meta["urdf_sha256"])
    locked = {str(name): float(value) for name, value in meta["locked"]}
    feet = tuple(str(name) for name in meta["feet"])

    def load(path: str | Path) -> Biped:  # as the walk's robot was loaded
        try:
            return load_biped(path, locked=locked or None, feet=feet, package_dirs=package_dirs)
        except RabbitPinError as exc:  # the right file: what the record says of it is wrong
            raise ResultFileError(
                f"the record's robot {str(path)!r} cannot be loaded as the record says (feet "
                f"{list(feet)}, locked {locked}): {' '.join(str(exc).split())[:300]}; the "
                "record's metadata is damaged, or it was made by another rabbit-pin"
            ) from None

    if urdf is not None:
        given = require_path(urdf, "urdf").expanduser().resolve()
        found = urdf_file_sha256(given)
        if found is None:  # a file that cannot be read says why
            found = load_biped(given).urdf_sha256
        if found == recorded:
            return load(given)
        raise RobotMismatchError(
            recorded_path,
            recorded,
            str(given),
            found,
            f"the URDF {str(given)!r} (SHA-256 {found[:12]}…) is not the robot of this "
            f"record, which was made with {recorded_path!r} (SHA-256 {recorded[:12]}…); "
            "give the URDF the walk was recorded with",
        )
    now = urdf_file_sha256(recorded_path)
    if now == recorded:
        return load(recorded_path)
    spec = robot_with_sha256(recorded)  # a named robot: shipped, or from a package (Bolt)
    if spec is not None:
        return load(spec.urdf())
    state = (
        "is missing" if now is None else f"has changed since the walk (SHA-256 now {now[:12]}…)"
    )
    raise RobotMismatchError(
        recorded_path,
        recorded,
        recorded_path,
        now,
        f"the record's robot URDF {recorded_path!r} {state}; give the URDF the walk was "
        f"recorded with (SHA-256 {recorded[:12]}…), e.g. rabbit-pin view --urdf PATH",
    )
