"""hdplan view: the replay, the model it serves, where it listens, and what a browser shows.

The servers here are MuJoCo Studio's real web viewer, started by the real
``hdplan view`` in a subprocess; the browser test drives a real headless
Chromium. Where it listens is read from the kernel (/proc/net/tcp, tcp6).
"""

from __future__ import annotations

import contextlib
import ipaddress
import os
import re
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import mujoco
import numpy as np
import pytest
from matplotlib.colors import rgb_to_hsv

import hdplan
from conftest import MODELS
from hdplan.errors import InvalidOption
from hdplan.outputs import result_document, write_json
from hdplan.render.replay import scene_trajectory
from hdplan.targets import load_target
from hdplan.view import Playback, check_address, playback_from_result, url_for, viewer_model

SCENE = MODELS / "hd_arm" / "scene.xml"
RES = 4  # 16^3: plans in milliseconds, still a real path around the shelf


@pytest.fixture(scope="module")
def planned(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, object, object]:
    """(result JSON, target, result): HD-I on the shipped scene, held elbow, 16^3 grid."""
    folder = tmp_path_factory.mktemp("view")
    target = load_target(SCENE, resolution=RES)
    result = hdplan.plan(target.world, target.start, target.goal, planner="hdi")
    assert result.success
    path = folder / "hdi.json"
    write_json(path, result_document(target, result, relative_to=folder))
    return path, target, result


# -- the replay ------------------------------------------------------------------------


def test_playback_matches_the_video_trajectory(planned: tuple) -> None:
    """The viewer replays the same timed waypoints as the videos, held joints at the hold pose."""
    _, target, result = planned
    pb = playback_from_result(target, result, joint_speed_deg=45.0)
    traj = scene_trajectory(
        target.scene, result.path, resolution=RES, joint_speed=np.radians(45.0), fps=30.0,
        q_start_rad=target.q_start_rad, q_goal_rad=target.q_goal_rad,
    )  # fmt: skip
    np.testing.assert_allclose(pb.times, traj.waypoint_times)
    # Between waypoints the pose is the trajectory's own linear interpolation.
    for t, q in zip(traj.times[::7], traj.q_rad[::7], strict=True):
        np.testing.assert_allclose(pb.qpos_at(t), target.scene.qpos(q), atol=1e-12)
    np.testing.assert_allclose(pb.qpos[0], target.scene.qpos(target.q_start_rad))
    np.testing.assert_allclose(pb.qpos[-1], target.scene.qpos(target.q_goal_rad))
    # Half the speed, twice the time.
    slow = playback_from_result(target, result, joint_speed_deg=22.5)
    assert slow.duration == pytest.approx(2 * pb.duration)


def test_playback_of_the_learned_path_replays_the_refined_cells(planned: tuple) -> None:
    """--show refined replays refined_path (planned with refine=True); without it, a clear error."""
    _, target, result = planned
    with pytest.raises(InvalidOption, match="plan with --refine"):
        playback_from_result(target, result, show="refined")
    refined = hdplan.plan(target.world, target.start, target.goal, planner="hdi", refine=True)
    pb = playback_from_result(target, refined, show="refined")
    traj = scene_trajectory(
        target.scene, refined.refined_path, resolution=RES, joint_speed=np.radians(90.0),
        fps=30.0, q_start_rad=target.q_start_rad, q_goal_rad=target.q_goal_rad,
    )  # fmt: skip
    np.testing.assert_allclose(pb.times, traj.waypoint_times)
    assert refined.P_refined is not None and refined.P_refined <= refined.P


def test_playback_loops_and_steps_waypoint_by_waypoint() -> None:
    """wrap() loops after the dwell at the goal; next_waypoint() steps to the next cell, then 0."""
    pb = Playback(times=np.array([0.0, 1.0, 3.0]), qpos=np.array([[0.0], [1.0], [5.0]]), dwell=0.5)
    assert pb.period == 3.5
    assert pb.wrap(3.4) == 3.4 and pb.wrap(3.6) == pytest.approx(0.1)
    np.testing.assert_allclose(pb.qpos_at(2.0), [3.0])
    np.testing.assert_allclose(pb.qpos_at(3.3), [5.0])  # the dwell holds the goal
    assert [pb.next_waypoint(t) for t in (0.0, 0.5, 1.0, 2.9, 3.0, 3.2)] == [1, 1, 3, 3, 0, 0]
    with pytest.raises(ValueError, match="start at 0"):
        Playback(times=np.array([0.5, 1.0]), qpos=np.zeros((2, 1)))


