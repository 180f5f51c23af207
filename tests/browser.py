"""Headless Chromium driven over the Chrome DevTools Protocol, for the viewer's browser test.

The client is ``websockets`` (its synchronous client), already installed as a
dependency of MuJoCo Studio (``mujoco-studio`` requires ``websockets>=13``):
the DevTools protocol is JSON messages over one WebSocket, and the three calls
needed here (navigate, evaluate, capture a screenshot) do not justify selenium
plus a matching chromedriver, or playwright and its own browser download.
"""

from __future__ import annotations

import base64
import contextlib
import io
import itertools
import json
import os
import shutil
import subprocess
import tempfile
import time
import urllib.request
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

#: Flags that work in a container without a GPU or a display; WebGL on SwiftShader.
CHROMIUM_FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--mute-audio",
)


def find_chromium() -> str | None:
    """The Chromium executable ($HDPLAN_CHROMIUM, else chromium or chromium-browser on PATH)."""
    given = os.environ.get("HDPLAN_CHROMIUM")
    if given:
        return given
    return shutil.which("chromium") or shutil.which("chromium-browser")


class Page:
    """One browser tab, driven by DevTools commands over its WebSocket."""

    def __init__(self, ws: Any) -> None:
        self._ws = ws
        self._ids = itertools.count(1)
        self.events: list[dict[str, Any]] = []

    def call(self, method: str, timeout: float = 30.0, **params: Any) -> dict[str, Any]:
        """Send a command and return its result (events arriving meanwhile are kept)."""
        msg_id = next(self._ids)
        self._ws.send(json.dumps({"id": msg_id, "method": method, "params": params}))
        deadline = time.monotonic() + timeout
        while True:
            reply = json.loads(self._ws.recv(timeout=max(0.01, deadline - time.monotonic())))
            if reply.get("id") == msg_id:
                if "error" in reply:
                    raise RuntimeError(f"{method}: {reply['error']}")
                return dict(reply.get("result", {}))
            if "method" in reply and len(self.events) < 1000:
                self.events.append(reply)

    def evaluate(self, expression: str, timeout: float = 30.0) -> Any:
        """The value of a JavaScript expression in the tab (a promise is awaited)."""
        reply = self.call(
            "Runtime.evaluate", timeout=timeout, expression=expression, awaitPromise=True,
            returnByValue=True,
        )  # fmt: skip
        if "exceptionDetails" in reply:
            raise RuntimeError(f"{expression}: {reply['exceptionDetails']}")
        return reply.get("result", {}).get("value")

    def goto(self, url: str, timeout: float = 60.0) -> None:
        """Navigate to ``url`` and wait until that document has loaded."""
        self.call("Page.navigate", url=url)
        deadline = time.monotonic() + timeout
        while True:
            try:
                state = self.evaluate("[location.href, document.readyState]", timeout=10)
            except (RuntimeError, TimeoutError):
                state = None  # between two documents
            if state is not None and state[0] == url and state[1] == "complete":
                return
            if time.monotonic() > deadline:
                raise TimeoutError(f"{url} did not load within {timeout:g} s (at {state})")
            time.sleep(0.1)

    def screenshot(self, timeout: float = 30.0) -> npt.NDArray[np.uint8]:
        """(H, W, 3) uint8: what the tab shows now.

        Retried while the tab is between two documents (the viewer reloads its
        page when the model changes): DevTools then answers "Not attached".
        """
        from PIL import Image

        deadline = time.monotonic() + timeout
        while True:
            try:
                reply = self.call("Page.captureScreenshot", format="png")
                break
            except RuntimeError as e:
                if "Not attached" not in str(e) or time.monotonic() > deadline:
                    raise
                time.sleep(0.2)
        data = base64.b64decode(reply["data"])
        return np.asarray(Image.open(io.BytesIO(data)).convert("RGB"))


@contextlib.contextmanager
def chromium_page(
    executable: str, *, width: int = 960, height: int = 640, timeout: float = 20.0
) -> Iterator[Page]:
    """Start headless Chromium with a fresh profile; yield its first tab; stop it after."""
    from websockets.sync.client import connect

    profile = Path(tempfile.mkdtemp(prefix="hdplan-chromium-"))
    proc = subprocess.Popen(
        [
            executable,
            *CHROMIUM_FLAGS,
            f"--user-data-dir={profile}",
            f"--window-size={width},{height}",
            "--remote-debugging-address=127.0.0.1",
            "--remote-debugging-port=0",
            "about:blank",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        port_file = profile / "DevToolsActivePort"
        deadline = time.monotonic() + timeout
        while not (port_file.exists() and port_file.read_text().strip()):
            if proc.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError(f"{executable} did not start (exit status {proc.poll()})")
            time.sleep(0.05)
        port = int(port_file.read_text().split()[0])
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=5) as r:
            tabs = [t for t in json.load(r) if t.get("type") == "page"]
        with connect(tabs[0]["webSocketDebuggerUrl"], max_size=None, open_timeout=5) as ws:
            page = Page(ws)
            page.call("Page.enable")
            yield page
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        shutil.rmtree(profile, ignore_errors=True)
