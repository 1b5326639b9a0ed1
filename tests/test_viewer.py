"""Tests of the Meshcat viewer: frame resampling, HTML export, server lifecycle, shapes."""

from __future__ import annotations

import base64
import json
import re
import socket
import subprocess
import sys
import threading
import time
import urllib.request
import uuid
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from rabbit_pin import viewer
from rabbit_pin.exceptions import ParameterError, ResultFileError, ViewerError
from rabbit_pin.model import Biped, load_biped
from rabbit_pin.viewer.frames import frame_count, sample_configurations
from rabbit_pin.viewer.geometry import visual_model
from rabbit_pin.viewer.html import walk_html

meshcat = pytest.importorskip("meshcat")
psutil = pytest.importorskip("psutil")

FPS = 30.0
SAMPLE_TIME = 0.005  # [s]


@dataclass
class Walk:
    """A walk record built in the test (duck-typed ``WalkTrajectory``)."""

    time: np.ndarray
    q: np.ndarray
    stance_leg: np.ndarray
    touchdowns: np.ndarray


def feet_in_world(biped: Biped, q: np.ndarray) -> np.ndarray:
    data = biped.model.createData()
    pin.framesForwardKinematics(biped.model, data, q)
    return np.array([data.oMf[leg.foot_frame].translation.copy() for leg in biped.legs])


def scripted_motion(biped: Biped, duration: float = 2.0, step_period: float = 0.5) -> Walk:
    """Base moving forward, legs swinging sinusoidally in antiphase, a repeated time at
    each touchdown (when the swing leg passes its front-most angle)."""
    n_steps = int(round(duration / step_period))
    n = int(round(step_period / SAMPLE_TIME))
    times, qs, stance, touchdowns = [], [], [], []
    omega = np.pi / step_period  # one half cycle per step
    for k in range(n_steps):
        for i in range(n + 1):  # both ends: the last sample of a step is pre-impact
            t = k * step_period + i * SAMPLE_TIME
            q = np.zeros(7)
            q[0] = 0.9 * t  # [m]
            q[1] = 0.75 + 0.02 * np.cos(2.0 * omega * t)
            q[2] = 0.05
            swing = 0.35 * np.cos(omega * t)
            q[biped.legs[0].hip_q] = swing
            q[biped.legs[1].hip_q] = -swing
            q[biped.legs[0].knee_q] = 0.3 * max(0.0, np.sin(omega * t))
            q[biped.legs[1].knee_q] = 0.3 * max(0.0, -np.sin(omega * t))
            times.append(t)
            qs.append(q)
            stance.append(k % 2)
        t_td = (k + 1) * step_period
        new_stance = (k + 1) % 2
        foot = feet_in_world(biped, qs[-1])[new_stance]
        touchdowns.append((t_td, new_stance, foot[0], foot[2]))
    return Walk(
        time=np.array(times),
        q=np.array(qs),
        stance_leg=np.array(stance),
        touchdowns=np.array(touchdowns),
    )


@pytest.fixture(scope="module")
def biped() -> Biped:
    return load_biped()


@pytest.fixture(scope="module")
def walk(biped: Biped) -> Walk:
    return scripted_motion(biped)


def test_walk_matches_protocol(walk: Walk) -> None:
    assert isinstance(walk, viewer.WalkTrajectory)
    assert np.any(np.diff(walk.time) == 0.0), "the scripted walk must repeat impact times"


# --- frames ----------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("rate", "expected"),
    [(1.0, 61), (0.5, 121), (2.0, 31), (3.0, 21), (0.7, 86), (0.15, 401), (4.0, 16)],
)
def test_one_frame_per_displayed_sample(walk: Walk, rate: float, expected: int) -> None:
    duration = walk.time[-1] - walk.time[0]
    assert duration == pytest.approx(2.0)
    frames = viewer.animation_frames(walk, rate=rate, fps=FPS)
    # K = floor(duration · fps / rate) + 1, asserted with the number worked out by hand.
    assert len(frames) == expected
    assert frame_count(duration, rate, FPS) == expected
    k = np.arange(expected)
    np.testing.assert_allclose(frames.times, walk.time[0] + k * rate / FPS, rtol=0, atol=1e-12)
    assert frames.times[-1] <= walk.time[-1]
    assert walk.time[0] + expected * rate / FPS > walk.time[-1] + 1e-9
    assert frames.q.shape == (expected, 7)


def test_frame_count_between_multiples() -> None:
    assert frame_count(1.11, 1.0, 30.0) == 34  # 33.3 -> 33 -> 34 frames
    assert frame_count(0.0, 1.0, 30.0) == 1
    assert frame_count(1.0, 1.0, 24.0) == 25


@pytest.mark.parametrize("rate", [0.15, 0.3, 0.6])
def test_feet_of_frames_equal_feet_of_samples(biped: Biped, walk: Walk, rate: float) -> None:
    """Frame times fall on samples (rate / fps is a multiple of the sample time)."""
    frames = viewer.animation_frames(walk, rate=rate, fps=FPS)
    checked = 0
    for t, q in zip(frames.times, frames.q, strict=True):
        hits = np.flatnonzero(np.abs(walk.time - t) < 1e-9)
        assert hits.size > 0, f"frame time {t} s is not a sample time"
        j = hits[-1]  # the post-impact sample at a repeated time
        np.testing.assert_allclose(
            feet_in_world(biped, q),
            feet_in_world(biped, walk.q[j]),
            rtol=0,
            atol=1e-9,
            err_msg=f"feet differ at t = {t} s",
        )
        checked += 1
    assert checked == len(frames)


def test_interpolation_and_post_impact_sample() -> None:
    time_ = np.array([0.0, 1.0, 1.0, 2.0])
    q = np.array([[0.0], [1.0], [5.0], [7.0]])  # a jump at t = 1 (impact)
    at = np.array([0.0, 0.25, 0.999, 1.0, 1.5, 2.0])
    got = sample_configurations(time_, q, at)[:, 0]
    np.testing.assert_allclose(got, [0.0, 0.25, 0.999, 5.0, 6.0, 7.0], atol=1e-12)


def test_frames_at_impact_take_post_impact_stance(biped: Biped, walk: Walk) -> None:
    frames = viewer.animation_frames(walk, rate=0.3, fps=FPS)  # every 10 ms
    k = int(np.argmin(np.abs(frames.times - 0.5)))
    assert frames.times[k] == pytest.approx(0.5, abs=1e-12)
    assert frames.stance_leg[k] == 1
    assert frames.stance_leg[k - 1] == 0


def test_bad_inputs_raise(walk: Walk) -> None:
    with pytest.raises(ParameterError):
        viewer.animation_frames(walk, rate=0.0)
    with pytest.raises(ParameterError):
        viewer.animation_frames(walk, rate=float("nan"))
    bad = Walk(walk.time, walk.q[:, :5], walk.stance_leg, walk.touchdowns)
    with pytest.raises(ResultFileError, match="q has shape"):
        viewer.animation_frames(bad)
    back = Walk(walk.time[::-1].copy(), walk.q, walk.stance_leg, walk.touchdowns)
    with pytest.raises(ResultFileError, match="time decreases"):
        viewer.animation_frames(back)
    with pytest.raises(ResultFileError, match="no attribute"):
        viewer.animation_frames(object())  # type: ignore[arg-type]