def test_viewer_model_has_start_and_goal_keyframes_at_their_times(planned: tuple) -> None:
    """The served model's keyframes are the replay's start (0 s) and goal (its end), then
    one ``collides_k`` where each segment that collides between cells begins."""
    from hdplan.view import colliding_marks

    _, target, result = planned
    pb = playback_from_result(target, result)
    model = viewer_model(target, pb)
    names = [model.key(k).name for k in range(model.nkey)]
    marks = colliding_marks(target, pb)
    assert names == ["start", "goal"] + [f"collides_{k + 1}" for k in range(len(marks))]
    np.testing.assert_allclose(model.key_qpos[0], pb.qpos[0])
    np.testing.assert_allclose(model.key_qpos[1], pb.qpos[-1])
    np.testing.assert_allclose(model.key_time, [0.0, pb.duration] + [t for t, _ in marks])
    np.testing.assert_allclose(model.qpos0, pb.qpos[0])  # a plain reset shows the start too


def test_held_joint_stays_at_the_hold_pose() -> None:
    """Planning two joints: the third stays at the hold keyframe in every replayed pose."""
    joints = ["shoulder_pitch", "elbow_pitch"]
    target = load_target(SCENE, resolution=RES, joints=joints, hold="start")
    result = hdplan.plan(target.world, target.start, target.goal, planner="astar")
    assert result.success
    pb = playback_from_result(target, result)
    assert np.ptp(pb.qpos, axis=0).max() > 0.1  # the planned joints move
    base = mujoco.mj_name2id(target.scene.model, mujoco.mjtObj.mjOBJ_JOINT, "base_yaw")
    adr = target.scene.model.jnt_qposadr[base]
    hold = target.scene.model.key_qpos[target.scene.model.key("start").id][adr]
    for t in np.linspace(0.0, pb.duration, 23):
        assert pb.qpos_at(t)[adr] == hold


def test_replay_control_obeys_pause_speed_and_step(planned: tuple) -> None:
    """Studio's StepEvent plugin: time runs at the GUI's speed, stops when paused, steps by cell."""
    from mujoco.studio import messages, sim

    from hdplan.studio import ReplayControl

    _, target, result = planned
    pb = playback_from_result(target, result)
    model = viewer_model(target, pb)
    data = mujoco.MjData(model)
    now = [100.0]
    rc = ReplayControl(pb, clock=lambda: now[0], sleep=lambda s: None)

    def tick(dt: float) -> None:
        now[0] += dt
        rc._on_step(messages.StepEvent(model=model, data=data))

    tick(0.0)
    tick(0.25)
    assert data.time == pytest.approx(0.25)
    np.testing.assert_allclose(data.qpos, pb.qpos_at(0.25))
    rc._on_step_control(messages.StepControlSnapshot(speed=50.0))
    tick(0.5)
    assert data.time == pytest.approx(0.5)
    rc._on_step_control(messages.StepControlSnapshot(pause_state=sim.PauseState.NORMAL_PAUSED))
    tick(2.0)
    assert data.time == pytest.approx(0.5)
    rc._on_single_step(messages.SingleStepEvent())
    tick(0.1)
    assert data.time == pytest.approx(pb.next_waypoint(0.5))
    np.testing.assert_allclose(data.qpos, pb.qpos[np.searchsorted(pb.times, data.time)])
    # A keyframe reset (done by Studio's handle) moves the replay to the goal; playing on loops.
    mujoco.mj_resetDataKeyframe(model, data, 1)
    rc._on_step_control(messages.StepControlSnapshot())
    tick(pb.dwell + 0.2)
    assert data.time == pytest.approx(0.2)
    np.testing.assert_allclose(data.qpos, pb.qpos_at(0.2))


