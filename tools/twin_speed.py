"""Measure how much slower the Python twins are than the compiled kernels, and record it.

    python tools/twin_speed.py [--rounds 7]

Times the benchmark suite's single-run workload (``frictionlab.benchmarks``: a 20-s
closed loop, SMC + fixed observer) on the kernel and on the Python twin in interleaved
rounds, and writes the median ratio into ``frictionlab/_kernels/pure.py``, which the
pure-Python install carries to say how slow it is (``frictionlab info``). Run it with a
compiled install, from outside the checkout's root so that the installed package imports.
"""

from __future__ import annotations

import argparse
import datetime
import pathlib
import re
import statistics

from frictionlab.benchmarks import peers, suite

TARGET = pathlib.Path(__file__).resolve().parents[1] / "frictionlab" / "_kernels" / "pure.py"


def measure(rounds: int) -> float:
    kernel, twin = peers.KernelPeer(), peers.PythonTwinPeer()
    for p in (kernel, twin):
        p.prepare()
        p.run()                                     # warm-up, outside the timer
    ratios = []
    for _ in range(rounds):
        t_twin, _ = suite._timed(twin.run)
        t_kernel = statistics.median(suite._timed(kernel.run)[0] for _ in range(5))
        ratios.append(t_twin / t_kernel)
    return statistics.median(ratios)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=7)
    ratio = measure(parser.parse_args().rounds)
    text = TARGET.read_text(encoding="utf-8")
    text = re.sub(r"^TWIN_OVER_KERNEL = .*$", f"TWIN_OVER_KERNEL = {ratio:.1f}", text, flags=re.M)
    text = re.sub(r'^MEASURED = .*$', f'MEASURED = "{datetime.date.today().isoformat()}"', text,
                  flags=re.M)
    TARGET.write_text(text, encoding="utf-8")
    print(f"Python twin / kernel: {ratio:.1f} (written to {TARGET})")


if __name__ == "__main__":
    main()
