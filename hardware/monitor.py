"""The live monitor page of a rig: a local Bokeh server app over a running :class:`LoopRunner`.

:class:`Monitor` runs a :class:`~cablekit.hardware.LoopRunner` in its own
thread and serves a page (:func:`make_server`, a Bokeh server on loopback
by default) with live plots of every cable's travel, speed, current and
tension, a table of the drives, the loop's statistics (period p50/p99 over
the last seconds, overruns, missed feedback), each bus' computed load, and
Start / Stop / E-STOP buttons.

The loop and the page share one thing, a :class:`SampleRing`: the runner
writes each cycle's sample into it (a few array copies under a lock held
for microseconds, :class:`~cablekit.hardware.runner.SampleSink`); the
page's periodic callback (every ``update_ms``, 200 ms) copies the rows it
has not seen, decimates them to ``plot_rate`` (25 Hz) and streams them with
``ColumnDataSource.stream`` (keeping ``plot_seconds`` of history); the
drive table and the statistics are refreshed every second. The
page's callbacks never touch a bus, except E-STOP: it calls
:meth:`LoopRunner.estop`, which sends the zeros from the server's thread at
once (under the loop's send lock, so no later command can follow them).

Only who has the page's URL can open it or press its buttons: the server
makes a random token when it starts and refuses (HTTP 403) the page and
its websocket without it (:mod:`cablekit.hardware.page_auth`, Jupyter's
scheme); :attr:`PageServer.url` is the page's URL with it,
``http://127.0.0.1:PORT/monitor?token=...``. An address that is not
loopback is warned about.

Everything the page loads comes from the local server (Bokeh's JavaScript
is served from its ``/static`` route); nothing is fetched from the
internet. Start begins a run of ``run_for`` seconds (the first run homes
the drives; later runs keep that home); Stop ends it normally; E-STOP ends
it with every drive at zero within the period. After any end the emulated
drives are stepped once so they apply the zeros (real drives apply them on
receipt).
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cablekit.control.measurements import Measurements
from cablekit.errors import CablekitError, HardwareError
from cablekit.hardware.emulator import EmulatedGroup
from cablekit.hardware.rig import Rig
from cablekit.hardware.runner import Controller, LoopRunner, RunResult

if TYPE_CHECKING:
    from bokeh.document import Document
    from bokeh.server.server import Server
    from tornado.ioloop import IOLoop

__all__ = [
    "Monitor",
    "MonitorState",
    "PageServer",
    "SampleRing",
    "Samples",
    "check_address",
    "make_server",
]

#: Per-cable quantities the ring holds, in its column order.
RING_QUANTITIES = ("travel", "speed", "current", "command", "tension")
TABLE_PERIOD = 1.0  #: [s] the drive table and the statistics are refreshed this often
STATS_WINDOW = 2.0  #: [s] the page's period statistics cover the last this many seconds
INSTALL_HINT = "the monitor page needs Bokeh: pip install 'bokeh==3.9.2'"
PAGE_PATH = "/monitor"  #: the page's path on the server
VALID_ADDRESS = "an address of this machine (127.0.0.1 by default; 0.0.0.0: every interface)"
#: The warning (logger ``cablekit.hardware.monitor``) when the server listens beyond loopback.
NOT_LOOPBACK = (
    "the monitor listens on %s, which is not loopback: whoever can reach port %d of this "
    "machine and learns the token can drive the rig (plain HTTP carries the token unencrypted)"
)
logger = logging.getLogger("cablekit.hardware.monitor")


class Samples(NamedTuple):
    """Rows of a :class:`SampleRing`, oldest first.

    Attributes:
        seq: Sequence number after the last row (pass it to the next :meth:`SampleRing.since`).
        cycle: Cycle numbers [-], shape ``(rows,)``.
        t: Cycle starts since the run's start [s], shape ``(rows,)``.
        values: ``(rows, quantity, cable)``: travel [m], speed [m/s],
            current [A], command [A], tension [N] (:data:`RING_QUANTITIES`).
    """

    seq: int
    cycle: NDArray[np.int64]
    t: NDArray[np.float64]
    values: NDArray[np.float64]


class SampleRing:
    """The last ``capacity`` cycles of a run, written by the loop, read from any thread.

    Args:
        cables: Number of cables.
        capacity: Rows kept [-] (>= 2).
    """

    def __init__(self, cables: int, capacity: int = 8192) -> None:
        if capacity < 2 or cables < 1:
            raise HardwareError(
                f"SampleRing(cables={cables}, capacity={capacity}); valid: cables >= 1, "
                "capacity >= 2"
            )
        self.capacity = int(capacity)
        self._cycle = np.zeros(self.capacity, dtype=np.int64)
        self._t = np.zeros(self.capacity)
        self._values = np.zeros((self.capacity, len(RING_QUANTITIES), cables))
        self._count = 0
        self._run = 0
        self._lock = threading.Lock()
        self.latest: Measurements | None = None  #: the newest measurements

    @property
    def count(self) -> int:
        """Rows written since the ring was made [-]."""
        return self._count

    def write(
        self, cycle: int, t: float, measurements: Measurements, sent: NDArray[np.float64]
    ) -> None:
        """Append one cycle (the :class:`~cablekit.hardware.runner.SampleSink` call)."""
        with self._lock:
            k = self._count % self.capacity
            self._cycle[k] = cycle
            self._t[k] = t
            row = self._values[k]
            row[0] = measurements.travel
            row[1] = measurements.speed
            row[2] = measurements.current
            row[3] = sent
            row[4] = measurements.tension
            self._count += 1
            self.latest = measurements

    def since(self, seq: int) -> Samples:
        """The rows written after ``seq`` (those still held), and the new ``seq``."""
        with self._lock:
            count = self._count
            first = max(seq, count - self.capacity)
            index = np.arange(first, count) % self.capacity
            return Samples(count, self._cycle[index], self._t[index], self._values[index].copy())


class MonitorState(NamedTuple):
    """What the page shows beside the plots (a snapshot, read from any thread).

    Attributes:
        status: ``idle``, ``running`` or the last run's :class:`RunStatus` value.
        cycles: Cycles of the current or last run [-].
        overruns: Its overruns so far [-].
        fault: The last run's fault message, or ``None``.
        estop_latency: The last run's e-stop latency [s], or ``None``.
        result: The last run's :class:`RunResult`, or ``None``.
    """

    status: str
    cycles: int
    overruns: int
    fault: str | None
    estop_latency: float | None
    result: RunResult | None


class Monitor:
    """A rig, its controller and the loop thread the page starts, stops and e-stops.

    Args:
        rig: An open rig (its sensor pollers ready).
        controller: ``(t [s], measurements) -> currents [A]`` (see :class:`Controller`).
        rate_hz: Loop rate [Hz].
        run_for: Longest run Start begins [s].
        capacity: Rows of the :class:`SampleRing` [-].
        runner_options: Keyword arguments of every :class:`LoopRunner`
            (``telemetry``, ``disable_gc``); ``sinks``, ``home`` and
            ``handle_signals`` are the monitor's.
    """

    def __init__(
        self,
        rig: Rig,
        controller: Controller | Callable[[float, Measurements], ArrayLike],
        rate_hz: float = 500.0,
        *,
        run_for: float = 3600.0,
        capacity: int = 8192,
        runner_options: dict[str, Any] | None = None,
    ) -> None:
        if not (math.isfinite(run_for) and run_for > 0):
            raise HardwareError(f"run_for = {run_for!r} s; valid: finite and > 0")
        self.rig = rig
        self.controller = controller
        self.rate_hz = float(rate_hz)
        self.run_for = float(run_for)
        self.ring = SampleRing(len(rig.cables), capacity)
        self.runner_options = dict(runner_options or {})
        self.runner: LoopRunner | None = None
        self.result: RunResult | None = None
        self.error: BaseException | None = None  #: what ended the last run if not a RunResult
        self.estop_requested_at: float | None = None  #: perf_counter of the last e-stop request
        self._thread: threading.Thread | None = None
        self._homed = False
        self._lock = threading.Lock()
        LoopRunner(rig, controller, rate_hz)  # validate the rate now

    @property
    def running(self) -> bool:
        """A run is under way."""
        return self._thread is not None and self._thread.is_alive()

    def start(self) -> bool:
        """Begin a run in the loop thread; ``False`` if one is under way (any thread)."""
        with self._lock:
            if self.running:
                return False
            self.runner = LoopRunner(
                self.rig,
                self.controller,
                self.rate_hz,
                **self.runner_options,
                sinks=(self.ring,),
                home=not self._homed,
                handle_signals=False,
            )
            self._homed = True
            self.result = self.error = None
            self._thread = threading.Thread(
                target=self._run, args=(self.runner,), name="cablekit-loop", daemon=True
            )
            self._thread.start()
            return True

    def _run(self, runner: LoopRunner) -> None:
        try:
            self.result = runner.run(self.run_for)
        except BaseException as exc:  # the runner has zeroed the drives; the page shows it
            self.error = exc
        finally:
            self._apply_zeros()

    def _apply_zeros(self) -> None:
        """Step the emulated drives once: they apply what was sent last (the zeros)."""
        for group in self.rig.groups.values():
            if isinstance(group, EmulatedGroup) and not group.closed:
                group.tick(0.0)

    def stop(self) -> None:
        """End the run normally at its next cycle (any thread)."""
        if self.runner is not None:
            self.runner.stop()

    def estop(self, reason: str = "monitor page") -> None:
        """Zero every drive now and end the run (any thread; also with no run under way)."""
        self.estop_requested_at = time.perf_counter()
        runner = self.runner
        if runner is not None and self.running:
            runner.estop(reason)
        else:
            self.rig.stop()
            self._apply_zeros()

    def join(self, timeout: float | None = None) -> RunResult | None:
        """Wait for the run to end; its result."""
        if self._thread is not None:
            self._thread.join(timeout)
        return self.result

    def close(self) -> None:
        """E-stop a run under way and wait for the loop thread (idempotent)."""
        if self.running:
            self.estop("monitor closed")
        self.join(5.0)

    def state(self) -> MonitorState:
        """A snapshot for the page."""
        runner, result = self.runner, self.result
        if self.running:
            status = "running"
        elif result is not None:
            status = result.status.value
        elif self.error is not None:
            status = f"error: {self.error!r}"
        else:
            status = "idle"
        return MonitorState(
            status,
            runner.cycles if runner is not None else 0,
            runner.overruns if runner is not None else 0,
            result.fault if result is not None else None,
            result.estop_latency if result is not None else None,
            result,
        )

    # -- the page --------------------------------------------------------------------

    def document(
        self,
        doc: Document,
        *,
        update_ms: int = 200,
        plot_rate: float = 25.0,
        plot_seconds: float = 10.0,
    ) -> None:
        """Build one browser session's page in ``doc`` (a Bokeh application handler).

        Args:
            doc: The session's document.
            update_ms: Page update period [ms].
            plot_rate: Samples per second the plots receive [Hz] (the loop's are decimated).
            plot_seconds: History the plots keep [s].
        """
        _Page(self, doc, update_ms, plot_rate, plot_seconds)


class _Page:
    """One session's figures, sources and callbacks."""

    def __init__(
        self, monitor: Monitor, doc: Document, update_ms: int, plot_rate: float, seconds: float
    ) -> None:
        from bokeh.layouts import column, row
        from bokeh.models import Div

        self.monitor = monitor
        rig = monitor.rig
        self.cables = rig.cables
        self.step = max(1, int(round(monitor.rate_hz / plot_rate)))
        self.rollover = max(2, int(seconds * plot_rate))
        self.seq = monitor.ring.count
        self.next_cycle = 0
        self.updates = 0
        self.table_every = max(1, int(round(TABLE_PERIOD * 1e3 / update_ms)))
        plots = self._plots()
        bus = _bus_load_figure(rig, monitor.rate_hz)
        table = self._drive_table()
        self.stats = Div(text="", width=360, name="stats")
        buttons = _buttons(monitor)
        title = Div(text=f"<h2>cablekit rig monitor: {rig.name}, {len(self.cables)} cables</h2>")
        doc.add_root(
            column(
                row(title, *buttons),
                row(*plots[:2]),
                row(*plots[2:]),
                row(table, column(self.stats, bus)),
            )
        )
        doc.title = f"cablekit monitor: {rig.name}"
        self.update()
        doc.add_periodic_callback(self.update, update_ms)

    def _plots(self) -> list[Any]:
        """The four time plots (travel, speed, current, tension), one line per cable."""
        from bokeh.models import ColumnDataSource
        from bokeh.palettes import Category20
        from bokeh.plotting import figure

        columns: dict[str, list[float]] = {"t": []}
        for q in ("x", "v", "i", "f"):
            for k in range(len(self.cables)):
                columns[f"{q}{k}"] = []
        self.source = ColumnDataSource(columns, name="samples")
        colors = (Category20[20] * 2)[: len(self.cables)]
        plots = []
        for q, title, unit in (
            ("x", "cable travel", "mm"),
            ("v", "cable speed", "mm/s"),
            ("i", "drive current", "A"),
            ("f", "cable tension", "N"),
        ):
            fig = figure(
                title=f"{title} [{unit}]",
                height=260,
                width=560,
                x_axis_label="t [s]",
                tools="pan,box_zoom,reset",
                output_backend="canvas",
                name=f"plot-{q}",
            )
            for k, cable in enumerate(self.cables):
                fig.line("t", f"{q}{k}", source=self.source, color=colors[k], legend_label=cable)
            fig.legend.visible = q == "x"
            fig.legend.label_text_font_size = "7pt"
            fig.legend.spacing = 0
            fig.legend.padding = 2
            plots.append(fig)
        return plots

    def _drive_table(self) -> Any:
        """The table of the drives (its source is :attr:`table`, refreshed by :meth:`update`)."""
        from bokeh.models import ColumnDataSource, DataTable, TableColumn

        self.table = ColumnDataSource(self._drive_rows(), name="drives")
        return DataTable(
            source=self.table,
            columns=[
                TableColumn(field=f, title=t)
                for f, t in (
                    ("cable", "cable"),
                    ("bus", "bus"),
                    ("esc", "ESC"),
                    ("current", "current [A]"),
                    ("command", "command [A]"),
                    ("tension", "tension [N]"),
                    ("age", "tension age [ms]"),
                    ("state", "state"),
                )
            ],
            width=720,
            height=330,
            index_position=None,
            name="drive-table",
        )

    def _drive_rows(self) -> dict[str, list[Any]]:
        rig, monitor = self.monitor.rig, self.monitor
        latest = monitor.ring.latest
        state = monitor.state()
        fault_cables = set(state.result.fault_cables) if state.result is not None else set()
        n = len(self.cables)
        nan = [math.nan] * n
        command = nan
        if latest is not None and monitor.ring.count:
            command = list(monitor.ring.since(monitor.ring.count - 1).values[-1, 3])
        return {
            "cable": list(self.cables),
            "bus": [rig.drives[c].bus for c in self.cables],
            "esc": [rig.drives[c].esc for c in self.cables],
            "current": nan if latest is None else _rounded(latest.current, 3),
            "command": _rounded(command, 3),
            "tension": nan if latest is None else _rounded(latest.tension, 2),
            "age": nan if latest is None else _rounded(np.asarray(latest.tension_age) * 1e3, 1),
            "state": ["FAULT" if c in fault_cables else state.status.upper() for c in self.cables],
        }

    def update(self) -> None:
        """Stream the new rows, refresh the table and the statistics (the periodic callback)."""
        samples = self.monitor.ring.since(self.seq)
        self.seq = samples.seq
        if samples.t.size:
            if samples.cycle[0] < self.next_cycle:  # a new run: its cycles start at 0
                self.next_cycle = 0
            keep = samples.cycle % self.step == 0
            values = samples.values[keep]
            if values.size:
                scale = {"x": (0, 1e3), "v": (1, 1e3), "i": (2, 1.0), "f": (4, 1.0)}
                new: dict[str, Any] = {"t": samples.t[keep]}
                for q, (index, factor) in scale.items():
                    block = np.ascontiguousarray((values[:, index, :] * factor).T)
                    for k in range(len(self.cables)):
                        new[f"{q}{k}"] = block[k]
                self.source.stream(new, rollover=self.rollover)
            self.next_cycle = int(samples.cycle[-1]) + 1
        if self.updates % self.table_every == 0:  # the browser redraws a table slowly
            self.table.data = self._drive_rows()
            self.stats.text = self._stats_html()
        self.updates += 1

    def _stats_html(self) -> str:
        monitor = self.monitor
        state = monitor.state()
        recent = monitor.ring.since(
            max(0, monitor.ring.count - int(STATS_WINDOW * monitor.rate_hz) - 1)
        )
        contiguous = np.diff(recent.cycle) == 1
        periods = np.diff(recent.t)[contiguous] * 1e3
        if periods.size and state.status == "running":
            p50, p99 = np.percentile(periods, [50, 99])
            timing = f"period p50 {p50:.3f} ms, p99 {p99:.3f} ms (last {STATS_WINDOW:g} s)"
        else:
            timing = "period: no run"
        result = state.result
        lines = [
            f"<b>loop</b> {monitor.rate_hz:g} Hz: <b id='status'>{state.status}</b>",
            f"cycles {state.cycles}, overruns {state.overruns}",
            timing,
        ]
        if result is not None:
            lines.append(
                f"last run: p50 {result.period_p50 * 1e3:.3f} ms, p99 "
                f"{result.period_p99 * 1e3:.3f} ms, missed feedback {result.missed_feedback}"
            )
        if state.estop_latency is not None:
            lines.append(f"e-stop: zero on every bus {state.estop_latency * 1e3:.3f} ms after it")
        if state.fault:
            lines.append(f"<span style='color:#b2182b'>fault: {_escape(state.fault)}</span>")
        return "<br>".join(lines)


def _bus_load_figure(rig: Rig, rate_hz: float) -> Any:
    """Each CAN bus' computed load at ``rate_hz``, nominal and worst case [%]."""
    from bokeh.models import ColumnDataSource
    from bokeh.plotting import figure

    buses = list(rig.bus_loads)
    loads = ColumnDataSource(
        {
            "bus": buses,
            "nominal": [100 * rig.bus_loads[b].nominal for b in buses],
            "worst": [100 * rig.bus_loads[b].worst_case for b in buses],
        }
    )
    bus = figure(
        title=f"CAN bus load at {rate_hz:g} Hz [%] (computed)",
        x_range=buses,
        y_range=(0, 110),
        height=260,
        width=360,
        tools="",
        toolbar_location=None,
        name="bus-load",
    )
    bus.vbar(
        x="bus",
        top="worst",
        width=0.6,
        source=loads,
        color="#f4a582",
        legend_label="worst case",
    )
    bus.vbar(
        x="bus", top="nominal", width=0.6, source=loads, color="#2166ac", legend_label="nominal"
    )
    bus.legend.location = "bottom_right"
    return bus


def _buttons(monitor: Monitor) -> list[Any]:
    """Start, Stop and E-STOP, wired to ``monitor``."""
    from bokeh.models import Button

    start = Button(label="Start", button_type="success", width=110, name="start")
    stop = Button(label="Stop", button_type="warning", width=110, name="stop")
    estop = Button(label="E-STOP", button_type="danger", width=110, name="estop")
    start.on_click(lambda: monitor.start())
    stop.on_click(monitor.stop)
    estop.on_click(lambda: monitor.estop("monitor page"))
    return [start, stop, estop]


def _rounded(values: Sequence[float] | NDArray[np.float64], digits: int) -> list[float]:
    return [round(float(v), digits) for v in values]


def _escape(text: str) -> str:
    import html

    return html.escape(text)


def check_address(address: str, name: str = "address") -> bool:
    """Check that ``address`` is one of this machine's (a server can listen on it); loopback?

    Args:
        address: An IP address or a host name.
        name: What messages call it (``--address`` on the command line).

    Returns:
        Every address it resolves to is a loopback one.

    Raises:
        CablekitError: ``address`` is empty, does not resolve, or is not an
            address of this machine (exit code 2).
    """
    import ipaddress
    import socket

    if not address:
        raise CablekitError(f"{name} {address!r} is not valid; valid: {VALID_ADDRESS}")
    try:
        found = socket.getaddrinfo(address, None, type=socket.SOCK_STREAM)
    except (OSError, UnicodeError) as exc:
        raise CablekitError(
            f"{name} {address!r} does not resolve ({exc}); valid: {VALID_ADDRESS}"
        ) from None
    bound: list[str] = []
    refused: list[str] = []
    for family, kind, _, _, sockaddr in found:
        try:
            with socket.socket(family, kind) as sock:
                sock.bind((sockaddr[0], 0, *sockaddr[2:]))
            bound.append(str(sockaddr[0]))
        except OSError as exc:  # another machine's address
            refused.append(f"{sockaddr[0]}: {exc.strerror or exc}")
    if not bound:
        raise CablekitError(
            f"{name} {address!r} is not an address of this machine ({'; '.join(refused)}); "
            f"valid: {VALID_ADDRESS}"
        )
    return all(ipaddress.ip_address(host.split("%")[0]).is_loopback for host in bound)


def _host(address: str) -> str:
    """``address`` as the host part of a URL (an IPv6 address in brackets)."""
    return f"[{address}]" if ":" in address else address


def _free_port(address: str) -> int:
    import socket

    with socket.socket(socket.AF_INET6 if ":" in address else socket.AF_INET) as sock:
        sock.bind((address, 0))
        return int(sock.getsockname()[1])


class PageServer(NamedTuple):
    """A started monitor server, its per-run token and the page's URL.

    Attributes:
        server: The Bokeh server (``server.port``, ``server.stop()``; run its ``io_loop``).
        token: The page token (:func:`~cablekit.hardware.page_auth.new_token`).
        url: The page's URL with the token, ``http://127.0.0.1:PORT/monitor?token=...``.
    """

    server: Server
    token: str
    url: str


def make_server(
    monitor: Monitor,
    port: int = 5006,
    address: str = "127.0.0.1",
    io_loop: IOLoop | None = None,
    *,
    token: str | None = None,
    **page_options: Any,
) -> PageServer:
    """A Bokeh server with the monitor page at ``/monitor`` (started; run its ``io_loop``).

    The page and its websocket refuse every request without ``token``
    (HTTP 403; :mod:`cablekit.hardware.page_auth`), so only who has the URL
    of :attr:`PageServer.url` can see the page or press its buttons. An
    ``address`` that is not loopback is logged as a warning (logger
    ``cablekit.hardware.monitor``): the page can drive the rig, and plain
    HTTP carries the token unencrypted.

    Args:
        monitor: The monitor the page shows and controls.
        port: TCP port (0: any free one; read ``server.port``).
        address: Address to listen on (loopback by default: the page can e-stop the rig).
        io_loop: The Tornado loop to serve on (default: the current thread's).
        token: The page token (default: a new random one, :func:`secrets.token_urlsafe`).
        page_options: Keyword arguments of :meth:`Monitor.document`.

    Raises:
        HardwareError: Bokeh is not installed (with the install hint).
        CablekitError: ``address`` does not resolve, or ``address`` and ``port``
            cannot be listened on (not this machine's, taken, privileged; exit code 2).
    """
    try:
        from bokeh.application import Application
        from bokeh.application.handlers.function import FunctionHandler
        from bokeh.server.server import Server

        from cablekit.hardware.page_auth import (
            TOKEN_ARGUMENT,
            TokenAuth,
            new_secret_key,
            new_token,
        )
    except ImportError:
        raise HardwareError(INSTALL_HINT) from None

    if not 0 <= port <= 65535:
        raise CablekitError(f"port {port}; valid: 0..65535 (0: any free port)")
    loopback = check_address(address)
    token = new_token() if token is None else token
    secret_key = new_secret_key()

    def page(doc: Document) -> None:
        monitor.document(doc, **page_options)

    try:
        if port == 0:
            port = _free_port(address)
        # only pages from this server may open its websocket (another site open in the same
        # browser must not reach the buttons); the token keeps out every other client
        hosts = sorted({f"{_host(host)}:{port}" for host in ("127.0.0.1", "localhost", address)})
        server = Server(
            {PAGE_PATH: Application(FunctionHandler(page))},
            port=port,
            address=address,
            io_loop=io_loop,
            allow_websocket_origin=hosts,
            num_procs=1,
            auth_provider=TokenAuth(token, secret_key),
            secret_key=secret_key,
            sign_sessions=True,
        )
    except OSError as exc:
        raise CablekitError(
            f"cannot serve the monitor on {address}:{port}: {exc.strerror or exc}; valid: "
            f"{VALID_ADDRESS}, and a free port (0: any free one)"
        ) from None
    if not loopback:
        logger.warning(NOT_LOOPBACK, address, port)
    server.start()
    url = f"http://{_host(address)}:{server.port}{PAGE_PATH}?{TOKEN_ARGUMENT}={token}"
    return PageServer(server, token, url)