# --- playback timing and touchdown markers ---------------------------------------------
#
# The rule (docs/viewer.md): frame k is displayed k / fps after the start and shows the walk
# at t0 + k · rate / fps; a touchdown marker is shown from its touchdown time on, so marker
# i is visible in frame k exactly when t0 + k · rate / fps >= t_i. The first frames below
# are worked out by hand from that rule, never through the viewer's own functions.

#: (step period [s], rate) -> first frame showing each of the four touchdown markers,
#: None when the touchdown is after the last frame. fps = 30; touchdowns at 1, 2, 3, 4
#: step periods; K = floor(4 · period · 30 / rate) + 1 frames.
MARKER_CASES = {
    # 0.5 · 30 / 1 = 15 exactly: touchdowns fall on frames 15, 30, 45, 60 (K = 61)
    "on-frames": (0.5, 1.0, [15, 30, 45, 60]),
    # 0.49 · 30 / 0.7 = 21 exactly, but 21 · (0.7 / 30) rounds to 0.48999999999999994 s
    # in floating point: frames 21, 42, 63, 84 (K = 85)
    "on-frames-rounded-below": (0.49, 0.7, [21, 42, 63, 84]),
    # 0.5 · 30 / 0.7 = 21.43: the first frame after each touchdown, 22, 43, 65; the
    # last touchdown (85.7) is after the last frame (K = 86)
    "between-frames": (0.5, 0.7, [22, 43, 65, None]),
}


def visible_from(first: int | None, n_frames: int) -> list[bool]:
    """Visibility of a marker in frames 0 .. n_frames − 1 when it appears at ``first``."""
    return [first is not None and k >= first for k in range(n_frames)]


class FakeClock:
    """Time that moves only when the player sleeps; Ctrl-C once it would pass ``stop`` [s]."""

    def __init__(self, stop: float) -> None:
        self.t = 0.0
        self.stop = stop

    def now(self) -> float:
        return self.t

    def sleep(self, seconds: float) -> None:
        assert seconds > 0.0
        if self.t + seconds > self.stop:
            self.t = self.stop
            raise KeyboardInterrupt
        self.t += seconds


@dataclass
class Played:
    """What ``viewer.animate`` did under a fake clock, without a server."""

    shown: list[tuple[float, float]]  # (clock [s], walk time shown [s]) per scene.show
    commands: list[tuple[float, dict]]  # (clock [s], meshcat command) per command sent
    stopped: bool


def play_offline(
    biped: Biped, walk: Walk, rate: float, loop: bool, stop: float,
    monkeypatch: pytest.MonkeyPatch,
) -> Played:
    """Run ``viewer.animate`` on a fake clock, with a recording visualizer as its server."""
    from rabbit_pin.viewer import player
    from rabbit_pin.viewer.html import RecordingWindow
    from rabbit_pin.viewer.scene import WalkScene

    clock = FakeClock(stop)
    played = Played(shown=[], commands=[], stopped=False)

    class Window(RecordingWindow):
        def send(self, command) -> None:
            played.commands.append((clock.now(), command.lower()))
            super().send(command)

    class Server:
        web_url = "http://127.0.0.1:7000/static/"

        def __init__(self, port: int | None = None) -> None:
            pass

        def start(self) -> Server:
            return self

        def visualizer(self):
            return meshcat.Visualizer(window=Window())

        def stop(self) -> None:
            played.stopped = True

    class Scene(WalkScene):
        def show(self, vis, q: np.ndarray, time: float) -> None:
            played.shown.append((clock.now(), time))
            super().show(vis, q, time)

    monkeypatch.setattr(player, "MeshcatServer", Server)
    monkeypatch.setattr(player, "WalkScene", Scene)
    viewer.animate(biped, walk, rate=rate, loop=loop, fps=FPS, print_fn=lambda _: None,
                   clock=clock)
    return played


@pytest.mark.parametrize("rate", [2.0, 0.7])
def test_live_player_shows_frame_k_at_k_over_fps(biped: Biped, walk: Walk, rate: float,
                                                 monkeypatch: pytest.MonkeyPatch) -> None:
    """One pass (loop=False): frame k, showing t0 + k·rate/fps, is displayed at k/fps."""
    n = {2.0: 31, 0.7: 86}[rate]  # floor(2 s · 30 / rate) + 1
    played = play_offline(biped, walk, rate, loop=False, stop=100.0, monkeypatch=monkeypatch)
    assert played.shown[0] == (0.0, 0.0)  # the first frame, drawn before the URL is printed
    clock, shown = np.array(played.shown[1:]).T
    assert clock.size == n
    k = np.arange(n)
    np.testing.assert_allclose(clock, k / FPS, rtol=0, atol=1e-12)
    np.testing.assert_allclose(shown, k * rate / FPS, rtol=0, atol=1e-12)
    assert played.stopped  # Ctrl-C at 100 s: the last frame stayed on screen until then


def test_live_player_loops_with_the_period_of_the_exported_clip(
    biped: Biped, walk: Walk, monkeypatch: pytest.MonkeyPatch
) -> None:
    """loop=True: pass p starts at p·(K − 1)/fps, the length of the exported clip, and
    shows frame k at that start + k/fps. Ctrl-C at 2.51 s, in the third pass."""
    n, rate = 31, 2.0
    played = play_offline(biped, walk, rate, loop=True, stop=2.51, monkeypatch=monkeypatch)
    clock, shown = np.array(played.shown[1:]).T
    k = np.concatenate([np.arange(n), np.arange(n), np.arange(16)])  # 2 + 15/30 < 2.51
    start = np.repeat([0.0, 1.0, 2.0], [n, n, 16])  # (K − 1) / fps = 30 / 30 = 1 s
    assert clock.size == k.size
    np.testing.assert_allclose(clock, start + k / FPS, rtol=0, atol=1e-12)
    np.testing.assert_allclose(shown, k * rate / FPS, rtol=0, atol=1e-12)
    assert played.stopped


def marker_walk(biped: Biped, period: float) -> Walk:
    """Four steps of ``period``: touchdowns at 1, 2, 3, 4 periods."""
    record = scripted_motion(biped, duration=4 * period, step_period=period)
    np.testing.assert_allclose(record.touchdowns[:, 0], period * np.arange(1, 5), atol=1e-15)
    return record


