"""The warm worker (:mod:`hdplan.worker`, ``hdplan worker``): a command it serves prints,
writes and exits as in its own process; signals reach the command; its folder and
socket are the user's alone; it stops when told, when idle, and ends a command whose
client is gone. Real processes throughout (the worker forks real ``hdplan`` runs);
every wait is on a condition with a deadline."""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import socket
import stat
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

from hdplan.worker import place, wire

DEADLINE_S = 120.0


def _wait(condition: Callable[[], Any], what: str, timeout: float = DEADLINE_S) -> Any:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        value = condition()
        if value:
            return value
        time.sleep(0.05)
    raise AssertionError(f"timed out waiting for {what}")


def _env(folder: Path, cache: Path) -> dict[str, str]:
    env = {**os.environ, place.DIR_VAR: str(folder), "HDPLAN_CACHE": str(cache)}
    env.pop(place.SWITCH, None)
    return env


def _hdplan(
    args: list[str], env: dict[str, str], cwd: Path, **kw: Any
) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "hdplan", *args], env=env, cwd=cwd, capture_output=True,
        text=True, timeout=600, check=False, **kw,
    )  # fmt: skip


def _status(env: dict[str, str], cwd: Path) -> dict[str, Any] | None:
    done = _hdplan(["worker", "status", "--json"], env, cwd)
    state: dict[str, Any] | None = json.loads(done.stdout)["worker"]
    return state


def _short_dir() -> Path:
    # A Unix socket's path has at most 107 bytes: pytest's tmp_path can be longer.
    return Path(tempfile.mkdtemp(prefix="hdw-"))


@pytest.fixture
def base() -> Iterator[Path]:
    """A short folder of the test's own (for the workers' folders), removed after it."""
    folder = _short_dir()
    yield folder
    shutil.rmtree(folder, ignore_errors=True)


@pytest.fixture(scope="module")
def worker(tmp_path_factory: pytest.TempPathFactory) -> Iterator[dict[str, Any]]:
    """One worker for the module's tests (its folder, environment, working folder)."""
    base = _short_dir()
    folder = base / "w"
    cache = tmp_path_factory.mktemp("cache")
    cwd = tmp_path_factory.mktemp("cwd")
    env = _env(folder, cache)
    started = _hdplan(["worker", "start", "--idle-timeout", "20"], env, cwd)
    assert started.returncode == 0, started.stderr
    assert "ready" in started.stdout
    yield {"env": env, "cwd": cwd, "folder": folder, "cache": cache}
    _hdplan(["worker", "stop", "--all"], env, cwd)
    shutil.rmtree(base, ignore_errors=True)


def _served(w: dict[str, Any]) -> int:
    state = _status(w["env"], w["cwd"])
    assert state is not None
    return int(state["served"])


_TIMES = re.compile(r" (time|startup)=[0-9.]+s")


def test_a_served_plan_prints_and_writes_what_its_own_process_does(
    worker: dict[str, Any], tmp_path: Path
) -> None:
    here, there = tmp_path / "own", tmp_path / "served"
    here.mkdir()
    there.mkdir()
    args = ["plan", "--json", "--strip", "--cspace"]
    own = _hdplan(args, {**worker["env"], place.SWITCH: "0"}, here)
    before = _served(worker)
    served = _hdplan(args, worker["env"], there)
    assert _served(worker) == before + 1  # the worker ran it
    assert served.returncode == own.returncode == 0, served.stderr
    assert _TIMES.sub("", served.stdout) == _TIMES.sub("", own.stdout)
    assert served.stderr == own.stderr
    written = sorted(p.relative_to(there) for p in there.rglob("*") if p.is_file())
    assert written == sorted(p.relative_to(here) for p in here.rglob("*") if p.is_file())
    assert len(written) == 3
    for rel in written:
        if rel.suffix == ".png":
            assert (there / rel).read_bytes() == (here / rel).read_bytes(), rel
        else:
            a, b = (json.loads((d / rel).read_text()) for d in (there, here))
            for doc in (a, b):
                doc.pop("wall_time")
                doc.pop("startup_time")
            assert a == b