def test_bad_addresses_are_refused() -> None:
    for host, port, match in (
        ("example.org", 0, "--host must be an IP"),
        ("127.0.0.1", 70000, "--port"),
    ):
        with pytest.raises(InvalidOption, match=match):
            check_address(host, port)
    assert check_address("[::1]", 8080) == "::1"
    assert url_for("::1", 8080) == "http://[::1]:8080/"
    assert url_for("0.0.0.0", 8080) == "http://127.0.0.1:8080/"


# -- the server, as a user starts it -----------------------------------------------------


def _listening(port: int) -> list[ipaddress.IPv4Address | ipaddress.IPv6Address]:
    """Addresses with a TCP socket listening on ``port``, from /proc/net/tcp and tcp6."""
    found: list[ipaddress.IPv4Address | ipaddress.IPv6Address] = []
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        with contextlib.suppress(FileNotFoundError):
            for line in Path(table).read_text().splitlines()[1:]:
                local, state = line.split()[1], line.split()[3]
                hex_addr, hex_port = local.split(":")
                if state != "0A" or int(hex_port, 16) != port:  # 0A: LISTEN
                    continue
                raw = bytes.fromhex(hex_addr)  # 32-bit words in host (little-endian) order
                words = b"".join(raw[i : i + 4][::-1] for i in range(0, len(raw), 4))
                found.append(ipaddress.ip_address(words))
    return found


def _is_loopback(addr: ipaddress.IPv4Address | ipaddress.IPv6Address) -> bool:
    mapped = getattr(addr, "ipv4_mapped", None)
    return bool((mapped or addr).is_loopback)


@contextlib.contextmanager
def hdplan_view(*args: str, timeout: float = 60.0) -> Iterator[tuple[subprocess.Popen[str], str]]:
    """Run ``hdplan view ARGS`` until it prints its URL; yield (process, URL); Ctrl-C it after."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "hdplan", "view", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
    )
    try:
        assert proc.stdout is not None
        deadline = time.monotonic() + timeout
        url = None
        while url is None and time.monotonic() < deadline:
            line = proc.stdout.readline()
            if not line and proc.poll() is not None:
                break
            m = re.search(r"^hdplan view: .* at (http://\S+/)", line)
            url = m.group(1) if m else None
        if url is None:
            proc.kill()
            _, err = proc.communicate()
            pytest.fail(f"hdplan view printed no URL (exit {proc.returncode}): {err[-2000:]}")
        yield proc, url
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def _port(url: str) -> int:
    return int(url.rsplit(":", 1)[1].strip("/"))


def test_view_listens_on_loopback_only_and_stops_on_ctrl_c(planned: tuple) -> None:
    """Default: the kernel shows the port listening on 127.0.0.1 only; SIGINT ends it, exit 0."""
    path, _, _ = planned
    with hdplan_view(str(path)) as (proc, url):
        port = _port(url)
        assert url == f"http://127.0.0.1:{port}/"
        addrs = _listening(port)
        assert addrs, f"nothing listens on port {port}"
        exposed = [str(a) for a in addrs if not _is_loopback(a)]
        assert not exposed, f"port {port} is reachable on non-loopback addresses {exposed}"
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=20)
    assert proc.returncode == 0, err
    assert "hdplan view: stopped" in out
    assert "Traceback" not in err
    assert not _listening(port)


def test_view_on_every_interface_only_when_asked_and_warns(planned: tuple) -> None:
    """--host 0.0.0.0 listens on the wildcard address and says who can control the viewer."""
    path, _, _ = planned
    with hdplan_view(str(path), "--host", "0.0.0.0", "--show", "motion") as (proc, url):
        port = _port(url)
        assert [str(a) for a in _listening(port)] == ["0.0.0.0"]
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=20)
    warning = [line for line in err.splitlines()
               if line.startswith("hdplan view: warning: listening")]  # fmt: skip
    assert len(warning) == 1, err
    assert "anyone who can reach port" in warning[0] and "controls the viewer" in warning[0]


def test_view_without_mujoco_studio_names_the_package(planned: tuple) -> None:
    """With mujoco.studio unimportable, hdplan view exits 2 naming the package to install."""
    path, _, _ = planned
    code = (
        "import sys; sys.modules['mujoco.studio'] = None\n"
        "from hdplan.cli import main\n"
        f"sys.exit(main(['view', {str(path)!r}]))\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2, r.stderr
    assert "'mujoco-studio'" in r.stderr and "pip install" in r.stderr
    assert "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["plan", "scene", "-l", "3", "--port", "9000"], "--port apply to the viewer: add --view"),
        (["view", "RESULT", "--host", "localhost"], "--host must be an IP address"),
        (["view", "RESULT", "--joint-speed", "0"], "--joint-speed must be a number > 0"),
        (["view", "missing.json"], "result file not found"),
    ],
)
def test_view_bad_input_exits_2(
    planned: tuple, args: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    """Refused before anything is served: exit 2, one line naming the option."""
    from hdplan.cli import main

    path, _, _ = planned
    assert main([str(path) if a == "RESULT" else a for a in args]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1


# -- in a real browser -------------------------------------------------------------------


def _arm_mask(image: np.ndarray, hue_deg: float) -> np.ndarray:
    """Pixels of the arm's colour: its hue within 12 deg, strongly saturated, not dark."""
    hsv = rgb_to_hsv(image.astype(np.float64) / 255.0)
    dh = np.abs((hsv[..., 0] * 360.0 - hue_deg + 180.0) % 360.0 - 180.0)
    return (dh < 12.0) & (hsv[..., 1] > 0.8) & (hsv[..., 2] > 0.5)


