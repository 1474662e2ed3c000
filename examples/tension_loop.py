"""Hold a cable at 4 N with the admittance loop on the emulated C610, log it, step to 6 N.

The arm8 cable m1_c0 (k = EA/(l_drive + l)) is the plant, its motor the C610
emulator on a python-can virtual bus, the sensor simulated; on the real arm
swap in ``C610Group(can.Bus(interface="socketcan", channel="can0"), [1])`` and
``ModbusTensionSensor.serial("/dev/ttyUSB0")``.
"""

import math
import tempfile
from pathlib import Path

from cablekit.control import Admittance
from cablekit.hardware import CableRig, LoopStatus, TensionInput, TensionLoop
from cablekit.hardware.plant import arm8_cable_stiffness


def main() -> None:
    k = arm8_cable_stiffness("m1_c0")  # [N/m]
    mass = k / 40.0**2  # [kg]: critically damped at 40 rad/s with the cable
    admittance = Admittance(mass=mass, damping=2 * math.sqrt(k * mass), stiffness=0.0, dt=1e-3)
    with tempfile.TemporaryDirectory() as tmp:
        log = Path(tmp) / "tension_loop.csv"
        _run(k, admittance, log)
        header, *rows = log.read_text().splitlines()
        print(f"logged {len(rows)} samples to {log.name}: {header}")


def _run(k: float, admittance: Admittance, log: Path) -> None:
    with CableRig(k, slack=-4.0 / k, noise=0.03, resolution=0.01) as rig:
        with TensionLoop(rig.motors, rig.sensor, admittance, log=log) as loop:
            for n in range(600):
                rig.tick()  # the emulated drive steps 1 ms and sends its feedback
                out = loop.update(TensionInput(f_ref=4.0 if n < 200 else 6.0))  # [N]
                assert out.status is LoopStatus.WORKING, out.error
                if n % 100 == 99:
                    print(
                        f"t = {out.time:.3f} s: f_ref {out.f_ref:g} N, sensor {out.f_meas:.2f} N, "
                        f"true {rig.plant.tension:.3f} N, travel {out.travel * 1e6:+.2f} um, "
                        f"current {out.current:+.3f} A"
                    )


if __name__ == "__main__":
    main()
