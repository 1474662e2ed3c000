"""The live monitor page: the ring buffer, the page's server, and headless Chromium on it.

The browser test drives Debian's ``chromium`` over the DevTools protocol
(tornado's websocket client; the browser helper of ``tests/viz/test_browser.py``
finds or installs it, or skips saying why): it clicks Start, takes two
screenshots 1 s apart whose plot areas differ, clicks E-STOP and reads the
runner's result and the emulated drives.
"""

import asyncio
import base64
import importlib.util
import io
import json
import re
import subprocess
import sys
import threading
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from cablekit import HardwareError
from cablekit.hardware import HoldTension, Rig, RunStatus
from cablekit.hardware.monitor import Monitor, SampleRing, make_server
from cablekit.hardware.rig import Measurements

RATE = 500.0


def _browser_helpers():
    """``tests/viz/test_browser.py`` (its ``find_chromium``), imported once by path."""
    name = "cablekit_tests_viz_browser"
    if name not in sys.modules:
        path = Path(__file__).resolve().parents[1] / "viz" / "test_browser.py"
        spec = importlib.util.spec_from_file_location(name, path)
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        spec.loader.exec_module(module)
    return sys.modules[name]


def _measurements(n: int, value: float) -> Measurements:
    x = np.full(n, value)
    return Measurements(x, 2 * x, 3 * x, 4 * x, 0 * x, 0)


# -- the ring buffer --------------------------------------------------------------


def test_ring_returns_the_rows_not_seen_in_order() -> None:
    ring = SampleRing(3, capacity=4)
    for k in range(3):
        ring.write(k, k * 2e-3, _measurements(3, k), np.full(3, -k))
    first = ring.since(0)
    assert first.seq == 3 and first.cycle.tolist() == [0, 1, 2]
    assert first.values.shape == (3, 5, 3)
    assert first.values[2, :, 0].tolist() == [2.0, 4.0, 6.0, -2.0, 8.0]
    for k in range(3, 9):
        ring.write(k, k * 2e-3, _measurements(3, k), np.zeros(3))
    later = ring.since(first.seq)
    # the writer may be mid-way through the oldest slot: capacity - 1 rows at most
    assert later.seq == 9 and later.cycle.tolist() == [5, 6, 7, 8]
    assert ring.since(later.seq).t.size == 0


def test_ring_and_monitor_validate() -> None:
    with pytest.raises(HardwareError, match=r"SampleRing\(cables=3, capacity=1\); valid: "):
        SampleRing(3, capacity=1)


# -- the page and the loop thread -------------------------------------------------


class Served:
    """A rig, its monitor and the page's server on a thread of its own."""

    def __init__(self) -> None:
        from tornado.ioloop import IOLoop

        # the page is under test, not the sensors' timing on a shared machine: generous ages
        # (x10, 160 ms, was once exceeded by 6 ms while Chromium took both cores; x60: 0.96 s)
        self.rig = Rig.from_spec("arm8", rate_hz=RATE, sensor_timeout=0.1, sensor_age_margin=60)
        for poller in self.rig.pollers:
            poller.wait_ready(5.0)
        self.monitor = Monitor(self.rig, HoldTension(5.0), RATE, run_for=60.0)
        self.loop = IOLoop(make_current=False)
        ready = threading.Event()

        def serve() -> None:
            async def begin() -> None:
                self.server = make_server(self.monitor, port=0, io_loop=self.loop)
                ready.set()

            self.loop.run_sync(begin)
            self.loop.start()

        self.thread = threading.Thread(target=serve, daemon=True)
        self.thread.start()
        assert ready.wait(10.0)
        self.url = f"http://127.0.0.1:{self.server.port}/"

    def close(self) -> None:
        self.monitor.close()

        def stop() -> None:
            self.server.stop()
            self.loop.stop()

        self.loop.add_callback(stop)
        self.thread.join(5.0)
        self.rig.close()


