"""hdplan view: the replay, the model it serves, where it listens, and what a browser shows.

The servers here are MuJoCo Studio's real web viewer, started by the real
``hdplan view`` in a subprocess; the browser test drives a real headless
Chromium. Where it listens is read from the kernel (/proc/net/tcp, tcp6).
"""

from __future__ import annotations

import contextlib
import ipaddress
import os
import queue
import re
import signal
import subprocess
import sys
import threading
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
from hdplan.render.document import result_document, write_json
from hdplan.render.replay import scene_trajectory
from hdplan.targets import load_target
from hdplan.view.server import (
    Playback,
    check_address,
    parse_port,
    playback_from_result,
    url_for,
    viewer_model,
)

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
    from hdplan.view.server import colliding_marks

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

    from hdplan.view.studio import ReplayControl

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
    with pytest.raises(InvalidOption, match="not an address of this machine"):
        check_address("192.0.2.1", 0)  # TEST-NET-1: never a local address
    for text in ("\u0663", "\uff18\uff10", "8080 ", "-1", "70000", "0x50"):
        with pytest.raises(InvalidOption, match="ASCII digits"):
            parse_port(text)
    assert parse_port("8080") == 8080 and parse_port("0") == 0
    assert url_for("::1", 8080) == "http://[::1]:8080/"
    assert url_for("0.0.0.0", 8080) == "http://127.0.0.1:8080/"
    assert url_for("127.0.0.1", 8080, "abc") == "http://127.0.0.1:8080/?token=abc"


def test_request_guard_hosts() -> None:
    """Which Host headers name the viewer: its address and port (any IP of the machine
    for a wildcard bind), localhost for loopback; never a domain name."""
    from hdplan.view.studio import RequestGuard

    loop, every = RequestGuard("t", "127.0.0.1", 8080), RequestGuard("t", "0.0.0.0", 8080)
    v6 = RequestGuard("t", "::1", 8080)
    assert loop.host_ok("127.0.0.1:8080") and loop.host_ok("localhost:8080")
    assert not loop.host_ok("10.0.0.5:8080") and not loop.host_ok("127.0.0.1:8081")
    assert every.host_ok("10.0.0.5:8080") and every.host_ok("[fe80::1]:8080")
    assert v6.host_ok("[::1]:8080") and not v6.host_ok("127.0.0.1:8080")
    for guard in (loop, every, v6):
        for host in ("evil.example:8080", "127.0.0.1.nip.io:8080", "", "127.0.0.1:x", "@:8080"):
            assert not guard.host_ok(host), host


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
        # A thread reads the lines up to the URL's (the rest is the test's to read), so
        # that a child that prints nothing more and does not exit fails the test at the
        # deadline instead of blocking it.
        found: queue.Queue[str | None] = queue.Queue()
        stdout = proc.stdout

        def read_to_url() -> None:
            for line in iter(stdout.readline, ""):
                m = re.search(r"^hdplan view: .* at (http://\S+/\?token=\S+) ", line)
                if m:
                    found.put(m.group(1))
                    return
            found.put(None)  # the child closed its output

        threading.Thread(target=read_to_url, daemon=True).start()
        try:
            url = found.get(timeout=timeout)
        except queue.Empty:
            url = None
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
    return int(url.split("/")[2].rsplit(":", 1)[1])


def test_view_listens_on_loopback_only_and_stops_on_ctrl_c(planned: tuple) -> None:
    """Default: the kernel shows the port listening on 127.0.0.1 only; SIGINT ends it, exit 0."""
    path, _, _ = planned
    with hdplan_view(str(path)) as (proc, url):
        port = _port(url)
        assert re.fullmatch(rf"http://127\.0\.0\.1:{port}/\?token=[\w-]{{20,}}", url), url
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


# -- who the viewer answers: the foreign-origin catalogue -----------------------------------

