"""Headless Chromium driven through the DevTools protocol over ``--remote-debugging-pipe``
(file descriptors 3 and 4, NUL-terminated JSON), with the standard library only.

``chromium --headless --screenshot`` does not finish on a Meshcat page (its render loop
never lets the virtual time budget expire), so the tests open the page, seek the replay's
animation and take the screenshots through the protocol instead.
"""
from __future__ import annotations

import base64
import json
import os
import select
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

CHROMIUM_NAMES = ("chromium", "chromium-browser", "google-chrome")


def find_chromium() -> str | None:
    for name in CHROMIUM_NAMES:
        path = shutil.which(name)
        if path:
            return path
    return None


def _above(fd: int, low: int) -> int:
    """``fd`` moved to a descriptor >= low (close-on-exec)."""
    import fcntl
    new = fcntl.fcntl(fd, fcntl.F_DUPFD_CLOEXEC, low)
    os.close(fd)
    return new


class Browser:
    """One headless Chromium with one page; ``js`` evaluates an expression in it."""

    def __init__(self, executable: str, *, size=(1280, 800), timeout: float = 120.0):
        self.timeout = timeout
        to_chrome_r, self._to_chrome = os.pipe()
        self._from_chrome, from_chrome_w = os.pipe()
        # The child's ends above 4, so that moving them to 3 and 4 clobbers neither.
        to_chrome_r, from_chrome_w = (_above(fd, 10) for fd in (to_chrome_r, from_chrome_w))
        self._profile = tempfile.mkdtemp(prefix="seiko-chromium-")

        def child_fds():  # the protocol's descriptors: 3 = commands in, 4 = replies out
            os.dup2(to_chrome_r, 3)       # dup2 makes 3 and 4 inheritable
            os.dup2(from_chrome_w, 4)

        self._proc = subprocess.Popen(
            [executable, "--headless=new", "--no-sandbox", "--disable-gpu",
             "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
             "--remote-debugging-pipe", f"--window-size={size[0]},{size[1]}",
             "--no-first-run", "--disable-background-networking",
             "--disable-component-update", "--disable-sync", "--disable-quic",
             f"--user-data-dir={self._profile}", "about:blank"],
            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
            preexec_fn=child_fds, close_fds=False)
        os.close(to_chrome_r)
        os.close(from_chrome_w)
        self._buffer = b""
        self._id = 0
        self._session = None
        page = next(t for t in self._call("Target.getTargets")["targetInfos"]
                    if t["type"] == "page")
        self._session = self._call("Target.attachToTarget", targetId=page["targetId"],
                                   flatten=True)["sessionId"]
        self._call("Page.enable")

    # -- protocol ------------------------------------------------------------------------
    def _read_message(self, deadline: float) -> dict:
        while b"\0" not in self._buffer:
            left = deadline - time.monotonic()
            if left <= 0 or not select.select([self._from_chrome], [], [], left)[0]:
                raise TimeoutError("no answer from Chromium")
            chunk = os.read(self._from_chrome, 1 << 20)
            if not chunk:
                raise RuntimeError("Chromium closed the DevTools pipe")
            self._buffer += chunk
        message, self._buffer = self._buffer.split(b"\0", 1)
        return json.loads(message)

    def _call(self, method: str, **params) -> dict:
        self._id += 1
        message = {"id": self._id, "method": method, "params": params}
        if self._session is not None:
            message["sessionId"] = self._session
        os.write(self._to_chrome, json.dumps(message).encode() + b"\0")
        deadline = time.monotonic() + self.timeout
        while True:
            reply = self._read_message(deadline)
            if reply.get("id") == self._id:
                if "error" in reply:
                    raise RuntimeError(f"{method}: {reply['error']}")
                return reply.get("result", {})

    # -- page ----------------------------------------------------------------------------
    def js(self, expression: str):
        result = self._call("Runtime.evaluate", expression=expression, returnByValue=True,
                            awaitPromise=True)
        if "exceptionDetails" in result:
            raise RuntimeError(f"{expression}: {result['exceptionDetails']}")
        return result.get("result", {}).get("value")

    def open(self, path: Path) -> None:
        self._call("Page.navigate", url=Path(path).resolve().as_uri())

    def wait_for(self, expression: str, timeout: float = 120.0, poll: float = 0.5):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            try:
                value = self.js(expression)
            except RuntimeError:
                value = None
            if value:
                return value
            time.sleep(poll)
        raise TimeoutError(f"waited {timeout} s for {expression}")

    def screenshot(self) -> bytes:
        return base64.b64decode(self._call("Page.captureScreenshot", format="png")["data"])

    def close(self) -> None:
        try:
            self._call("Browser.close")
        except Exception:
            pass
        try:
            self._proc.wait(10)
        except subprocess.TimeoutExpired:
            self._proc.kill()
            self._proc.wait()
        for fd in (self._to_chrome, self._from_chrome):
            try:
                os.close(fd)
            except OSError:
                pass
        shutil.rmtree(self._profile, ignore_errors=True)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


# -- a Meshcat replay ----------------------------------------------------------------------
def open_replay(browser: Browser, path: Path) -> float:
    """Opens a replay.html, waits for its animation; returns its duration [s]."""
    browser.open(path)
    duration = browser.wait_for(
        "typeof viewer !== 'undefined' && viewer.animator && "
        "viewer.animator.actions.length > 0 ? viewer.animator.duration : null")
    browser.js("viewer.animator.pause()")
    return float(duration)


def show_time(browser: Browser, t: float, settle: float = 1.0) -> None:
    """Pauses the replay at time t (the last frame if t is past the end)."""
    browser.js(f"viewer.animator.pause(); viewer.animator.seek({float(t)}); "
               "viewer.set_dirty && viewer.set_dirty(); true")
    time.sleep(settle)


def set_visible(browser: Browser, path: str, visible: bool, settle: float = 1.0) -> None:
    browser.js(json.dumps({"type": "set_property", "path": path, "property": "visible",
                           "value": visible}).join(("viewer.handle_command(", "); true")))
    browser.js("viewer.set_dirty && viewer.set_dirty(); true")
    time.sleep(settle)