@pytest.fixture
def served():
    s = Served()
    yield s
    s.close()


def _all_zero(rig: Rig) -> bool:
    return all(m.current == 0.0 for g in rig.groups.values() for m in g.emulator.motors.values())


def test_page_loads_nothing_from_the_internet(served) -> None:
    html = urllib.request.urlopen(served.url, timeout=10).read().decode()
    sources = re.findall(r"<script[^>]*\ssrc=\"([^\"]*)\"", html)
    assert sources and all(src.startswith("/static/js/bokeh") for src in sources), sources
    assert not re.search(r"(src|href)=\"(https?:)?//", html)
    script = sources[0]
    assert urllib.request.urlopen(served.url.rstrip("/") + script, timeout=10).status == 200


def test_start_stop_and_estop_without_a_page(served) -> None:
    monitor = served.monitor
    assert monitor.state().status == "idle"
    assert monitor.start() and not monitor.start()  # one run at a time
    time.sleep(0.3)
    assert monitor.state().status == "running" and monitor.ring.count > 50
    monitor.stop()
    result = monitor.join(5.0)
    assert result.status is RunStatus.STOPPED and _all_zero(served.rig)
    assert monitor.start()
    time.sleep(0.2)
    monitor.estop("test")
    result = monitor.join(5.0)
    assert result.status is RunStatus.ESTOP
    assert result.estop_latency is not None and result.estop_latency < 1.0 / RATE
    assert _all_zero(served.rig)
    assert monitor.state().status == "estop"


# -- headless Chromium --------------------------------------------------------------

_FIND = """(() => {
  const found = [];
  const walk = (root) => {
    for (const el of root.querySelectorAll('*')) {
      if (el.shadowRoot) walk(el.shadowRoot);
      if (%s) found.push(el.getBoundingClientRect());
    }
  };
  walk(document);
  return JSON.stringify(found.map(r => [r.left, r.top, r.width, r.height]));
})()"""


class DevTools:
    """The few DevTools-protocol calls the test makes, over tornado's websocket client."""

    def __init__(self, socket) -> None:
        self.socket = socket
        self.ids = iter(range(1, 10**6))

    @classmethod
    async def open(cls, chromium: str, url: str, profile: Path):
        from tornado.websocket import websocket_connect

        process = subprocess.Popen(
            [
                chromium, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
                "--no-first-run", "--disable-background-networking",
                "--disable-component-update", "--disable-sync", f"--user-data-dir={profile}",
                "--remote-debugging-port=0", "--remote-debugging-address=127.0.0.1",
                "--window-size=1400,1200", url,
            ],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )  # fmt: skip
        port_file = profile / "DevToolsActivePort"
        deadline = time.monotonic() + 60
        while not (port_file.is_file() and port_file.read_text().strip()):
            assert process.poll() is None and time.monotonic() < deadline, "chromium did not start"
            await asyncio.sleep(0.1)
        port = int(port_file.read_text().split()[0])
        while True:
            targets = json.loads(
                urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=10).read()
            )
            pages = [t for t in targets if t["type"] == "page" and t["url"].startswith(url)]
            if pages:
                break
            assert time.monotonic() < deadline, targets
            await asyncio.sleep(0.1)
        tools = cls(
            await websocket_connect(pages[0]["webSocketDebuggerUrl"], max_message_size=2**28)
        )
        tools.process = process
        return tools

    async def call(self, method: str, **params):
        ident = next(self.ids)
        await self.socket.write_message(
            json.dumps({"id": ident, "method": method, "params": params})
        )
        while True:
            message = json.loads(await self.socket.read_message())
            if message.get("id") == ident:
                assert "error" not in message, message
                return message["result"]

    async def evaluate(self, expression: str):
        result = await self.call("Runtime.evaluate", expression=expression, returnByValue=True)
        return result["result"].get("value")

    async def rects(self, condition: str) -> list[list[float]]:
        return json.loads(await self.evaluate(_FIND % condition))

    async def screenshot(self) -> np.ndarray:
        data = (await self.call("Page.captureScreenshot", format="png"))["data"]
        return np.asarray(Image.open(io.BytesIO(base64.b64decode(data))).convert("RGB"), float)

    async def click(self, rect: list[float]) -> None:
        x, y = rect[0] + rect[2] / 2, rect[1] + rect[3] / 2
        for kind in ("mousePressed", "mouseReleased"):
            await self.call(
                "Input.dispatchMouseEvent", type=kind, x=x, y=y, button="left", clickCount=1
            )

    def close(self) -> None:
        self.socket.close()
        self.process.terminate()
        self.process.wait(10)