# (what, path and query, extra headers, expected status): one viewer answers them all.
# {t}: the run's token; {p}: its port. A WebSocket path is a handshake (101: it opened).
FOREIGN: list[tuple[str, str, dict[str, str], int]] = [
    ("the page without the token", "/", {}, 403),
    ("the page with a wrong token", "/?token=wrong", {}, 403),
    ("the page with the token", "/?token={t}", {}, 200),
    ("the page with the token's cookie", "/", {"Cookie": "hdplan-view-{p}={t}"}, 200),
    ("another port's cookie", "/", {"Cookie": "hdplan-view-1={t}"}, 403),
    ("the model without the token", "/model", {}, 403),
    ("the model with the token", "/model?token={t}", {}, 200),
    ("a foreign Host (DNS rebinding)", "/?token={t}", {"Host": "evil.example:{p}"}, 403),
    ("a name that resolves here", "/?token={t}", {"Host": "127.0.0.1.nip.io:{p}"}, 403),
    ("another port in Host", "/?token={t}", {"Host": "127.0.0.1:1"}, 403),
    ("localhost in Host", "/?token={t}", {"Host": "localhost:{p}"}, 200),
    ("a foreign Origin", "/?token={t}", {"Origin": "http://evil.example"}, 403),
    ("the Origin of another port", "/?token={t}", {"Origin": "http://127.0.0.1:1"}, 403),
    ("Origin null (a sandboxed page)", "/?token={t}", {"Origin": "null"}, 403),
    ("the viewer's own Origin", "/?token={t}", {"Origin": "http://127.0.0.1:{p}"}, 200),
    ("/state from a foreign Origin", "/state?token={t}", {"Origin": "http://evil.example"}, 403),
    ("/ui from a foreign Origin", "/ui?token={t}", {"Origin": "http://evil.example"}, 403),
    ("/drop from a foreign Origin", "/drop?token={t}", {"Origin": "http://evil.example"}, 403),
    ("/state without the token", "/state", {}, 403),
    ("/state with a foreign Host", "/state?token={t}", {"Host": "evil.example:{p}"}, 403),
    ("/state from the viewer's own page", "/state?token={t}", {"Origin": "http://127.0.0.1:{p}"},
     101),
]  # fmt: skip


def _status(port: int, path: str, headers: dict[str, str]) -> int:
    """The status the viewer answers ``GET path`` with (a WebSocket handshake for
    /state, /ui, /drop); the Host header is sent as given."""
    import base64
    import http.client

    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=30)
    try:
        conn.putrequest("GET", path, skip_host=True, skip_accept_encoding=True)
        sent = {"Host": f"127.0.0.1:{port}", **headers}
        if path.split("?")[0] in ("/state", "/ui", "/drop"):
            key = base64.b64encode(os.urandom(16)).decode()
            sent.update({"Upgrade": "websocket", "Connection": "Upgrade",
                         "Sec-WebSocket-Key": key, "Sec-WebSocket-Version": "13"})  # fmt: skip
        for name, value in sent.items():
            conn.putheader(name, value)
        conn.endheaders()
        return conn.getresponse().status
    finally:
        conn.close()


def test_viewer_answers_only_its_own_page(planned: tuple) -> None:
    """Host, Origin and token, for plain requests and WebSocket handshakes alike."""
    path, _, _ = planned
    with hdplan_view(str(path)) as (_, url):
        port, token = _port(url), url.split("token=")[1]
        got = {}
        for what, target, headers, _ in FOREIGN:
            sent = {k: v.replace("{t}", token) for k, v in headers.items()}
            sent = {k: v.replace("{p}", str(port)) for k, v in sent.items()}
            got[what] = _status(port, target.replace("{t}", token), sent)
    wrong = {w: (got[w], want) for w, _, _, want in FOREIGN if got[w] != want}
    assert not wrong, f"(got, wanted): {wrong}"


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


def _require_chromium() -> str:
    from browser import find_chromium

    chromium = find_chromium()
    if chromium is None:
        if os.environ.get("HDPLAN_REQUIRE_BROWSER") == "1":
            pytest.fail(
                "HDPLAN_REQUIRE_BROWSER=1 but no chromium on PATH (apt-get install chromium)"
            )
        pytest.skip("no chromium on PATH (apt-get install chromium)")
    return chromium


#: How long the browser test waits for each thing it waits on [s]: generous, since a
#: machine under load renders the page in software slowly; the test waits on what it
#: sees, and takes no picture at a fixed moment.
BROWSER_TIMEOUT = 240.0