@pytest.mark.parametrize("case", MARKER_CASES)
def test_markers_switch_on_at_the_touchdown_frame(biped: Biped, case: str) -> None:
    """In the scene's own rule and in the exported animation, marker i is hidden up to
    the frame before its touchdown and shown from the touchdown frame on."""
    from rabbit_pin.viewer.scene import WalkScene

    period, rate, first = MARKER_CASES[case]
    record = marker_walk(biped, period)
    frames = viewer.animation_frames(record, rate=rate, fps=FPS)
    n = len(frames)
    scene = WalkScene(biped, viewer.check_trajectory(record, biped.nq))
    for i, k0 in enumerate(first):
        path = f"rabbit/touchdowns/{i}"
        got = [dict(scene.marker_visibility(float(t)))[path] for t in frames.times]
        assert got == visible_from(k0, n), f"marker {i}: first frame {got.index(True)}"
    # the exported clip: a boolean track holds each key's value until the next key
    (anim,) = [c for c in decoded_commands(walk_html(biped, record, rate=rate))
               if c["type"] == "set_animation"]
    clips = {a["path"]: a["clip"] for a in anim["animations"]}
    for i, k0 in enumerate(first):
        (track,) = clips[f"/meshcat/rabbit/touchdowns/{i}"]["tracks"]
        keys = [(key["time"], key["value"]) for key in track["keys"]]
        assert keys[0][0] == 0 and keys[-1][0] == n - 1
        held = [next(v for t, v in reversed(keys) if t <= k) for k in range(n)]
        assert held == visible_from(k0, n), f"marker {i}: keys {keys}"


