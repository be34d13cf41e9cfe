"""Measure a page in a real headless browser (Debian's chromium) at a given viewport width.

Chromium is driven over the DevTools protocol on a pipe (``--remote-debugging-pipe``: fd 3
in, fd 4 out, messages ending in NUL), so the viewport can be any width: the window itself
cannot be narrower than 500 px. Widths below 800 px are emulated as a phone (``mobile``: the
viewport meta tag applies, device scale 3); wider ones as a desktop window. Tests skip,
saying why, when chromium is absent.
"""

from __future__ import annotations

import base64
import contextlib
import json
import os
import shutil
import subprocess
import tempfile
import time
from pathlib import Path
from typing import Any

FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--hide-scrollbars", "--mute-audio", "--remote-debugging-pipe")

# The page's and the viewport's widths with the <details> closed (as the page opens) and
# all open, the elements whose right edge passes the viewport outside a table's scrolling
# container, and how many of those containers scroll.
MEASURE_JS = """(() => {
  function measure() {
    const vw = document.documentElement.clientWidth;
    const out = [];
    for (const el of document.body.querySelectorAll('*')) {
      if (el.closest('.scroll') && !el.classList.contains('scroll')) continue;
      const r = el.getBoundingClientRect();
      if (r.width && r.right > vw + 0.5) out.push(
        el.tagName + ' ' + Math.round(r.right) + ' ' + (el.textContent || '').slice(0, 60));
    }
    return {viewport: vw, page: document.documentElement.scrollWidth, sticking_out: out};
  }
  const closed = measure();
  const details = [...document.querySelectorAll('details')];
  details.forEach(d => { d.open = true; });
  const opened = measure();
  const scrolling = [...document.querySelectorAll('.scroll')].filter(
    s => s.scrollWidth > s.clientWidth + 0.5).length;
  details.forEach(d => { d.open = false; });
  return {closed, opened, scrolling_tables: scrolling, details: details.length,
          inner_width: window.innerWidth};
})()"""


def chromium() -> str | None:
    """The chromium executable, or None."""
    return shutil.which("chromium") or shutil.which("chromium-browser")


class _Browser:
    """One headless chromium and its DevTools pipe."""

    def __init__(self, profile: Path) -> None:
        exe = chromium()
        assert exe is not None
        cmd_r, self._cmd_w = os.pipe()
        self._res_r, res_w = os.pipe()

        def wire() -> None:  # in the child: the pipe ends become fds 3 and 4
            a, b = os.dup(cmd_r), os.dup(res_w)
            os.dup2(a, 3)
            os.dup2(b, 4)

        self.proc = subprocess.Popen(
            [exe, *FLAGS, f"--user-data-dir={profile}", "about:blank"],
            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
            pass_fds=(3, 4), preexec_fn=wire)
        os.close(cmd_r)
        os.close(res_w)
        self._buf = b""
        self._id = 0
        self.events: list[dict[str, Any]] = []

    def send(self, method: str, params: dict[str, Any] | None = None,
             session: str | None = None, timeout: float = 60.0) -> dict[str, Any]:
        self._id += 1
        msg: dict[str, Any] = {"id": self._id, "method": method, "params": params or {}}
        if session:
            msg["sessionId"] = session
        os.write(self._cmd_w, json.dumps(msg).encode() + b"\0")
        while True:
            reply = self._read(timeout)
            if reply.get("id") == self._id:
                if "error" in reply:
                    raise AssertionError(f"chromium: {method}: {reply['error']}")
                return dict(reply.get("result", {}))
            self.events.append(reply)

    def wait_event(self, method: str, timeout: float = 60.0) -> None:
        while not any(e.get("method") == method for e in self.events):
            self.events.append(self._read(timeout))

    def _read(self, timeout: float) -> dict[str, Any]:
        deadline = time.monotonic() + timeout
        while b"\0" not in self._buf:
            if time.monotonic() > deadline or self.proc.poll() is not None:
                raise AssertionError("chromium did not answer on its DevTools pipe")
            chunk = os.read(self._res_r, 1 << 16)
            if not chunk:
                raise AssertionError("chromium closed its DevTools pipe")
            self._buf += chunk
        raw, self._buf = self._buf.split(b"\0", 1)
        return dict(json.loads(raw))

    def close(self) -> None:
        with contextlib.suppress(AssertionError, OSError):
            self.send("Browser.close", timeout=10)
        try:
            self.proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        os.close(self._cmd_w)
        os.close(self._res_r)


def _open(browser: _Browser, page: Path, width: int, height: int) -> str:
    targets = browser.send("Target.getTargets")["targetInfos"]
    target = next(t["targetId"] for t in targets if t["type"] == "page")
    session = browser.send("Target.attachToTarget", {"targetId": target, "flatten": True})[
        "sessionId"]
    mobile = width < 800
    browser.send("Emulation.setDeviceMetricsOverride", {
        "width": width, "height": height, "deviceScaleFactor": 3 if mobile else 1,
        "mobile": mobile}, session)
    browser.send("Page.enable", {}, session)
    browser.events.clear()
    browser.send("Page.navigate", {"url": page.resolve().as_uri()}, session)
    browser.wait_event("Page.loadEventFired")
    return str(session)


def measure(page: Path, width: int, height: int = 900,
            screenshot: Path | None = None) -> dict[str, Any]:
    """Load ``page`` at ``width`` x ``height`` CSS px and return :data:`MEASURE_JS`'s widths;
    with ``screenshot``, also save a PNG of the top of the page (to look at)."""
    with tempfile.TemporaryDirectory() as tmp:
        browser = _Browser(Path(tmp) / "profile")
        try:
            session = _open(browser, page, width, height)
            result = browser.send("Runtime.evaluate", {"expression": MEASURE_JS,
                                                       "returnByValue": True}, session)
            if screenshot is not None:
                shot = browser.send("Page.captureScreenshot", {"format": "png"}, session)
                screenshot.write_bytes(base64.b64decode(shot["data"]))
        finally:
            browser.close()
    value = result.get("result", {}).get("value")
    if not isinstance(value, dict):
        raise AssertionError(f"the measuring script failed: {result}")
    return value
