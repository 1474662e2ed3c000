"""Tension loop: admittance step vs scipy per sample, batched filter, one loop sample, Modbus read.

Baselines run in the same process:

- admittance, one sample: ``Admittance.step`` (scalar recursion) against
  ``scipy.signal.lfilter`` called per sample with its state (``zi``), the
  obvious library way to run the same filter online;
- admittance, 10 000 samples: ``Admittance.filter`` (one ``lfilter`` call)
  against 10 000 ``step`` calls;
- one sample of :class:`TensionLoop` on the emulated rig (emulator step, CAN
  feedback over python-can's virtual bus, simulated sensor, admittance, PD,
  CAN command) against the bare CAN round trip (emulator step + feedback
  read + command) it contains;
- one Modbus RTU read of a tension sensor over loopback TCP (pymodbus
  server in a thread) for the budget of a 1 kHz loop.
"""

import asyncio
import math
import sys
import threading
from pathlib import Path

import numpy as np
import scipy.signal

from cablekit.control import Admittance
from cablekit.hardware import CableRig, ModbusTensionSensor, TensionInput, TensionLoop

sys.path.insert(0, str(Path(__file__).resolve().parent))
from timing import median_time  # noqa: E402

K = 2.8e4 / 0.54  # [N/m] arm8 m1_c0
MASS = K / 40.0**2


def admittance() -> Admittance:
    return Admittance(MASS, 2.0 * math.sqrt(K * MASS), 0.0, 1e-3)


def bench_step() -> None:
    adm = admittance()
    b, a = adm.coefficients
    zi = np.zeros(2)
    x = np.array([0.5])

    def scipy_step() -> None:
        nonlocal zi
        _, zi = scipy.signal.lfilter(b, a, x, zi=zi)

    ours = median_time(lambda: adm.step(0.5), number=2000)
    base = median_time(scipy_step, number=2000)
    print(
        f"admittance step: {ours * 1e6:.2f} us, lfilter per sample {base * 1e6:.2f} us "
        f"(x{base / ours:.1f})"
    )
    force = np.random.default_rng(0).normal(size=10_000)

    def loop() -> None:
        adm.reset()
        for f in force:
            adm.step(float(f))

    def batch() -> None:
        adm.reset()
        adm.filter(force)

    t_loop, t_batch = median_time(loop, repeat=5), median_time(batch, repeat=15)
    print(
        f"admittance 10 000 samples: filter {t_batch * 1e3:.3f} ms, step loop "
        f"{t_loop * 1e3:.2f} ms (x{t_loop / t_batch:.0f})"
    )


def bench_loop() -> None:
    with CableRig(K, slack=-4.0 / K, noise=0.03, resolution=0.01) as rig:
        loop = TensionLoop(rig.motors, rig.sensor, admittance())

        def sample() -> None:
            rig.tick()
            loop.update(TensionInput(4.0))

        def bare() -> None:
            rig.tick()
            rig.motors.read_feedback()
            rig.motors.send_currents([0.0])

        t_sample = median_time(sample, number=1000)
        t_bare = median_time(bare, number=1000)
    print(
        f"loop sample: {t_sample * 1e6:.1f} us, bare CAN round trip {t_bare * 1e6:.1f} us "
        f"(control adds {(t_sample - t_bare) * 1e6:.1f} us; 1 kHz budget 1000 us)"
    )


def bench_modbus() -> None:
    from pymodbus import FramerType
    from pymodbus.server import ModbusTcpServer
    from pymodbus.simulator import DataType, SimData, SimDevice

    loop = asyncio.new_event_loop()
    ready = threading.Event()
    holder = {}

    def run() -> None:
        asyncio.set_event_loop(loop)

        async def start() -> None:
            device = SimDevice(
                id=1, simdata=[SimData(0, values=[0, 400], datatype=DataType.REGISTERS)]
            )
            holder["server"] = ModbusTcpServer(
                device, framer=FramerType.RTU, address=("127.0.0.1", 0)
            )
            await holder["server"].serve_forever(background=True)
            ready.set()

        loop.run_until_complete(start())
        loop.run_forever()

    thread = threading.Thread(target=run)
    thread.start()
    ready.wait(5)
    server = holder["server"]
    port = server.transport.sockets[0].getsockname()[1]
    try:
        # The simulated register never changes, which the sensor's frozen-reading check
        # would refuse after 250 reads; the bench times the read, so it turns that check off.
        with ModbusTensionSensor.tcp("127.0.0.1", port, timeout=0.5, frozen_after=None) as sensor:
            t_read = median_time(sensor.read, number=200)
    finally:
        asyncio.run_coroutine_threadsafe(server.shutdown(), loop).result(5)
        loop.call_soon_threadsafe(loop.stop)
        thread.join(5)
        loop.close()
    line = 17 * 10 / 9600  # request 8 + reply 9 bytes, 10 bits each, 9600 baud
    print(
        f"Modbus RTU read over loopback TCP: {t_read * 1e6:.0f} us (software only; "
        f"the RS485 line at 9600 baud adds {line * 1e3:.1f} ms)"
    )


if __name__ == "__main__":
    bench_step()
    bench_loop()
    bench_modbus()
