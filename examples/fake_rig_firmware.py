"""Play the rig's firmware on a pseudo-terminal, so SerialRig can be tried without hardware.

Run it, then connect from another terminal or notebook to the port it prints::

    python examples/fake_rig_firmware.py            # prints e.g. /dev/pts/7
    >>> from frictionlab.lab import setup
    >>> import frictionlab as fl
    >>> with setup(connected=True, port="/dev/pts/7") as rig:
    ...     r = rig.run(fl.SMC_OB(), duration=5.0)

The device side is :class:`frictionlab.lab.firmware.EmulatedDevice`: SimRig
physics answering protocol v1 (``examples/rig_protocol.md``) in lock-step.
POSIX only (it needs a pty). Ctrl-C stops it.
"""

import argparse
import time

import frictionlab as fl
from frictionlab.lab.firmware import EmulatedDevice


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--disturbance", type=float, default=0.0,
                        help="offset of the paper's load torque, N·m (0: no load)")
    args = parser.parse_args()
    from frictionlab.lab import SafetyLimits, SimRig

    load = fl.paper_disturbance(args.disturbance) if args.disturbance else fl.Signal()
    rig = SimRig(disturbance=load, safety=SafetyLimits(theta_max=float("inf"),
                                                        omega_max=float("inf")))
    with EmulatedDevice(rig) as device:
        print(device.port, flush=True)
        try:
            while True:
                time.sleep(0.5)
        except KeyboardInterrupt:
            pass


if __name__ == "__main__":
    main()