def test_bad_input_gets_the_same_line_and_exit_2_through_the_worker(
    worker: dict[str, Any],
) -> None:
    for args in (["plan", "--planner", "nope"], ["plan", "--bogus"], ["plan", "-l", "99"]):
        own = _hdplan(args, {**worker["env"], place.SWITCH: "0"}, worker["cwd"])
        before = _served(worker)
        served = _hdplan(args, worker["env"], worker["cwd"])
        assert _served(worker) == before + 1
        assert served.returncode == own.returncode == 2
        assert served.stderr == own.stderr
        assert len(served.stderr.strip().splitlines()) <= 2  # argparse's: error, see -h
        assert "Traceback" not in served.stderr


def test_the_command_runs_in_the_clients_folder_with_its_umask(
    worker: dict[str, Any], tmp_path: Path
) -> None:
    # The scene is named relative to the client's folder; the result JSON goes there.
    shutil.copytree(Path(__file__).resolve().parents[1] / "models" / "hd_arm", tmp_path / "arm")
    for mask in (0o077, 0o022):
        modes = []
        for switch in ("0", "1"):
            out = tmp_path / f"out-{mask:o}-{switch}.json"
            before = _served(worker)
            done = _hdplan(["plan", "arm/scene.xml", f"--json={out.name}"],
                           {**worker["env"], place.SWITCH: switch}, tmp_path,
                           preexec_fn=lambda m=mask: os.umask(m))  # fmt: skip
            assert done.returncode == 0, done.stderr
            assert _served(worker) == before + (switch == "1")
            modes.append(stat.S_IMODE(out.stat().st_mode))
        assert modes[0] == modes[1] == 0o666 & ~mask


def _running(w: dict[str, Any]) -> bool:
    state = _status(w["env"], w["cwd"])
    return state is not None and len(state["running"]) > 0


def _idle(w: dict[str, Any]) -> bool:
    state = _status(w["env"], w["cwd"])
    return state is not None and not state["running"]


# A command that runs for minutes unless stopped: classify a 2^27-cell grid.
_LONG = ["sample", "-l", "9"]


def _start_long(w: dict[str, Any], tmp_path: Path) -> subprocess.Popen[str]:
    proc = subprocess.Popen(
        [sys.executable, "-m", "hdplan", *_LONG, f"--cache-dir={tmp_path / 'c'}"],
        env=w["env"], cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    _wait(lambda: _running(w), "the worker to run the command")
    return proc


def test_ctrl_c_reaches_the_served_command(worker: dict[str, Any], tmp_path: Path) -> None:
    proc = _start_long(worker, tmp_path)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=DEADLINE_S)
    assert proc.returncode == 130, err
    assert err.strip().splitlines()[-1] == "hdplan: interrupted"
    _wait(lambda: _idle(worker), "the command to end")


def test_a_kill_reaches_the_served_command_and_the_client_ends_the_same_way(
    worker: dict[str, Any], tmp_path: Path
) -> None:
    proc = _start_long(worker, tmp_path)
    proc.send_signal(signal.SIGTERM)
    proc.communicate(timeout=DEADLINE_S)
    assert proc.returncode == -signal.SIGTERM
    _wait(lambda: _idle(worker), "the command to end")


def test_a_command_whose_client_is_killed_is_ended(worker: dict[str, Any], tmp_path: Path) -> None:
    proc = _start_long(worker, tmp_path)
    proc.kill()  # SIGKILL: the client cannot pass it on
    proc.communicate(timeout=DEADLINE_S)
    _wait(lambda: _idle(worker), "the worker to end the orphaned command")


def test_the_folder_and_socket_are_the_users_alone(worker: dict[str, Any]) -> None:
    folder = worker["folder"]
    assert stat.S_IMODE(os.lstat(folder).st_mode) == 0o700
    socks = list(folder.glob("*.sock"))
    assert len(socks) == 1
    st = os.lstat(socks[0])
    assert stat.S_ISSOCK(st.st_mode) and stat.S_IMODE(st.st_mode) == 0o600
    assert st.st_uid == os.getuid()