def _arm_hue(model: mujoco.MjModel) -> float:
    """Hue [deg] of the most saturated colour among the arm's (moving) geoms."""
    moving = np.flatnonzero(np.asarray(model.body_weldid)[model.geom_bodyid] != 0)
    rgba = [
        model.mat_rgba[model.geom_matid[g]] if model.geom_matid[g] >= 0 else model.geom_rgba[g]
        for g in moving
    ]
    hsv = rgb_to_hsv(np.array(rgba)[:, :3])
    return float(hsv[np.argmax(hsv[:, 1]), 0] * 360.0)


def test_browser_shows_the_arm_moving(planned: tuple, tmp_path: Path) -> None:
    """Headless Chromium on hdplan view's URL: the scene shows the arm, and it moves.

    Skipped where Chromium is missing, unless HDPLAN_REQUIRE_BROWSER=1 (CI sets it).
    HDPLAN_SCREENSHOTS=DIR keeps the two screenshots there (renders/view/ in the README).
    """
    from browser import chromium_page, find_chromium

    chromium = find_chromium()
    if chromium is None:
        if os.environ.get("HDPLAN_REQUIRE_BROWSER") == "1":
            pytest.fail(
                "HDPLAN_REQUIRE_BROWSER=1 but no chromium on PATH (apt-get install chromium)"
            )
        pytest.skip("no chromium on PATH (apt-get install chromium)")
    path, target, _ = planned
    hue = _arm_hue(target.scene.model)
    with hdplan_view(str(path)) as (_, url), chromium_page(chromium, width=800, height=560) as page:
        page.call("Page.navigate", url=url)
        deadline = time.monotonic() + 90.0
        first = page.screenshot()
        while _arm_mask(first, hue).sum() < 200:  # wait for the scene
            assert time.monotonic() < deadline, "the page never showed the arm"
            time.sleep(0.5)
            first = page.screenshot()
        # Then screenshots a second apart until the arm has moved between two of them
        # twice: the first change may only be the page's first state arriving.
        moves = 0
        while moves < 2 and time.monotonic() < deadline:
            time.sleep(1.0)
            second = page.screenshot()
            moved = _arm_mask(first, hue) ^ _arm_mask(second, hue)
            if moved.sum() > 100:
                moves += 1
            if moves < 2:
                first = second
    keep = os.environ.get("HDPLAN_SCREENSHOTS")
    if keep:
        from PIL import Image

        Path(keep).mkdir(parents=True, exist_ok=True)
        for name, image in (("view_1.png", first), ("view_2.png", second)):
            Image.fromarray(image).save(Path(keep) / name)
    for image in (first, second):
        assert image.std() > 10, "the page is uniform"
        assert _arm_mask(image, hue).sum() >= 200, "the arm's colour is missing"
    assert moves == 2, "the arm did not move between screenshots a second apart"
