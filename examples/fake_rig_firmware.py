"""Run the rig firmware, compiled for this machine, on a pty: SerialRig without hardware.

Run it from the source tree (it compiles ``firmware/`` with ``cc`` the first time), then
connect from another terminal or notebook to the port it prints::

    python examples/fake_rig_firmware.py            # prints e.g. /dev/pts/7
    >>> from frictionlab.lab import setup
    >>> import frictionlab as fl
    >>> with setup(connected=True, port="/dev/pts/7") as rig:
    ...     r = rig.run(fl.SMC_OB(), duration=5.0)

The device is :class:`frictionlab.lab.emulator.EmulatedDevice`: the firmware's C core
speaking protocol v2 (``docs/rig-protocol.md``) in real time, the package's plant closing
the loop. POSIX only (it needs a pty). Ctrl-C stops it.
"""

import argparse
import pathlib
import time

import frictionlab as fl
from frictionlab.lab import SafetyLimits, SimRig
from frictionlab.lab.emulator import EmulatedDevice, build


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--disturbance", type=float, default=0.0,
                        help="offset of the paper's load torque, N·m (0: no load)")
    args = parser.parse_args()
    load = fl.paper_disturbance(args.disturbance) if args.disturbance else fl.Signal()
    rig = SimRig(disturbance=load, safety=SafetyLimits(theta_max=float("inf"),
                                                        omega_max=float("inf")))
    executable = build(pathlib.Path(__file__).resolve().parents[1] / "firmware")
    with EmulatedDevice(executable, rig, lockstep=False, stretch=1.0) as device:
        print(device.port, flush=True)
        try:
            while device.process.poll() is None:
                time.sleep(0.5)
        except KeyboardInterrupt:
            pass


if __name__ == "__main__":
    main()