@pytest.mark.skipif(os.getuid() != 0, reason="needs root to connect as another user")
def test_another_users_process_is_refused(worker: dict[str, Any]) -> None:
    folder = worker["folder"]
    (sock_path,) = folder.glob("*.sock")
    # Open the way on purpose (as a careless chmod would): the worker's own check remains.
    os.chmod(folder.parent, 0o711)
    os.chmod(folder, 0o711)
    os.chmod(sock_path, 0o666)
    try:
        code = (
            "import os, socket, sys\n"
            "from hdplan.worker import wire\n"
            "os.setgid(65534); os.setuid(65534)\n"
            "s = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)\n"
            f"s.connect({str(sock_path)!r})\n"
            "wire.send(s, {'op': 'ping'})\n"
            "print(wire.receive(s))\n"
        )
        done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                              timeout=DEADLINE_S, check=False)  # fmt: skip
        assert done.returncode == 0, done.stderr
        assert "refused" in done.stdout and "pid" not in done.stdout
    finally:
        os.chmod(sock_path, 0o600)
        os.chmod(folder, 0o700)
        os.chmod(folder.parent, 0o700)


def test_another_environment_is_not_served(worker: dict[str, Any]) -> None:
    before = _served(worker)
    env = {**worker["env"], "NUMBA_OPT": "2"}  # read when numba loads: another worker
    done = _hdplan(["plan", "--planner", "nope"], env, worker["cwd"])
    assert done.returncode == 2
    assert _served(worker) == before


def test_the_key_follows_what_the_libraries_read_when_they_load() -> None:
    env = {"PATH": "/usr/bin", "HOME": "/root"}
    key = place.worker_key(env)
    assert place.worker_key({**env, "FOO": "1", "COLUMNS": "80"}) == key
    assert place.worker_key({**env, place.SWITCH: "1", place.DIR_VAR: "/x"}) == key
    for name in ("MUJOCO_GL", "NUMBA_NUM_THREADS", "HDPLAN_CACHE", "LD_LIBRARY_PATH",
                 "PYTHONHASHSEED", "LANG", "LC_ALL", "OMP_NUM_THREADS"):  # fmt: skip
        assert place.worker_key({**env, name: "1"}) != key, name


def test_an_open_or_foreign_folder_is_refused_and_commands_run_in_their_own_process(
    tmp_path: Path, base: Path
) -> None:
    folder = base / "open"
    folder.mkdir(mode=0o755)
    os.chmod(folder, 0o755)
    env = _env(folder, tmp_path / "cache")
    started = _hdplan(["worker", "start"], env, tmp_path)
    assert started.returncode == 2
    assert started.stderr.count("\n") == 1 and "only you may open" in started.stderr
    assert "chmod" not in started.stderr  # not the workers' folder to close
    assert list(folder.iterdir()) == []
    ours = base / "hdplan-open"
    ours.mkdir()
    os.chmod(ours, 0o755)
    started = _hdplan(["worker", "start"], _env(ours, tmp_path / "cache"), tmp_path)
    assert started.returncode == 2 and f"chmod 700 {ours}" in started.stderr
    done = _hdplan(["plan", "--planner", "nope"], env, tmp_path)  # in its own process
    assert done.returncode == 2 and "unknown planner" in done.stderr
    link = base / "link"
    link.symlink_to(folder)
    started = _hdplan(["worker", "start"], _env(link, tmp_path / "cache"), tmp_path)
    assert started.returncode == 2 and "link" in started.stderr


def test_a_file_in_the_sockets_place_is_left_alone(tmp_path: Path, base: Path) -> None:
    folder = base / "w"
    folder.mkdir(mode=0o700)
    env = _env(folder, tmp_path / "cache")
    key = subprocess.run(
        [sys.executable, "-c", "from hdplan.worker import place; print(place.worker_key())"],
        env=env, capture_output=True, text=True, check=True,
    ).stdout.strip()  # fmt: skip
    mine = place.socket_path(folder, key)
    mine.write_text("a user's file")
    started = _hdplan(["worker", "start"], env, tmp_path)
    assert started.returncode == 2 and "is not a worker's socket" in started.stderr
    assert mine.read_text() == "a user's file"
    # A socket nobody listens on (a killed worker's) is taken over.
    mine.unlink()
    dead = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    dead.bind(str(mine))
    dead.close()
    started = _hdplan(["worker", "start", "--idle-timeout", "5"], env, tmp_path)
    assert started.returncode == 0, started.stderr
    assert _status(env, tmp_path) is not None
    stopped = _hdplan(["worker", "stop"], env, tmp_path)
    assert "stopped" in stopped.stdout
    assert not mine.exists()
    assert _status(env, tmp_path) is None


