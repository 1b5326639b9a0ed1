"""The record of a simulated walk: sampled trajectories, per-step records, the failure.

A :class:`WalkResult` is written to a single ``.npz`` file by :meth:`WalkResult.save` and
read back by :func:`load_result`, bit for bit. The file holds only numeric arrays and
one JSON string (``metadata``); it is read with ``allow_pickle=False``.
"""

from __future__ import annotations

import json
import math
import zipfile
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, cast

import numpy as np

from rabbit_pin.exceptions import ResultFileError

from .failure import Failure
from .options import SimulationOptions

#: ``format`` tag of the metadata; a file without it is not a walk record.
FORMAT = "rabbit-pin-walk"
#: Version of the file layout.
FORMAT_VERSION = 1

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
        Smallest swing-foot height over the output samples in the middle half of the step,
        ``start + duration/4 ≤ t ≤ start + 3·duration/4`` (away from lift-off and
        touchdown, where it is 0 by definition) [m]; NaN if no sample falls there.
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

    def __post_init__(self) -> None:
        n = None
        for name, trailing in SAMPLED_ARRAYS.items():
            dtype = np.int64 if name == "stance_leg" else np.float64
            arr = np.asarray(getattr(self, name), dtype=dtype)
            if n is None:
                n = arr.shape[0] if arr.ndim else 0
            if arr.shape != (n, *trailing):
                raise ValueError(f"{name} has shape {arr.shape}, expected {(n, *trailing)}")
            object.__setattr__(self, name, _frozen(arr))
        td = np.asarray(self.touchdowns, dtype=float).reshape(-1, 4)
        object.__setattr__(self, "touchdowns", _frozen(td))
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
        """The :class:`SimulationOptions` of the run."""
        return SimulationOptions.from_dict(self.metadata["options"])

    def summary(self) -> dict[str, Any]:
        """Headline numbers of the walk, JSON-serialisable (NaN becomes ``None``)."""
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
            "urdf": self.metadata.get("urdf"),
            "options": self.metadata.get("options"),
            "controller": self.metadata.get("controller"),
        }
        if self.time.size and out["final_time"] > 0:
            out["mean_speed"] = out["distance"] / out["final_time"]
        return _json_clean(out)

    def write_json(self, path: str | Path) -> None:
        """Write :meth:`summary` to ``path`` as indented JSON."""
        Path(path).write_text(json.dumps(self.summary(), indent=2, allow_nan=False) + "\n")

    # --- files ---------------------------------------------------------------------------
    def save(self, path: str | Path) -> None:
        """Write the record to ``path`` (``.npz``; the name is used as given).

        Every array is stored as is, the steps as stacked arrays, the rest as a JSON string.
        """
        arrays: dict[str, np.ndarray] = {name: getattr(self, name) for name in SAMPLED_ARRAYS}
        arrays["touchdowns"] = self.touchdowns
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
            dtype: type = float
            if name in ("index", "stance_leg"):
                dtype = np.int64
            elif name == "torque_saturated":
                dtype = bool
            arrays[f"steps_{name}"] = np.array([getattr(s, name) for s in self.steps], dtype=dtype)
        meta = {
            "format": FORMAT,
            "format_version": FORMAT_VERSION,
            "metadata": self.metadata,
            "failure": None if self.failure is None else self.failure.to_dict(),
            "n_steps_records": n,
        }
        arrays["metadata"] = np.array(json.dumps(meta))
        with open(Path(path), "wb") as f:
            cast(Any, np.savez)(f, **arrays)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, WalkResult):
            return NotImplemented
        return (
            all(_same(getattr(self, n), getattr(other, n)) for n in (*SAMPLED_ARRAYS, "touchdowns"))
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


def load_result(path: str | Path) -> WalkResult:
    """Read a record written by :meth:`WalkResult.save`.

    Raises
    ------
    ResultFileError
        The file is missing, unreadable, or not a rabbit-pin walk record.
    """
    p = Path(path)
    if not p.is_file():
        raise ResultFileError(f"walk record {str(p)!r} not found")
    try:
        with np.load(p, allow_pickle=False) as npz:
            arrays = {k: npz[k] for k in npz.files}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
        raise ResultFileError(
            f"{str(p)!r} is not a rabbit-pin walk record (cannot read it as .npz: "
            f"{type(exc).__name__})"
        ) from None
    try:
        meta = json.loads(str(arrays["metadata"][()]))
    except (KeyError, ValueError, TypeError):
        raise ResultFileError(
            f"{str(p)!r} is not a rabbit-pin walk record (no readable metadata)"
        ) from None
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        raise ResultFileError(f"{str(p)!r} is not a rabbit-pin walk record (wrong format tag)")
    if meta.get("format_version") != FORMAT_VERSION:
        raise ResultFileError(
            f"{str(p)!r}: walk record version {meta.get('format_version')!r} is not supported "
            f"(this is version {FORMAT_VERSION})"
        )
    try:
        n = int(meta["n_steps_records"])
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
        failure = None if meta["failure"] is None else Failure(**meta["failure"])
        return WalkResult(
            **{name: arrays[name] for name in SAMPLED_ARRAYS},
            touchdowns=arrays["touchdowns"],
            steps=steps,
            failure=failure,
            metadata=meta["metadata"],
        )
    except (KeyError, IndexError, TypeError, ValueError) as exc:
        raise ResultFileError(
            f"{str(p)!r}: damaged walk record ({type(exc).__name__}: {exc})"
        ) from None
