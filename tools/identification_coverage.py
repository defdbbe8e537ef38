"""Coverage of identify's 95 % intervals over seeded repeats (docs/identification.md, step 6).

The same emulated plant (default: the study's "default", TABLE1_CORRECTED with 2·10⁻⁴ rad of
encoder noise) is identified with N noise seeds; for each parameter the coverage is the
fraction of the repeats whose interval holds the true value, with a 95 % Wilson interval
for that fraction. Refused repeats are counted apart (they report no interval).

    python tools/identification_coverage.py [--plant NAME] [--n N] [--quick] [--markdown]
"""

from __future__ import annotations

import argparse
import math
import pathlib
import sys
import time

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))

from frictionlab import identify  # noqa: E402
from identification_study import PLANTS, plant_of, run  # noqa: E402


def wilson(k: int, n: int, z: float = 1.96) -> tuple:
    """The Wilson score interval of a binomial fraction k/n."""
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return centre - half, centre + half


def coverage(name: str, n: int, quick: bool) -> dict:
    """Coverage per parameter over the seeds 1..n of the plant ``name``."""
    plant, _ = plant_of(name)
    truth = {"J": plant.J, **{k: getattr(plant.friction, k) for k in identify.NAMES[1:]}}
    hits = dict.fromkeys(identify.NAMES, 0)
    done, refused, start = 0, 0, time.perf_counter()
    for seed in range(1, n + 1):
        res = run(name, quick=quick, seed=seed)
        if "refused" in res:
            refused += 1
            continue
        done += 1
        for k in identify.NAMES:
            lo, hi = res["ci95"][k]
            hits[k] += lo <= truth[k] <= hi
    return {"plant": name, "repeats": n, "identified": done, "refused": refused,
            "hits": hits, "seconds": time.perf_counter() - start}


def markdown(c: dict) -> str:
    lines = ["| parameter | coverage of the 95 % interval | 95 % interval of the coverage |",
             "|---|---|---|"]
    for k, hit in c["hits"].items():
        lo, hi = wilson(hit, c["identified"]) if c["identified"] else (math.nan, math.nan)
        lines.append(f"| {k} | {hit}/{c['identified']} = {hit / max(c['identified'], 1):.0%} | "
                     f"{lo:.0%}–{hi:.0%} |")
    total = sum(c["hits"].values())
    lines.append(f"| all seven | {total}/{7 * c['identified']} = "
                 f"{total / max(7 * c['identified'], 1):.0%} | |")
    return "\n".join(lines) + (f"\n\nPlant {c['plant']!r}, {c['repeats']} seeds: "
                               f"{c['identified']} identified, {c['refused']} refused; "
                               f"{c['seconds']:.0f} s of wall time.")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--plant", default="default", choices=sorted(PLANTS))
    parser.add_argument("--n", type=int, default=100, help="seeded repeats (default 100)")
    parser.add_argument("--quick", action="store_true", help="the quick procedure")
    parser.add_argument("--markdown", action="store_true", help="print the docs' table")
    args = parser.parse_args()
    c = coverage(args.plant, args.n, args.quick)
    print(markdown(c) if args.markdown else c)


if __name__ == "__main__":
    main()