def _button(label: str) -> str:
    return f"el.tagName === 'BUTTON' && el.textContent.trim() === '{label}'"


async def _drive_the_page(chromium: str, served: Served, profile: Path) -> dict:
    tools = await DevTools.open(chromium, served.url, profile)
    try:
        deadline = time.monotonic() + 60
        while len(await tools.rects("el.tagName === 'CANVAS' && el.width > 200")) < 5:
            assert time.monotonic() < deadline, "the page drew no plots"
            await asyncio.sleep(0.2)
        (start,) = await tools.rects(_button("Start"))
        await tools.click(start)
        while not served.monitor.running:
            assert time.monotonic() < deadline, "Start did not start the loop"
            await asyncio.sleep(0.05)
        await asyncio.sleep(1.5)  # history in the plots
        plots = await tools.rects("el.tagName === 'CANVAS' && el.width > 400")
        first = await tools.screenshot()
        await asyncio.sleep(1.0)
        second = await tools.screenshot()
        (estop,) = await tools.rects(_button("E-STOP"))
        clicked = time.perf_counter()
        await tools.click(estop)
        result = await asyncio.get_running_loop().run_in_executor(None, served.monitor.join, 10.0)
        return {
            "plots": plots,
            "first": first,
            "second": second,
            "clicked": clicked,
            "result": result,
        }
    finally:
        tools.close()


def test_page_in_headless_chromium_streams_and_estops(served, tmp_path: Path) -> None:
    chromium = _browser_helpers().find_chromium()
    seen = asyncio.run(_drive_the_page(chromium, served, tmp_path / "profile"))
    first, second = seen["first"], seen["second"]
    # the plot area: the box of the four figures' canvases (device pixels = CSS pixels here)
    boxes = np.array(seen["plots"])
    assert len(boxes) >= 4, boxes
    left, top = boxes[:, :2].min(axis=0).astype(int)
    right, bottom = (boxes[:, :2] + boxes[:, 2:]).max(axis=0).astype(int)
    area = (slice(top, bottom), slice(left, right))
    changed = (np.abs(second[area] - first[area]).sum(axis=2) > 40).mean()
    assert changed > 0.002, f"only {changed:.3%} of the plot area changed in 1 s"
    assert first[area].std() > 5.0  # lines drawn, not a blank canvas
    result = seen["result"]
    assert result is not None and result.status is RunStatus.ESTOP, result
    # One period is asserted where the request comes from code (above, and in the rig's
    # tests); here a browser shares the two cores with the loop and the server, and the
    # zero-current sends once took 2.4 ms at 500 Hz: the bound is five periods.
    assert result.estop_latency is not None and result.estop_latency < 5.0 / RATE
    assert _all_zero(served.rig)
    monitor = served.monitor
    click_to_request = monitor.estop_requested_at - seen["clicked"]
    print(
        f"e-stop: click -> request {click_to_request * 1e3:.2f} ms, request -> zero on both "
        f"buses {result.estop_latency * 1e3:.3f} ms; loop p99 {result.period_p99 * 1e3:.3f} ms, "
        f"{result.overruns} overruns in {result.cycles} cycles with the page open"
    )
    assert 0 < click_to_request < 2.0