@pytest.mark.parametrize("case", MARKER_CASES)
def test_live_player_shows_markers_at_their_touchdown_frame(
    biped: Biped, case: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The live player hides every marker with the first frame and shows marker i when
    it displays the touchdown frame k_i, at k_i / fps; nothing else changes it."""
    period, rate, first = MARKER_CASES[case]
    played = play_offline(biped, marker_walk(biped, period), rate, loop=False, stop=100.0,
                          monkeypatch=monkeypatch)
    for i, k0 in enumerate(first):
        changes = [(t, c["value"]) for t, c in played.commands
                   if c["type"] == "set_property" and c["property"] == "visible"
                   and c["path"] == f"/meshcat/rabbit/touchdowns/{i}"]
        expected = [(0.0, False)] + ([] if k0 is None else [(k0 / FPS, True)])
        assert [v for _, v in changes] == [v for _, v in expected], changes
        np.testing.assert_allclose([t for t, _ in changes], [t for t, _ in expected],
                                   rtol=0, atol=1e-12, err_msg=f"marker {i}")


def test_only_a_trailing_run_of_non_finite_states_is_cut(walk: Walk) -> None:
    from rabbit_pin.viewer.trajectory import finite_prefix

    q = walk.q.copy()
    q[-3:, 2] = np.nan  # the end of a walk that failed as "non-finite"
    shown, cut = finite_prefix(Walk(walk.time, q, walk.stance_leg, walk.touchdowns), 7)
    assert cut == 3 and shown.time.tolist() == walk.time[:-3].tolist()
    np.testing.assert_array_equal(shown.q, walk.q[:-3])
    assert np.all(shown.touchdowns[:, 0] <= shown.time[-1])
    # malformed touchdowns in a cut record are check_trajectory's to report, not an IndexError
    with pytest.raises(ResultFileError):
        finite_prefix(Walk(walk.time, q, walk.stance_leg, np.zeros(3)), 7)
    q[10, 4] = np.inf  # and one inside the walk: not drawable
    middle = Walk(walk.time, q, walk.stance_leg, walk.touchdowns)
    with pytest.raises(ResultFileError, match=r"not finite at 1 of its .* first at sample 10"):
        finite_prefix(middle, 7)
    with pytest.raises(ResultFileError, match="first at sample 10"):
        viewer.animation_frames(middle)
    q[:] = np.nan
    with pytest.raises(ResultFileError, match="none of its .* configurations q is finite"):
        finite_prefix(Walk(walk.time, q, walk.stance_leg, walk.touchdowns), 7)


def test_a_walk_that_failed_non_finite_is_viewed_up_to_its_last_finite_state(
    biped: Biped, tmp_path: Path
) -> None:
    from bounded import run_cli

    from rabbit_pin.sim import SimulationOptions, load_result, pinned_initial_state, simulate

    class Blowup:  # the swing knee's torque overflows the state at t = 0.0123 s
        sample_time = 0.05

        def start_step(self, *args: object) -> None:
            pass

        def update(self, *args: object) -> None:
            return None

        def torque(self, t, q, v, stance, command):
            return np.array([0.0, 0.0, 0.0, 1e300 * max(t - 0.0123, 0.0)])

    import dataclasses

    legs = tuple(dataclasses.replace(leg, hip_effort_limit=np.inf, knee_effort_limit=np.inf)
                 for leg in biped.legs)
    robot = dataclasses.replace(biped, legs=legs)
    z = np.r_[0.0, -0.1, -0.3, 0.2, 0.6, np.zeros(5)]
    q0, v0 = pinned_initial_state(robot, z, 0)
    result = simulate(robot, Blowup(), q0, v0, 0, 1.0, SimulationOptions(mu0=1e3))
    assert result.failure is not None and result.failure.kind == "non-finite"
    assert not np.isfinite(result.q[-1]).any() and np.isfinite(result.q[:-1]).all()
    record = tmp_path / "nan.npz"
    result.save(record)
    assert load_result(record) == result  # NaN samples load, bit for bit
    html = tmp_path / "nan.html"
    done = run_cli("view", str(record), "--html", str(html), cwd=tmp_path, timeout=60)
    assert done.returncode == 0, done.stderr
    assert "the last 1 sample(s) of the record are not finite" in done.stderr
    assert "up to t = 0.01 s" in done.stderr and html.is_file()


# --- HTML export -----------------------------------------------------------------------

_COMMAND = re.compile(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)")
_NAMESPACES = {"http://www.w3.org/1999/xhtml", "http://www.w3.org/2000/svg"}


def decoded_commands(html: str) -> list[dict]:
    import umsgpack

    return [umsgpack.unpackb(base64.b64decode(m.group(1))) for m in _COMMAND.finditer(html)]


def test_export_is_self_contained(biped: Biped, walk: Walk, tmp_path: Path) -> None:
    out = viewer.export_html(biped, walk, tmp_path / "walk.html", rate=1.0)
    assert out == (tmp_path / "walk.html").absolute()
    html = out.read_text(encoding="utf-8")
    assert viewer.external_urls(html) == []
    # Independently: no src/href attribute anywhere points to a network location, and
    # every absolute http(s) URL left in the file is an XML namespace name.
    assert not re.search(r"""(src|href)\s*=\s*["']?\s*(https?:)?//""", html, re.IGNORECASE)
    urls = set(re.findall(r"https?://[^\s\"'<>)]+", html))
    assert urls <= _NAMESPACES, urls - _NAMESPACES
    assert not re.search(r"<(script|link|img|iframe)\b[^>]*\b(src|href)\s*=", html, re.IGNORECASE)


def test_the_same_walk_exports_to_the_same_bytes(biped: Biped, walk: Walk) -> None:
    # meshcat's ids are uuid1 (time and host); the export renames them by rank
    first, second = walk_html(biped, walk), walk_html(biped, walk)
    assert first == second
    ids: set[str] = set()

    def collect(value: object) -> None:
        if isinstance(value, str) and re.fullmatch(r"[0-9a-f-]{36}", value):
            ids.add(value)
        elif isinstance(value, dict):
            for v in value.values():
                collect(v)
        elif isinstance(value, list):
            for v in value:
                collect(v)

    for command in decoded_commands(first):
        collect(command)
    ranks = sorted(uuid.UUID(i).int for i in ids)
    assert ranks == list(range(1, len(ranks) + 1)) and len(ranks) > 10


def test_exported_animation_has_one_key_per_frame(biped: Biped, walk: Walk) -> None:
    rate = 0.7
    html = walk_html(biped, walk, rate=rate)
    frames = viewer.animation_frames(walk, rate=rate)
    anims = [c for c in decoded_commands(html) if c["type"] == "set_animation"]
    assert len(anims) == 1
    cmd = anims[0]
    assert cmd["options"]["play"] is True  # autoplay on load
    assert cmd["options"]["repetitions"] == float("inf")  # loop
    clips = {a["path"]: a["clip"] for a in cmd["animations"]}
    torso = next(p for p in clips if p.endswith("/visuals/torso_0"))
    for track in clips[torso]["tracks"]:
        assert [key["time"] for key in track["keys"]] == list(range(len(frames)))
    assert clips[torso]["fps"] == FPS
    # The torso visual at frame k sits where forward kinematics puts it at frame k.
    geom = visual_model(biped)
    gdata = geom.createData()
    data = biped.model.createData()
    world = next(p for p in clips if p.endswith("/rabbit"))
    position = next(t for t in clips[torso]["tracks"] if t["name"] == ".position")
    world_pos = next(t for t in clips[world]["tracks"] if t["name"] == ".position")
    gid = geom.getGeometryId("torso_0")
    for k in (0, len(frames) // 2, len(frames) - 1):
        pin.forwardKinematics(biped.model, data, frames.q[k])
        pin.updateGeometryPlacements(biped.model, data, geom, gdata)
        np.testing.assert_allclose(
            position["keys"][k]["value"], gdata.oMg[gid].translation, atol=1e-9
        )
        # Camera follow: the world node is shifted by minus the hip x.
        assert world_pos["keys"][k]["value"][0] == pytest.approx(-frames.q[k, 0], abs=1e-9)
    # Touchdown markers: one sphere per touchdown, appearing at its time.
    markers = sorted(p for p in clips if "/touchdowns/" in p)
    assert len(markers) == len(walk.touchdowns)
    for path in markers:
        (track,) = clips[path]["tracks"]
        assert track["name"] == ".visible"
        assert track["keys"][-1]["time"] == len(frames) - 1  # spans the whole clip


#: Leg colours of rabbit.urdf's materials "left_blue" (leg 0) and "right_red" (leg 1).
URDF_LEG_RGB = {0: (0.15, 0.35, 0.85), 1: (0.85, 0.2, 0.15)}


def test_markers_stand_at_their_touchdowns_in_their_legs_colour(biped: Biped, walk: Walk):
    """Marker i: a sphere at the touchdown's (x, z), at the lateral offset of that leg's
    foot, coloured as the leg in the URDF (within one step of 255)."""
    data = biped.model.createData()
    pin.framesForwardKinematics(biped.model, data, pin.neutral(biped.model))
    lateral = [data.oMf[leg.foot_frame].translation[1] for leg in biped.legs]
    assert lateral[0] == -lateral[1] != 0.0
    commands = decoded_commands(walk_html(biped, walk))
    assert sorted(walk.touchdowns[:, 1]) == [0, 0, 1, 1]  # both legs are checked
    for i, (_, leg, x, z) in enumerate(walk.touchdowns):
        path = f"/meshcat/rabbit/touchdowns/{i}"
        (obj,) = [c for c in commands if c["type"] == "set_object" and c["path"] == path]
        (geometry,) = obj["object"]["geometries"]
        assert geometry["type"] == "SphereGeometry" and geometry["radius"] == 0.03
        color = obj["object"]["materials"][0]["color"]
        rgb = np.array([(color >> 16) & 255, (color >> 8) & 255, color & 255])
        np.testing.assert_allclose(rgb, 255 * np.array(URDF_LEG_RGB[int(leg)]), atol=1.0,
                                   err_msg=f"marker {i} (leg {leg:.0f})")
        (placed,) = [c for c in commands if c["type"] == "set_transform" and c["path"] == path]
        matrix = np.array(placed["matrix"]).reshape(4, 4).T  # meshcat sends column-major
        np.testing.assert_allclose(matrix[:3, 3], [x, lateral[int(leg)], z], atol=1e-15)
        np.testing.assert_array_equal(matrix[:3, :3], np.eye(3))


def test_ground_top_is_z_0_and_the_trace_follows_the_hip(biped: Biped, walk: Walk) -> None:
    """docs/viewer.md: the ground is a thin box whose top face is z = 0, under the whole
    walk; the hip trace is the line through the hip positions (x, 0, z) of the samples."""
    commands = decoded_commands(walk_html(biped, walk))

    def one(kind: str, path: str) -> dict:
        (command,) = [c for c in commands if c["type"] == kind and c["path"] == path]
        return command

    (box,) = one("set_object", "/meshcat/rabbit/ground")["object"]["geometries"]
    placed = np.array(one("set_transform", "/meshcat/rabbit/ground")["matrix"]).reshape(4, 4).T
    assert box["type"] == "BoxGeometry"
    assert placed[2, 3] + 0.5 * box["depth"] == pytest.approx(0.0, abs=1e-15)  # top face
    x_lo, x_hi = placed[0, 3] - 0.5 * box["width"], placed[0, 3] + 0.5 * box["width"]
    assert x_lo < walk.q[:, 0].min() and walk.q[:, 0].max() < x_hi
    (line,) = one("set_object", "/meshcat/rabbit/hip_trace")["object"]["geometries"]
    packed = line["data"]["attributes"]["position"]["array"].data  # float32, point by point
    points = np.frombuffer(packed, dtype="<f4").reshape(-1, 3)
    data = biped.model.createData()
    hips = []
    for q in walk.q:
        pin.forwardKinematics(biped.model, data, q)
        hip = data.oMi[biped.legs[0].hip_joint].translation
        hips.append((hip[0], 0.0, hip[2]))
    np.testing.assert_allclose(points, hips, rtol=0, atol=1e-6)  # float32


def test_export_once_plays_once(biped: Biped, walk: Walk) -> None:
    html = walk_html(biped, walk, loop=False)
    (cmd,) = [c for c in decoded_commands(html) if c["type"] == "set_animation"]
    assert cmd["options"]["repetitions"] == 1


@pytest.mark.parametrize("where", ["missing_dir", "is_dir"])
def test_unwritable_path_raises_one_line(
    biped: Biped, walk: Walk, tmp_path: Path, where: str
) -> None:
    path = tmp_path / "no" / "such" / "dir" / "w.html" if where == "missing_dir" else tmp_path
    with pytest.raises(ViewerError) as err:
        viewer.export_html(biped, walk, path)
    message = str(err.value)
    assert "\n" not in message
    assert str(path) in message


# --- default shapes --------------------------------------------------------------------


@pytest.fixture(scope="module")
def bare_biped(tmp_path_factory: pytest.TempPathFactory) -> Biped:
    text = Path(load_biped().urdf).read_text(encoding="utf-8")
    stripped = re.sub(r"<visual>.*?</visual>", "", text, flags=re.DOTALL)
    assert "<visual" not in stripped
    path = tmp_path_factory.mktemp("urdf") / "rabbit_no_visuals.urdf"
    path.write_text(stripped, encoding="utf-8")
    return load_biped(path)


def test_default_shapes(bare_biped: Biped, tmp_path: Path) -> None:
    geom = visual_model(bare_biped)
    names = [g.name for g in geom.geometryObjects]
    assert names[0] == "default_torso"
    assert len(names) == 7  # torso + (femur, tibia, foot) per leg
    data = bare_biped.model.createData()
    gdata = geom.createData()
    walk = scripted_motion(bare_biped, duration=1.0)
    q = walk.q[37]
    pin.framesForwardKinematics(bare_biped.model, data, q)
    pin.updateGeometryPlacements(bare_biped.model, data, geom, gdata)
    for i, leg in enumerate(bare_biped.legs):
        knee = data.oMi[leg.knee_joint].translation
        foot = data.oMf[leg.foot_frame].translation
        tibia = gdata.oMg[geom.getGeometryId(f"default_leg{i}_tibia")]
        np.testing.assert_allclose(tibia.translation, 0.5 * (knee + foot), atol=1e-12)
        # The cylinder axis (local z) lies along the segment.
        axis = tibia.rotation[:, 2]
        seg = (knee - foot) / np.linalg.norm(knee - foot)
        assert abs(abs(axis @ seg) - 1.0) < 1e-12
        femur = geom.geometryObjects[geom.getGeometryId(f"default_leg{i}_femur")]
        assert femur.geometry.halfLength == pytest.approx(0.5 * leg.femur_length)
    colors = {tuple(np.round(geom.geometryObjects[i].meshColor, 3)) for i in (1, 4)}
    assert len(colors) == 2, "legs must have different colours"
    out = viewer.export_html(bare_biped, walk, tmp_path / "bare.html")
    html = out.read_text(encoding="utf-8")
    paths = {c["path"] for c in decoded_commands(html) if c["type"] == "set_object"}
    assert any(p.endswith("/visuals/default_leg1_tibia") for p in paths)


# --- optional dependency and import direction -------------------------------------------


def test_import_without_meshcat_and_clear_error(tmp_path: Path) -> None:
    code = (
        "import sys; sys.modules['meshcat'] = None\n"
        "from rabbit_pin import viewer\n"
        "from rabbit_pin.model import load_biped\n"
        "from rabbit_pin.viewer.demo import scripted_walk\n"
        "from rabbit_pin.exceptions import ViewerError\n"
        "b = load_biped()\n"
        "try:\n"
        f"    viewer.export_html(b, scripted_walk(b, n_steps=1), {str(tmp_path / 'x.html')!r})\n"
        "except ViewerError as e:\n"
        "    print('ERR', e)\n"
    )
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=60, cwd=tmp_path
    )
    assert proc.returncode == 0, proc.stderr
    assert "ERR" in proc.stdout and "pip install 'rabbit-pin[viewer]'" in proc.stdout


def test_library_does_not_import_viewer(tmp_path: Path) -> None:
    """Imports flow one way: the model/control modules import neither the simulator, the
    viewer, the application nor meshcat; the simulator imports neither the viewer nor the
    application."""
    code = (
        "import sys, importlib, json, pkgutil\n"
        "import rabbit_pin\n"
        "def above(*names):\n"
        "    return sorted(k for k in sys.modules if k == 'meshcat'\n"
        "                  or any(k.startswith('rabbit_pin.' + n) for n in names))\n"
        "core = [m.name for m in pkgutil.iter_modules(rabbit_pin.__path__)\n"
        "        if m.name not in ('sim', 'viewer', 'app', 'urdf')]\n"
        "for name in core:\n"
        "    importlib.import_module('rabbit_pin.' + name)\n"
        "after_core = above('sim', 'viewer', 'app')\n"
        "import rabbit_pin.sim\n"
        "print(json.dumps([len(core), after_core, above('viewer', 'app')]))\n"
    )
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=60, cwd=tmp_path
    )
    assert proc.returncode == 0, proc.stderr
    n_core, after_core, after_sim = json.loads(proc.stdout)
    assert n_core > 10  # the core modules were really imported
    assert after_core == [] and after_sim == []


