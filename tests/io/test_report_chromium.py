"""report.html opens in headless Chromium without console errors.

Chromium (Debian packages ``chromium`` and ``chromium-driver``) is driven through its DevTools
protocol over a WebSocket, with a minimal client written on the standard library (no Selenium,
no new dependency). The page is loaded from a ``file://`` URL with the network off, and every
console entry of level error is collected: uncaught exceptions (``Runtime.exceptionThrown``),
``console.error``/``console.assert`` calls (``Runtime.consoleAPICalled``) and browser log entries
(``Log.entryAdded``: failed loads, CSP violations). A control page with a script error and a
missing image must be caught, so a silent detector cannot pass the test.

Skipped, with the reason, when ``/usr/bin/chromium`` is not installed.
"""

from __future__ import annotations

import base64
import json
import math
import os
import signal
import socket
import struct
import subprocess
import time
import urllib.parse
import urllib.request
from pathlib import Path

import pytest

import freefloat as ff
from freefloat.io.report import MARKER, write_report
from freefloat.models import planar_chain
from freefloat.planning import PointToPoint, Weights
from freefloat.plotting import animate, figures
from freefloat.verify import simulate

CHROMIUM = Path("/usr/bin/chromium")
FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--remote-debugging-port=0",
]
TIMEOUT = 30.0

pytestmark = pytest.mark.skipif(
    not CHROMIUM.exists(),
    reason="needs headless Chromium: apt-get install -y chromium chromium-driver",
)


class WebSocket:
    """Just enough of RFC 6455 for the DevTools protocol: text frames, client-side masking."""

    def __init__(self, url: str, timeout: float) -> None:
        parts = urllib.parse.urlsplit(url)
        self.sock = socket.create_connection((parts.hostname, parts.port), timeout=timeout)
        key = base64.b64encode(os.urandom(16)).decode()
        self.sock.sendall(
            (
                f"GET {parts.path} HTTP/1.1\r\nHost: {parts.hostname}:{parts.port}\r\n"
                "Upgrade: websocket\r\nConnection: Upgrade\r\n"
                f"Sec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n\r\n"
            ).encode()
        )
        self.buffer = b""
        while b"\r\n\r\n" not in self.buffer:
            self.buffer += self._read()
        head, self.buffer = self.buffer.split(b"\r\n\r\n", 1)
        assert b" 101 " in head.split(b"\r\n")[0], head

    def _read(self) -> bytes:
        chunk = self.sock.recv(65536)
        if not chunk:
            raise ConnectionError("DevTools closed the connection")
        return chunk

    def _exact(self, n: int) -> bytes:
        while len(self.buffer) < n:
            self.buffer += self._read()
        out, self.buffer = self.buffer[:n], self.buffer[n:]
        return out

    def _frame(self, opcode: int, payload: bytes) -> None:
        mask = os.urandom(4)
        n = len(payload)
        if n < 126:
            header = struct.pack("!BB", 0x80 | opcode, 0x80 | n)
        elif n < 1 << 16:
            header = struct.pack("!BBH", 0x80 | opcode, 0x80 | 126, n)
        else:
            header = struct.pack("!BBQ", 0x80 | opcode, 0x80 | 127, n)
        masked = bytes(b ^ mask[i % 4] for i, b in enumerate(payload))
        self.sock.sendall(header + mask + masked)

    def send(self, text: str) -> None:
        self._frame(0x1, text.encode())

    def recv(self) -> str:
        message = b""
        while True:
            first, second = self._exact(2)
            opcode, n = first & 0x0F, second & 0x7F
            if n == 126:
                (n,) = struct.unpack("!H", self._exact(2))
            elif n == 127:
                (n,) = struct.unpack("!Q", self._exact(8))
            mask = self._exact(4) if second & 0x80 else None
            payload = self._exact(n)
            if mask:
                payload = bytes(b ^ mask[i % 4] for i, b in enumerate(payload))
            if opcode == 0x9:  # ping
                self._frame(0xA, payload)
                continue
            if opcode == 0x8:
                raise ConnectionError("DevTools closed the WebSocket")
            message += payload
            if first & 0x80:
                return message.decode()

    def close(self) -> None:
        self.sock.close()