def test_browser_shows_the_arm_moving(planned: tuple, tmp_path: Path) -> None:
    """Headless Chromium on hdplan view's URL: the scene shows the arm, and it moves.

    Screenshots are taken until the condition holds, within a generous timeout:
    one that shows the arm, then two more that show it elsewhere (each shows the
    arm, and differs from the one before in over 100 of the arm's pixels). One
    without the arm (the page between two documents, a frame not drawn yet) is
    passed over, never compared.

    Skipped where Chromium is missing, unless HDPLAN_REQUIRE_BROWSER=1 (CI sets it).
    HDPLAN_SCREENSHOTS=DIR keeps the two screenshots there (renders/view/ in the README).
    """
    from browser import chromium_page

    chromium = _require_chromium()
    path, target, _ = planned
    hue = _arm_hue(target.scene.model)

    def shows_arm(image: np.ndarray) -> bool:
        return bool(image.std() > 10 and _arm_mask(image, hue).sum() >= 200)

    with hdplan_view(str(path)) as (_, url), chromium_page(chromium, width=800, height=560) as page:
        page.call("Page.navigate", url=url)
        deadline = time.monotonic() + BROWSER_TIMEOUT
        first = page.screenshot()
        while not shows_arm(first):  # wait for the scene
            assert time.monotonic() < deadline, "the page never showed the arm"
            time.sleep(0.25)
            first = page.screenshot()
        # Then until the arm has moved twice: the first change may only be the page's
        # first state arriving.
        shots = [first]
        deadline = time.monotonic() + BROWSER_TIMEOUT
        while len(shots) < 3:
            assert time.monotonic() < deadline, (
                f"the arm moved {len(shots) - 1} of 2 times in {BROWSER_TIMEOUT:g} s"
            )
            time.sleep(0.25)
            image = page.screenshot()
            if not shows_arm(image):
                continue
            moved = _arm_mask(shots[-1], hue) ^ _arm_mask(image, hue)
            if moved.sum() > 100:
                shots.append(image)
    keep = os.environ.get("HDPLAN_SCREENSHOTS")
    if keep:
        from PIL import Image

        Path(keep).mkdir(parents=True, exist_ok=True)
        for name, image in (("view_1.png", shots[1]), ("view_2.png", shots[2])):
            Image.fromarray(image).save(Path(keep) / name)
    assert all(shows_arm(image) for image in shots)


@contextlib.contextmanager
def _foreign_page() -> Iterator[str]:
    """A page of another origin (another port of 127.0.0.1): its URL, served meanwhile."""
    import http.server
    import threading

    class Handler(http.server.BaseHTTPRequestHandler):
        def do_GET(self) -> None:
            body = b"<!doctype html><title>another page</title><p>another page</p>"
            self.send_response(200)
            self.send_header("Content-Type", "text/html")
            self.send_header("Content-Length", str(len(body)))
            self.end_headers()
            self.wfile.write(body)

        def log_message(self, *args: object) -> None:
            pass

    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{server.server_address[1]}/"
    finally:
        server.shutdown()
        server.server_close()


_OPEN_SOCKET_JS = """new Promise(done => {{
  const ws = new WebSocket({url!r});
  ws.onopen = () => {{ ws.close(); done("open"); }};
  ws.onerror = () => done("refused");
  setTimeout(() => done("no answer"), 20000);
}})"""


def test_browser_refuses_a_foreign_origin_and_a_url_without_the_token(planned: tuple) -> None:
    """In Chromium: the viewer's address without the printed token gets 403; with it,
    the page and its WebSocket open; a page of another origin, in the same browser
    with the viewer's cookie, cannot open the viewer's WebSocket (its Origin is
    refused: cookies are not kept apart by port, so only the Origin check stops it)."""
    from browser import chromium_page

    chromium = _require_chromium()
    path, _, _ = planned
    with (
        hdplan_view(str(path)) as (_, url),
        _foreign_page() as foreign,
        chromium_page(chromium, width=640, height=480) as page,
    ):
        bare = url.split("?")[0]
        ws_url = bare.replace("http://", "ws://") + "state"
        page.goto(bare)
        assert "403 Forbidden" in page.evaluate("document.body.innerText")
        assert page.evaluate("fetch('/model?total_bytes').then(r => r.status)") == 403
        assert page.evaluate(_OPEN_SOCKET_JS.format(url=ws_url)) == "refused"

        page.goto(url)  # the printed URL: the page, and the cookie for what it loads
        assert page.evaluate("fetch('/model?total_bytes').then(r => r.status)") == 200
        assert page.evaluate(_OPEN_SOCKET_JS.format(url=ws_url)) == "open"

        page.goto(foreign)
        assert page.evaluate(_OPEN_SOCKET_JS.format(url=ws_url)) == "refused"
        assert page.evaluate(_OPEN_SOCKET_JS.format(url=ws_url.replace("state", "ui"))) == (
            "refused"
        )