def test_an_idle_worker_stops_by_itself(tmp_path: Path, base: Path) -> None:
    folder = base / "w"
    env = _env(folder, tmp_path / "cache")
    started = _hdplan(["worker", "start", "--idle-timeout", "0.02"], env, tmp_path)  # 1.2 s
    assert started.returncode == 0, started.stderr
    _wait(lambda: not list(folder.glob("*.sock")), "the idle worker to stop")
    left = sorted(p.name for p in folder.iterdir())
    assert [n.rsplit(".", 1)[1] for n in left] == ["lock"]  # socket and log removed
    done = _hdplan(["plan", "--planner", "nope"], env, tmp_path)
    assert done.returncode == 2  # in its own process, as before


def test_a_malformed_request_is_refused(worker: dict[str, Any]) -> None:
    (sock_path,) = worker["folder"].glob("*.sock")
    before = _served(worker)
    with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as s:
        s.connect(str(sock_path))
        wire.send(s, {"op": "run", "argv": "plan"})
        answer = wire.receive(s)
    assert "refused" in answer
    with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as s:
        s.connect(str(sock_path))
        s.sendall(b"\xff\xff\xff\xff")  # a length beyond the limit
        assert s.recv(16) == b""
    assert _served(worker) == before


def test_the_client_imports_nothing_heavy() -> None:
    code = (
        "import sys\nfrom hdplan.cli import main\nfrom hdplan.worker import client\n"
        "print(sorted(m for m in sys.modules if m.split('.')[0] in "
        "('numpy', 'numba', 'mujoco', 'llvmlite')))\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=True, timeout=DEADLINE_S)  # fmt: skip
    assert done.stdout.strip() == "[]"


def test_stop_takes_no_new_command_and_lets_the_running_one_end(tmp_path: Path, base: Path) -> None:
    w = {"env": _env(base / "w", tmp_path / "cache"), "cwd": tmp_path}
    assert _hdplan(["worker", "start", "--idle-timeout", "5"], w["env"], tmp_path).returncode == 0
    proc = _start_long(w, tmp_path)
    (sock_path,) = (base / "w").glob("*.sock")
    stopped = _hdplan(["worker", "stop"], w["env"], tmp_path)
    assert "stopped" in stopped.stdout
    assert not sock_path.exists()  # gone at once, while its command runs
    assert proc.poll() is None
    done = _hdplan(["plan", "--planner", "nope"], w["env"], tmp_path)  # its own process
    assert done.returncode == 2 and "unknown planner" in done.stderr
    proc.send_signal(signal.SIGINT)
    proc.communicate(timeout=DEADLINE_S)
    assert proc.returncode == 130


def test_auto_starts_a_worker_for_the_commands_after(tmp_path: Path, base: Path) -> None:
    try:
        env = {**_env(base / "w", tmp_path / "cache"), place.SWITCH: "auto"}
        first = _hdplan(["plan", "--planner", "nope"], env, tmp_path)  # its own process
        assert first.returncode == 2 and "unknown planner" in first.stderr
        state = _wait(lambda: _status(env, tmp_path), "the worker the first command started")
        assert state["served"] == 0
        again = _hdplan(["plan", "--planner", "nope"], env, tmp_path)
        assert again.returncode == 2 and again.stderr == first.stderr
        after = _status(env, tmp_path)
        assert after is not None and after["served"] == 1 and after["pid"] == state["pid"]
    finally:
        _hdplan(["worker", "stop", "--all"], {**os.environ, place.DIR_VAR: str(base / "w")},
                tmp_path)  # fmt: skip


def test_concurrent_starts_start_one_worker(tmp_path: Path, base: Path) -> None:
    try:
        env = _env(base / "w", tmp_path / "cache")
        procs = [
            subprocess.Popen(
                [sys.executable, "-m", "hdplan", "worker", "start"],
                env=env,
                cwd=tmp_path,
                stdout=subprocess.PIPE,
                stderr=subprocess.PIPE,
                text=True,
            )
            for _ in range(3)
        ]
        outs = [p.communicate(timeout=600)[0] for p in procs]
        assert [p.returncode for p in procs] == [0, 0, 0], outs
        assert sum(o.startswith("hdplan worker: ready") for o in outs) == 1
        assert sum("already running" in o for o in outs) == 2
    finally:
        _hdplan(["worker", "stop", "--all"], env, tmp_path)


def _worker_processes(folder: Path) -> list[int]:
    """The worker and its forked commands: processes started as the worker of folder."""
    mark = f"{place.DIR_VAR}={folder}".encode()
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            cmdline = (entry / "cmdline").read_bytes()
            environ = (entry / "environ").read_bytes().split(b"\0")
        except OSError:
            continue
        if b"hdplan.worker.server" in cmdline and mark in environ:
            found.append(int(entry.name))
    return found


@pytest.mark.skipif(not Path("/proc/self/environ").exists(), reason="reads /proc")
def test_a_killed_worker_takes_its_commands_with_it(tmp_path: Path, base: Path) -> None:
    folder = base / "w"
    w = {"env": _env(folder, tmp_path / "cache"), "cwd": tmp_path}
    assert _hdplan(["worker", "start"], w["env"], tmp_path).returncode == 0
    proc = _start_long(w, tmp_path)
    state = _status(w["env"], tmp_path)
    assert state is not None
    assert len(_worker_processes(folder)) == 2  # the worker and the command
    os.kill(int(state["pid"]), signal.SIGKILL)
    _, err = proc.communicate(timeout=DEADLINE_S)
    assert proc.returncode == 70
    assert "the worker stopped before the command ended" in err
    _wait(lambda: not _worker_processes(folder), "the command to end with its worker")


def test_closed_streams_stay_closed_and_a_killed_client_still_ends_its_command(
    worker: dict[str, Any], tmp_path: Path
) -> None:
    # With stdout and stderr closed the client's socket must not become the command's
    # stream (the worker would then never see the client go).
    own = _hdplan_closed(["plan", "--planner", "nope"], {**worker["env"], place.SWITCH: "0"},
                         tmp_path)  # fmt: skip
    served = _hdplan_closed(["plan", "--planner", "nope"], worker["env"], tmp_path)
    assert served == own == 2
    proc = subprocess.Popen(
        [sys.executable, "-m", "hdplan", *_LONG, f"--cache-dir={tmp_path / 'c'}"],
        env=worker["env"], cwd=tmp_path, stdin=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        preexec_fn=lambda: (os.close(0), os.close(1)),
    )  # fmt: skip
    _wait(lambda: _running(worker), "the worker to run the command")
    proc.kill()
    proc.wait(timeout=DEADLINE_S)
    _wait(lambda: _idle(worker), "the worker to end the orphaned command")


def _hdplan_closed(args: list[str], env: dict[str, str], cwd: Path) -> int:
    """The exit status of hdplan run with stdin, stdout and stderr closed."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "hdplan", *args], env=env, cwd=cwd,
        preexec_fn=lambda: (os.close(0), os.close(1), os.close(2)),
    )  # fmt: skip
    return proc.wait(timeout=DEADLINE_S)


def test_a_signal_the_caller_ignores_stays_ignored(worker: dict[str, Any], tmp_path: Path) -> None:
    def ignore() -> None:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGHUP, signal.SIG_IGN)

    proc = subprocess.Popen(
        [sys.executable, "-m", "hdplan", *_LONG, f"--cache-dir={tmp_path / 'c'}"],
        env=worker["env"], cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        text=True, preexec_fn=ignore,
    )  # fmt: skip
    _wait(lambda: _running(worker), "the worker to run the command")
    proc.send_signal(signal.SIGINT)
    proc.send_signal(signal.SIGHUP)
    with pytest.raises(subprocess.TimeoutExpired):
        proc.wait(timeout=2.0)  # still running (a kill ends it below)
    assert _running(worker)
    proc.send_signal(signal.SIGTERM)
    proc.communicate(timeout=DEADLINE_S)
    assert proc.returncode == -signal.SIGTERM
    _wait(lambda: _idle(worker), "the command to end")


def test_a_failed_write_of_the_output_ends_as_in_its_own_process(
    worker: dict[str, Any], tmp_path: Path
) -> None:
    full = Path("/dev/full")
    if not full.exists():
        pytest.skip("no /dev/full here")
    for env in ({}, {"PYTHONUNBUFFERED": "1"}):
        runs = []
        for switch in ("0", "1"):
            with full.open("w") as out:
                done = subprocess.run(
                    [sys.executable, "-m", "hdplan", "scenes"],
                    env={**worker["env"], **env, place.SWITCH: switch}, cwd=tmp_path,
                    stdout=out, stderr=subprocess.PIPE, text=True, timeout=600, check=False,
                )  # fmt: skip
            runs.append((done.returncode, done.stderr))
        assert runs[0][0] == runs[1][0] != 0, (env, runs)
        assert runs[0][1] == runs[1][1], (env, runs)


def test_a_silent_connection_does_not_hold_up_other_commands(worker: dict[str, Any]) -> None:
    (sock_path,) = worker["folder"].glob("*.sock")
    with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as silent:
        silent.connect(str(sock_path))
        silent.sendall(b"\0\0")  # half a length, then nothing
        t0 = time.monotonic()
        before = _served(worker)
        done = _hdplan(["plan", "--planner", "nope"], worker["env"], worker["cwd"])
        assert done.returncode == 2
        assert _served(worker) == before + 1
        # The worker waits on no one: far below its 10 s allowance for a request.
        assert time.monotonic() - t0 < 8.0


def test_an_idle_timeout_that_is_not_a_number_of_minutes_is_refused(
    tmp_path: Path, base: Path
) -> None:
    env = _env(base / "w", tmp_path / "cache")
    for value in ("inf", "nan", "0", "-1", "1e12"):
        done = _hdplan(["worker", "start", f"--idle-timeout={value}"], env, tmp_path)
        assert done.returncode == 2, value
        assert "--idle-timeout" in done.stderr and done.stderr.count("\n") == 1
    assert not (base / "w").exists()  # refused before anything was made


def test_a_relative_workers_folder_is_found_from_another_folder(tmp_path: Path, base: Path) -> None:
    try:
        env = {**_env(Path("w"), tmp_path / "cache")}
        assert env[place.DIR_VAR] == "w"
        started = _hdplan(["worker", "start", "--idle-timeout", "5"], env, base)
        assert started.returncode == 0, started.stderr
        assert list((base / "w").glob("*.sock"))
        assert _status({**env, place.DIR_VAR: str(base / "w")}, tmp_path) is not None
    finally:
        _hdplan(["worker", "stop", "--all"], {**os.environ, place.DIR_VAR: str(base / "w")},
                tmp_path)  # fmt: skip


def test_two_signals_in_one_read_both_reach_the_command(
    worker: dict[str, Any], tmp_path: Path
) -> None:
    """A client's messages may reach the worker together (a Ctrl-C and a kill): each is
    passed on, none taken for a broken connection (which would SIGTERM the command)."""
    (sock_path,) = worker["folder"].glob("*.sock")
    request = {
        "op": "run", "argv0": "hdplan", "argv": [*_LONG, f"--cache-dir={tmp_path / 'c'}"],
        "cwd": str(tmp_path), "env": worker["env"], "umask": 0o022, "streams": [1, 2],
        "ignored": [], "unbuffered": False, "path0": "",
    }  # fmt: skip
    with (
        open(os.devnull, "w") as null,
        socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as s,
    ):
        here = os.open(tmp_path, os.O_RDONLY | os.O_DIRECTORY)
        try:
            s.connect(str(sock_path))
            wire.send(s, request, [null.fileno(), null.fileno(), here])
        finally:
            os.close(here)
        answers = wire.Reader()
        assert "pid" in wire.receive(s, answers)
        _wait(lambda: _running(worker), "the worker to run the command")
        # Both in one write: SIGUSR1's default action ends the command by that signal.
        s.sendall(_frame({"signal": int(signal.SIGINT)}) + _frame({"signal": int(signal.SIGUSR1)}))
        status = int(wire.receive(s, answers)["status"])
    # SIGINT makes the command wind up (exit 130) unless SIGUSR1 ends it first; a read
    # taken for a broken connection would have ended it by SIGTERM instead.
    assert os.waitstatus_to_exitcode(status) in (130, -signal.SIGUSR1), status
    _wait(lambda: _idle(worker), "the command to end")


def _frame(message: dict[str, Any]) -> bytes:
    data = json.dumps(message).encode("ascii")
    return len(data).to_bytes(4, "big") + data