# --- live server -----------------------------------------------------------------------


def _children() -> set[int]:
    return {p.pid for p in psutil.Process().children(recursive=True)}


@pytest.fixture
def outside_the_checkout(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Run the test from a scratch folder. The server child starts in this process's working
    directory, which ``python -m`` puts first on its path: from the checkout's root, its
    ``rabbit_pin/`` (without ``viewer/``, mapped there only by the install) shadows a
    non-editable install, the server cannot start and the test would skip (as it did in CI)."""
    monkeypatch.chdir(tmp_path)


def _start(port: int | None = None) -> viewer.MeshcatServer:
    server = viewer.MeshcatServer(port=port)
    try:
        server.start()
    except ViewerError as exc:
        if "in use" in str(exc) or "not available" in str(exc):
            raise
        pytest.skip(f"meshcat server cannot start here: {exc}")
    return server


@pytest.mark.timeout(60)
@pytest.mark.usefixtures("outside_the_checkout")
def test_server_binds_loopback_and_stops() -> None:
    before = _children()
    server = _start()
    try:
        assert server.running
        assert server.web_url.startswith("http://127.0.0.1:")
        assert server.zmq_url.startswith("tcp://127.0.0.1:")
        proc = psutil.Process(server.pid)
        listening = [c for c in proc.net_connections(kind="inet") if c.status == "LISTEN"]
        assert listening, "the server listens on no socket"
        assert {c.laddr.ip for c in listening} == {"127.0.0.1"}, listening
        with urllib.request.urlopen(server.web_url, timeout=10) as page:  # local only
            assert page.status == 200
        vis = server.visualizer()
        vis["probe"].set_transform(np.eye(4))  # a request round trip
        pid = server.pid
    finally:
        server.stop()
    assert not server.running
    assert not psutil.pid_exists(pid) or psutil.Process(pid).status() == psutil.STATUS_ZOMBIE
    assert _children() - before == set()


@pytest.mark.timeout(60)
@pytest.mark.usefixtures("outside_the_checkout")
def test_port_in_use() -> None:
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        before = _children()
        with pytest.raises(ViewerError, match=f"port {port}") as err:
            _start(port)
        assert "\n" not in str(err.value)
        assert _children() - before == set()


@pytest.mark.timeout(60)
@pytest.mark.usefixtures("outside_the_checkout")
def test_default_port_taken_moves_to_next() -> None:
    with socket.socket() as busy:
        # As tornado does: a port in TIME_WAIT after an earlier test is still bindable.
        busy.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            busy.bind(("127.0.0.1", 7000))
        except OSError:
            pytest.skip("port 7000 is already in use by another program")
        busy.listen()
        server = _start()
        try:
            assert not server.web_url.startswith("http://127.0.0.1:7000/")
        finally:
            server.stop()


@pytest.mark.timeout(60)
@pytest.mark.usefixtures("outside_the_checkout")
@pytest.mark.usefixtures("sigint_handler")  # interrupt_main() is a no-op if SIGINT is ignored
def test_animate_until_interrupt_leaves_no_process(biped: Biped, walk: Walk) -> None:
    import _thread

    before = _children()
    lines: list[str] = []
    served: list[int] = []
    during: list[set[int]] = []

    def interrupt() -> None:
        deadline = time.monotonic() + 30.0
        while not lines and time.monotonic() < deadline:
            time.sleep(0.05)
        if lines:
            url = lines[0].split()[2]
            during.append(_children() - before)
            with urllib.request.urlopen(url, timeout=10) as page:
                served.append(page.status)
            time.sleep(1.0)  # let it play a little
        _thread.interrupt_main()

    timer = threading.Thread(target=interrupt, daemon=True)
    timer.start()
    start = time.monotonic()
    try:
        viewer.animate(biped, walk, rate=2.0, loop=True, print_fn=lines.append)
    except ViewerError as exc:
        pytest.skip(f"meshcat server cannot start here: {exc}")
    timer.join(timeout=5)
    assert time.monotonic() - start < 45
    assert lines and lines[0].startswith("Meshcat viewer: http://127.0.0.1:")
    assert served == [200]
    assert during and len(during[0]) >= 1, "the server was not a child process"
    assert _children() - before == set(), "animate() left a process behind"


def _gone(pid: int) -> bool:
    try:
        return psutil.Process(pid).status() == psutil.STATUS_ZOMBIE
    except psutil.NoSuchProcess:
        return True


@pytest.mark.timeout(90)
@pytest.mark.parametrize("signal_name", ["SIGINT", "SIGKILL"])
def test_server_never_outlives_its_parent(signal_name: str) -> None:
    """Ctrl-C stops the server in order; a killed parent is noticed by the server."""
    import signal

    code = (
        # SIGINT as a terminal gives it, even if this process was started with it ignored
        "import signal; signal.signal(signal.SIGINT, signal.default_int_handler)\n"
        "from rabbit_pin.model import load_biped\n"
        "from rabbit_pin.viewer.demo import scripted_walk\n"
        "from rabbit_pin import viewer\n"
        "b = load_biped()\n"
        "viewer.animate(b, scripted_walk(b, n_steps=2), print_fn=lambda s: print(s, flush=True))\n"
        "print('returned', flush=True)\n"
    )
    proc = subprocess.Popen(
        [sys.executable, "-u", "-c", code],
        cwd=Path(__file__).parent,  # not the checkout root: its rabbit_pin/ shadows the install
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert proc.stdout is not None
        line = proc.stdout.readline()
        if not line.startswith("Meshcat viewer:"):
            err = proc.stderr.read() if proc.stderr is not None else ""
            pytest.skip(f"meshcat server cannot start here: {line or err}")
        (server,) = psutil.Process(proc.pid).children()
        time.sleep(0.5)
        proc.send_signal(getattr(signal, signal_name))
        out, _ = proc.communicate(timeout=20)
        deadline = time.monotonic() + 10.0
        while not _gone(server.pid) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert _gone(server.pid), f"the server outlived its parent after {signal_name}"
        if signal_name == "SIGINT":
            assert proc.returncode == 0
            assert "returned" in out
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


@pytest.fixture(scope="module")
def simulated_walk(biped: Biped):
    """Two steps of the real walk, through the simulator."""
    from rabbit_pin.app.walk import walk
    from rabbit_pin.gait import GaitParameters

    return walk(biped, GaitParameters(), steps=2).result


def test_feet_of_frames_equal_the_simulators_feet(biped: Biped, simulated_walk) -> None:
    """Frames of a simulated walk put the feet where the simulator recorded them: the
    stance foot on its touchdown point on the ground, the swing foot at the recorded
    swing-foot height (1e-9 m)."""
    r = simulated_walk
    frames = viewer.animation_frames(r, rate=0.15, fps=FPS)  # one frame per 5 ms
    # ground point of the stance foot for each sample: the start, then each touchdown
    starts = np.concatenate([[r.time[0]], r.touchdowns[:, 0]])
    points = np.concatenate([[feet_in_world(biped, r.q[0])[r.stance_leg[0]][0]],
                             r.touchdowns[:, 2]])
    checked = 0
    for t, q, stance in zip(frames.times, frames.q, frames.stance_leg, strict=True):
        hits = np.flatnonzero(np.abs(r.time - t) < 1e-9)
        if hits.size == 0:
            continue
        j = hits[-1]
        assert stance == r.stance_leg[j]
        feet = feet_in_world(biped, q)
        step = int(np.searchsorted(starts, t, side="right")) - 1
        np.testing.assert_allclose(feet[stance][[0, 2]], [points[step], 0.0], atol=1e-9,
                                   err_msg=f"stance foot at t = {t} s")
        assert abs(feet[1 - stance][2] - r.swing_height[j]) <= 1e-9, t
        checked += 1
    assert checked >= 0.9 * len(frames), (checked, len(frames))


# --- refusals of the Python API: types, ranges, paths, absurd records -------------------


def _no_server(monkeypatch: pytest.MonkeyPatch) -> list[int | None]:
    """Replace the player's server by one that records its creation and never starts."""
    from rabbit_pin.viewer import player

    created: list[int | None] = []

    class Server:
        def __init__(self, port: int | None = None) -> None:
            created.append(port)

    monkeypatch.setattr(player, "MeshcatServer", Server)
    return created


@pytest.mark.parametrize("port", [True, np.bool_(False), 7.5, 7000.0, "7000", [7000]],
                         ids=["True", "np-False", "7.5", "7000.0", "str", "list"])
def test_a_port_that_is_not_an_int_is_a_type_error(
    biped: Biped, walk: Walk, port: object, monkeypatch: pytest.MonkeyPatch
) -> None:
    from rabbit_pin.exceptions import ParameterTypeError

    with pytest.raises(ParameterTypeError) as err:
        viewer.MeshcatServer(port=port)  # type: ignore[arg-type]
    assert err.value.name == "port" and isinstance(err.value, TypeError)
    assert "must be an integer" in str(err.value)
    created = _no_server(monkeypatch)
    with pytest.raises(ParameterTypeError, match=r"^port="):
        viewer.animate(biped, walk, port=port)  # type: ignore[arg-type]
    assert created == [], "the port is checked before any server is made"


@pytest.mark.parametrize("port", [0, -1, 65536, 10**30])
def test_a_port_out_of_range_is_a_value_error(port: int) -> None:
    from rabbit_pin.exceptions import ParameterTypeError

    with pytest.raises(ParameterError, match="must be a TCP port from 1 to 65535") as err:
        viewer.MeshcatServer(port=port)
    assert not isinstance(err.value, ParameterTypeError) and err.value.name == "port"


def test_numpy_integer_ports_are_ports() -> None:
    for port in (1, 65535, np.int64(7001), np.uint16(7002)):
        got = viewer.MeshcatServer(port=port).requested_port  # type: ignore[arg-type]
        assert got == int(port) and type(got) is int
    assert viewer.MeshcatServer(port=None).requested_port is None


@pytest.mark.parametrize("name", ["loop", "follow", "open_browser"])
@pytest.mark.parametrize("value", ["no", "yes", None, 1, 0.0],
                         ids=["no", "yes", "None", "1", "0.0"])
def test_animate_options_must_be_bools(
    biped: Biped, walk: Walk, name: str, value: object, monkeypatch: pytest.MonkeyPatch
) -> None:
    from rabbit_pin.exceptions import ParameterTypeError

    created = _no_server(monkeypatch)
    with pytest.raises(ParameterTypeError, match="must be True or False") as err:
        viewer.animate(biped, walk, **{name: value})  # type: ignore[arg-type]
    assert err.value.name == name and created == []


@pytest.mark.parametrize("name", ["loop", "follow"])
@pytest.mark.parametrize("value", ["no", "yes", None, 1], ids=["no", "yes", "None", "1"])
def test_export_options_must_be_bools(
    biped: Biped, walk: Walk, name: str, value: object, tmp_path: Path
) -> None:
    from rabbit_pin.exceptions import ParameterTypeError

    out = tmp_path / "w.html"
    with pytest.raises(ParameterTypeError, match=f"^{name}=.*must be True or False") as err:
        viewer.export_html(biped, walk, out, **{name: value})  # type: ignore[arg-type]
    assert err.value.name == name and isinstance(err.value, TypeError)
    assert not out.exists()


def test_numpy_bools_are_bools(biped: Biped, walk: Walk) -> None:
    once = walk_html(biped, walk, loop=np.bool_(False), follow=np.bool_(False))
    (cmd,) = [c for c in decoded_commands(once) if c["type"] == "set_animation"]
    assert cmd["options"]["repetitions"] == 1


def test_follow_false_keeps_the_world_still(biped: Biped, walk: Walk) -> None:
    """``follow`` is obeyed as a bool: with False the world node never moves."""
    from rabbit_pin.viewer.scene import WalkScene

    trajectory = viewer.check_trajectory(walk, biped.nq)
    still, follows = WalkScene(biped, trajectory, follow=False), WalkScene(biped, trajectory)
    assert still.world_transform(walk.q[0])[0, 3] == still.world_transform(walk.q[-1])[0, 3]
    assert follows.world_transform(walk.q[0])[0, 3] != follows.world_transform(walk.q[-1])[0, 3]
    with pytest.raises(TypeError, match="follow"):
        WalkScene(biped, trajectory, follow="no")  # type: ignore[arg-type]


class _NowOnly:
    def now(self) -> float:
        return 0.0


@pytest.mark.parametrize(
    ("kwargs", "name", "says"),
    [
        ({"clock": object()}, "clock", "without now() and sleep()"),
        ({"clock": _NowOnly()}, "clock", "without sleep()"),
        ({"clock": 3.0}, "clock", "must have the methods now()"),
        ({"print_fn": None}, "print_fn", "must be a function taking one str"),
        ({"print_fn": "stdout"}, "print_fn", "got str"),
    ],
    ids=["object", "now-only", "float", "print-None", "print-str"],
)
def test_clock_and_print_fn_are_checked_before_the_server(
    biped: Biped, walk: Walk, kwargs: dict, name: str, says: str,
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    from rabbit_pin.exceptions import ParameterTypeError

    created = _no_server(monkeypatch)
    with pytest.raises(ParameterTypeError) as err:
        viewer.animate(biped, walk, **kwargs)
    assert err.value.name == name and says in str(err.value), str(err.value)
    assert "\n" not in str(err.value)
    assert created == [], "no server is made for a bad argument"


def test_a_clock_that_fails_during_playback_still_stops_the_server(
    biped: Biped, walk: Walk, monkeypatch: pytest.MonkeyPatch
) -> None:
    from rabbit_pin.viewer import player
    from rabbit_pin.viewer.html import RecordingWindow

    events: list[str] = []

    class Server:
        web_url = "http://127.0.0.1:7000/static/"

        def __init__(self, port: int | None = None) -> None:
            events.append("made")

        def start(self) -> Server:
            events.append("started")
            return self

        def visualizer(self):
            return meshcat.Visualizer(window=RecordingWindow())

        def stop(self) -> None:
            events.append("stopped")

    class BrokenClock:
        def now(self) -> float:
            raise RuntimeError("the clock broke")

        def sleep(self, seconds: float) -> None:
            pass

    monkeypatch.setattr(player, "MeshcatServer", Server)
    with pytest.raises(RuntimeError, match="the clock broke"):
        viewer.animate(biped, walk, clock=BrokenClock(), print_fn=lambda _: None)
    assert events == ["made", "started", "stopped"]


def test_frame_count_refuses_a_negative_duration() -> None:
    for duration in (-1.0, -1e-12):
        with pytest.raises(ParameterError, match=r"^duration=.*must be ≥ 0") as err:
            frame_count(duration)
        assert err.value.name == "duration"
    assert frame_count(-0.0) == 1


def _far(walk: Walk, sample: int, value: float, column: int = 0) -> Walk:
    q = walk.q.copy()
    q[sample, column] = value
    return Walk(walk.time, q, walk.stance_leg, walk.touchdowns)


@pytest.mark.parametrize(("column", "value"), [(0, 1e300), (0, -2e6), (1, 1e7)],
                         ids=["x-1e300", "x-minus-2e6", "z-1e7"])
def test_positions_beyond_the_bound_are_refused(
    biped: Biped, walk: Walk, tmp_path: Path, column: int, value: float
) -> None:
    import warnings

    bad = _far(walk, 100, value, column)
    out = tmp_path / "far.html"
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no "overflow encountered in cast" on the way
        with pytest.raises(ViewerError) as err:
            viewer.export_html(biped, bad, out)
    message = str(err.value)
    assert "\n" not in message and not out.exists()
    assert "at sample 100 (t = 0.5 s)" in message, message  # 101 samples a step
    assert "1e+06 m" in message and "re-run the walk" in message


def test_positions_within_the_bound_are_drawn(biped: Biped, walk: Walk) -> None:
    from rabbit_pin.viewer.scene import MAX_POSITION

    assert MAX_POSITION == 1e6
    # the whole walk moved 0.9e6 m ahead: the hip stays within the bound
    q = walk.q.copy()
    q[:, 0] += 0.9e6
    td = walk.touchdowns.copy()
    td[:, 2] += 0.9e6
    html = walk_html(biped, Walk(walk.time, q, walk.stance_leg, td))
    assert "set_animation" in {c["type"] for c in decoded_commands(html)}


def test_a_touchdown_beyond_the_bound_is_refused(biped: Biped, walk: Walk) -> None:
    td = walk.touchdowns.copy()
    td[2, 3] = -1e300
    with pytest.raises(ViewerError, match=r"touchdown 2 \(t = 1.5 s\) is at .*-1e\+300"):
        walk_html(biped, Walk(walk.time, walk.q, walk.stance_leg, td))


def test_the_cli_refuses_a_record_beyond_the_bound(simulated_walk, tmp_path: Path) -> None:
    """``rabbit-pin view`` of a saved walk with ``q[100, 0] = 1e300``: status 2, one line,
    no RuntimeWarning, no HTML."""
    from bounded import record_entries, run_cli, write_record

    from rabbit_pin.sim import load_result

    record = tmp_path / "walk.npz"
    simulated_walk.save(record)
    entries = record_entries(record)
    entries["q"] = entries["q"].copy()
    entries["q"][100, 0] = 1e300
    huge = write_record(tmp_path / "e_x_huge.npz", entries)
    t100 = float(load_result(huge).time[100])  # a finite record that loads
    html = tmp_path / "xh.html"
    done = run_cli("view", str(huge), "--html", str(html), cwd=tmp_path, timeout=60)
    assert done.returncode == 2, (done.stdout, done.stderr)
    assert "Warning" not in done.stderr, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "at sample 100" in lines[0] and f"t = {t100:.9g} s" in lines[0]
    assert not html.exists()


def test_demo_is_reachable_from_the_package() -> None:
    """docs/viewer.md: ``from rabbit_pin import viewer`` then ``viewer.demo.scripted_walk``."""
    code = (
        "import sys\n"
        "from rabbit_pin import viewer\n"
        "from rabbit_pin.model import load_biped\n"
        "w = viewer.demo.scripted_walk(load_biped(), n_steps=1)\n"
        "print(isinstance(w, viewer.WalkTrajectory), 'meshcat' in sys.modules)\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=60, cwd=Path(__file__).parent)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == ["True", "False"]  # and importing it imports no meshcat


def test_the_port_in_use_message_says_what_to_do() -> None:
    """The server child's message (``_server_main``), without starting meshcat."""
    from rabbit_pin.viewer import _server_main

    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        proc = subprocess.run(
            [sys.executable, "-m", "rabbit_pin.viewer._server_main", "--port", str(port)],
            capture_output=True, text=True, timeout=60, cwd=Path(__file__).parent,
        )
    assert proc.returncode == _server_main.EXIT_PORT_IN_USE, proc.stderr
    (line,) = proc.stdout.splitlines()
    assert line.startswith(f"error=web port {port} on 127.0.0.1 is not available")
    assert "give another port" in line and "or stop the program that listens on it" in line


# --- screenshot arguments (no browser: they are refused before Chromium runs) ----------

NO_CHROMIUM = "/nonexistent/chromium"  # reached only if the arguments pass


@pytest.fixture
def page(tmp_path: Path) -> Path:
    html = tmp_path / "page.html"
    html.write_text("<!DOCTYPE html><html><body>x</body></html>", encoding="utf-8")
    return html


@pytest.mark.parametrize(
    ("kwargs", "name", "kind"),
    [
        ({"width": 0}, "width", ParameterError),
        ({"width": -5}, "width", ParameterError),
        ({"height": 0}, "height", ParameterError),
        ({"width": 100_000, "height": 100_000}, "width", ParameterError),
        ({"height": 4097}, "height", ParameterError),
        ({"width": 800.0}, "width", TypeError),
        ({"height": True}, "height", TypeError),
        ({"width": "800"}, "width", TypeError),
        ({"virtual_time_ms": -1}, "virtual_time_ms", ParameterError),
        ({"virtual_time_ms": 1.5}, "virtual_time_ms", TypeError),
        ({"timeout": 0}, "timeout", ParameterError),
        ({"timeout": -1.0}, "timeout", ParameterError),
        ({"timeout": float("nan")}, "timeout", ParameterError),
        ({"timeout": "60"}, "timeout", TypeError),
        ({"chromium": 7}, "chromium", TypeError),
    ],
    ids=["width-0", "width-neg", "height-0", "huge", "height-4097", "width-float",
         "height-bool", "width-str", "vt-neg", "vt-float", "timeout-0", "timeout-neg",
         "timeout-nan", "timeout-str", "chromium-int"],
)
def test_screenshot_arguments_are_checked(
    page: Path, tmp_path: Path, kwargs: dict, name: str, kind: type
) -> None:
    from rabbit_pin.exceptions import ParameterTypeError

    args = {"chromium": NO_CHROMIUM, **kwargs}
    with pytest.raises(ParameterError) as err:
        viewer.screenshot_html(page, tmp_path / "shot.png", **args)
    assert err.value.name == name, str(err.value)
    assert isinstance(err.value, kind)
    if kind is ParameterError:
        assert not isinstance(err.value, ParameterTypeError)
    assert not (tmp_path / "shot.png").exists()


def test_screenshot_sizes_within_the_bounds_reach_chromium(page: Path, tmp_path: Path) -> None:
    from rabbit_pin.viewer.browser import MAX_WINDOW_SIZE

    assert MAX_WINDOW_SIZE == 4096
    for width, height, vt in ((1, 1, 0), (MAX_WINDOW_SIZE, MAX_WINDOW_SIZE, 0),
                              (np.int64(800), 450, np.int32(10))):
        with pytest.raises(ViewerError, match="cannot run Chromium"):
            viewer.screenshot_html(page, tmp_path / "s.png", width=width, height=height,
                                   virtual_time_ms=vt, chromium=NO_CHROMIUM)


def test_screenshot_never_overwrites_its_page(page: Path, tmp_path: Path,
                                              monkeypatch: pytest.MonkeyPatch) -> None:
    before = page.read_bytes()
    monkeypatch.chdir(tmp_path)
    link = tmp_path / "link.html"
    link.symlink_to(page)
    for png in (page, "page.html", "./sub/../page.html", link):
        if "sub" in str(png):
            (tmp_path / "sub").mkdir(exist_ok=True)
        with pytest.raises(ParameterError, match=r"^png_path=.*would overwrite it") as err:
            viewer.screenshot_html(page, png, chromium=NO_CHROMIUM)
        assert err.value.name == "png_path"
        with pytest.raises(ParameterError, match="would overwrite it"):
            viewer.screenshot_html(png, page, chromium=NO_CHROMIUM)
    assert page.read_bytes() == before


def test_screenshot_refuses_a_missing_folder_as_export_does(
    biped: Biped, walk: Walk, page: Path, tmp_path: Path
) -> None:
    missing = tmp_path / "no" / "such"
    with pytest.raises(ViewerError) as exported:
        viewer.export_html(biped, walk, missing / "w.html")
    with pytest.raises(ViewerError, match="no folder .*create it first") as shot:
        viewer.screenshot_html(page, missing / "s.png", chromium=NO_CHROMIUM)
    for err in (exported, shot):
        assert "\n" not in str(err.value) and str(missing) in str(err.value)
    assert not (tmp_path / "no").exists(), "no folder is created"
    with pytest.raises(ViewerError, match="it is a folder"):
        viewer.screenshot_html(page, tmp_path, chromium=NO_CHROMIUM)


def test_screenshot_timeout_is_printed_as_given(page: Path, tmp_path: Path) -> None:
    slow = tmp_path / "slow-chromium"
    slow.write_text("#!/bin/sh\nsleep 5\n", encoding="utf-8")
    slow.chmod(0o755)
    with pytest.raises(ViewerError, match=r"did not finish within 0\.01 s") as err:
        viewer.screenshot_html(page, tmp_path / "s.png", timeout=0.01, chromium=str(slow))
    assert "within 0 s" not in str(err.value)