class Browser:
    """A headless Chromium we start, talk to over DevTools, and stop (by its process group)."""

    def __init__(self, profile: Path) -> None:
        self.process = subprocess.Popen(
            [str(CHROMIUM), *FLAGS, f"--user-data-dir={profile}", "about:blank"],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            start_new_session=True,
        )
        port_file = profile / "DevToolsActivePort"
        deadline = time.monotonic() + TIMEOUT
        while not (port_file.exists() and port_file.read_text().strip()):
            if time.monotonic() > deadline or self.process.poll() is not None:
                self.stop()
                raise RuntimeError("Chromium did not open its DevTools port")
            time.sleep(0.05)
        port = int(port_file.read_text().split()[0])
        pages: list = []
        while not pages:
            with urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=5) as r:
                pages = [t for t in json.load(r) if t.get("type") == "page"]
            if not pages:
                time.sleep(0.05)
        self.ws = WebSocket(pages[0]["webSocketDebuggerUrl"], TIMEOUT)
        self.next_id = 0
        self.events: list[dict] = []

    def call(self, method: str, **params) -> dict:
        self.next_id += 1
        self.ws.send(json.dumps({"id": self.next_id, "method": method, "params": params}))
        while True:
            message = json.loads(self.ws.recv())
            if message.get("id") == self.next_id:
                if "error" in message:
                    raise RuntimeError(f"{method}: {message['error']}")
                return message.get("result", {})
            self.events.append(message)

    def wait_for(self, event: str, timeout: float = TIMEOUT) -> None:
        deadline = time.monotonic() + timeout
        while not any(e.get("method") == event for e in self.events):
            if time.monotonic() > deadline:
                raise TimeoutError(event)
            self.events.append(json.loads(self.ws.recv()))

    def drain(self, seconds: float) -> None:
        """Collect the events that arrive in the next ``seconds`` (late console messages)."""
        self.ws.sock.settimeout(seconds)
        try:
            while True:
                self.events.append(json.loads(self.ws.recv()))
        except TimeoutError:
            pass
        finally:
            self.ws.sock.settimeout(TIMEOUT)

    def stop(self) -> None:
        if hasattr(self, "ws"):
            self.ws.close()
        if self.process.poll() is None:
            os.killpg(self.process.pid, signal.SIGTERM)
            try:
                self.process.wait(timeout=10)
            except subprocess.TimeoutExpired:
                os.killpg(self.process.pid, signal.SIGKILL)
                self.process.wait()


def open_page(path: Path, profile: Path) -> tuple[list[str], dict]:
    """Load ``path``; return its console errors and a few facts evaluated in the page."""
    browser = Browser(profile)
    try:
        browser.call("Runtime.enable")
        browser.call("Log.enable")
        browser.call("Page.enable")
        browser.call("Page.navigate", url=path.resolve().as_uri())
        browser.wait_for("Page.loadEventFired")
        browser.drain(0.5)
        facts = browser.call(
            "Runtime.evaluate",
            expression=(
                "JSON.stringify({generator: (document.querySelector('meta[name=generator]')"
                " || {}).content || null, images: document.images.length,"
                " decoded: Array.from(document.images).filter("
                "i => i.complete && i.naturalWidth > 0).length,"
                " title: document.title})"
            ),
            returnByValue=True,
        )
        browser.drain(0.2)
    finally:
        browser.stop()
    errors = []
    for event in browser.events:
        method, params = event.get("method"), event.get("params", {})
        if method == "Runtime.exceptionThrown":
            details = params.get("exceptionDetails", {})
            errors.append(
                f"exception: {details.get('exception', {}).get('description') or details}"
            )
        elif method == "Runtime.consoleAPICalled" and params.get("type") in ("error", "assert"):
            errors.append(f"console.{params['type']}: {params.get('args')}")
        elif method == "Log.entryAdded" and params.get("entry", {}).get("level") == "error":
            errors.append(f"log: {params['entry'].get('text')} {params['entry'].get('url', '')}")
    return errors, json.loads(facts["result"]["value"])


@pytest.fixture(scope="module")
def report(tmp_path_factory) -> Path:
    """A real report: the seed problem's figures, animation and a comparison table."""
    robot = planar_chain([40, 4, 3], [6.67, 3.33, 2.5], [0.5] * 3, [0.5] * 3, name="seed")
    task = PointToPoint(
        robot,
        q0=[math.pi / 14, math.pi / 19],
        qf=[math.pi / 3, 4 * math.pi / 5],
        weights=Weights(time=0.7, effort=0.1, base=2.0),
        rate_bounds=(-1, 1),
        torque_bounds=([-10, -8], [10, 8]),
    )
    result = ff.solve(task.problem(), ff.Mesh.uniform(4, 10))
    sim = simulate(result.solution)
    folder = tmp_path_factory.mktemp("report")
    figs = figures(result, task, sim, folder, tolerance=1e-3)
    gif = animate(result, task, folder / "animation.gif", frames=20)
    summary = {
        "status": result.status.value,
        "objective": result.objective,
        "mesh_iterations": len(result.history),
        "max_simulation_error": sim.max_error,
        "config": {"title": "<script>alert(1)</script>"},
    }
    table = [{"method": "hp-RPM", "time_s": result.wall_time, "nodes": 40}]
    return write_report(
        folder,
        summary,
        figs,
        animation=gif,
        tables={"Comparison": table},
        title="<script>alert(1)</script> seed",
    )


def test_report_opens_without_console_errors(report, tmp_path):
    errors, facts = open_page(report, tmp_path / "profile")
    assert errors == []
    assert facts["generator"] == MARKER
    assert facts["images"] == 7  # six figures and the animation
    assert facts["decoded"] == 7  # every data: URI is a valid image
    assert facts["title"] == "<script>alert(1)</script> seed"  # shown as text, not run


def test_detector_catches_a_broken_page(tmp_path):
    page = tmp_path / "broken.html"
    page.write_text(
        "<!DOCTYPE html><html><head><title>broken</title></head><body>"
        '<img src="missing.png"><script>console.error("boom"); undefined_function();</script>'
        "</body></html>"
    )
    errors, facts = open_page(page, tmp_path / "profile")
    assert any("undefined_function" in e for e in errors), errors
    assert any("console.error" in e and "boom" in e for e in errors), errors
    assert any("missing.png" in e for e in errors), errors
    assert facts["images"] == 1 and facts["decoded"] == 0
