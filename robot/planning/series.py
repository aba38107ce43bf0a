"""A static distance series in the manner of the seed's Table 5.1, and its truth-value changes.

Table 5.1 counts the undesired truth-value changes ``n`` of ``inReach`` over a
static series (735 measurements, mean 5,202 mm, σ 385 mm, range Δ 1,403 mm, at
17:00 with failing light) for hysteresis sizes 0, σ, Δ/3 and Δ/2: 61, 17, 11, 0.
The seed's series itself is not published, only its statistics and its plot
(Figure 5.5: slow swings with the light, not independent noise), so this module
makes a series with exactly those statistics: a first-order autoregressive
process (coefficient ``phi``, the slow swings), squashed by ``tanh`` so that its
range over its standard deviation is Δ/σ as in the table, then scaled to the
mean and σ.  The threshold is the series' mean, where a predicate without
hysteresis flips most.

``python -m mbd.robot.planning.series [--phi P] [--seeds N]`` prints the table.
"""

from __future__ import annotations

import argparse
import math
import random
import statistics
import sys
from dataclasses import dataclass

from mbd.observers.hysteresis import count_changes

__all__ = ["static_series", "TableRow", "table_row", "SEED_TABLE_5_1", "main"]

#: Table 5.1 of the seed: measurements, mean, σ, Δ (mm), and n for h = 0, σ, Δ/3, Δ/2.
SEED_TABLE_5_1 = {"count": 735, "mean": 5202.0, "sigma": 385.0, "delta": 1403.0, "changes": (61, 17, 11, 0)}


def _standardise(values: list[float]) -> list[float]:
    mean, sd = statistics.fmean(values), statistics.pstdev(values)
    return [(v - mean) / sd for v in values]


def static_series(
    count: int = 735,
    mean: float = 5202.0,
    sigma: float = 385.0,
    delta: float = 1403.0,
    phi: float = 0.95,
    seed: int = 0,
) -> list[float]:
    """``count`` measurements with exactly this mean, population σ and range ``delta``."""
    if not 0.0 <= phi < 1.0:
        raise ValueError("phi must be in [0, 1)")
    rng = random.Random(seed)
    x, raw = 0.0, []
    for _ in range(count):
        x = phi * x + math.sqrt(1.0 - phi * phi) * rng.gauss(0.0, 1.0)
        raw.append(x)
    z = _standardise(raw)
    target = delta / sigma

    def shaped(k: float) -> list[float]:
        return _standardise([math.tanh(k * v) / k for v in z]) if k > 0 else z

    if max(z) - min(z) < target:
        raise ValueError("the series is too short for that range; raise count or lower delta")
    low, high = 0.0, 10.0
    for _ in range(80):  # bisection on the squash: the range falls as k grows
        k = (low + high) / 2
        y = shaped(k)
        if max(y) - min(y) > target:
            low = k
        else:
            high = k
    return [mean + sigma * v for v in shaped((low + high) / 2)]


@dataclass(frozen=True)
class TableRow:
    count: int
    mean: float
    sigma: float
    delta: float
    changes: tuple[int, int, int, int]  # h = 0, σ, Δ/3, Δ/2


def table_row(series: list[float], threshold: float | None = None) -> TableRow:
    """The Table 5.1 row of a series (threshold: the series' mean unless given)."""
    mean, sigma = statistics.fmean(series), statistics.pstdev(series)
    delta = max(series) - min(series)
    th = mean if threshold is None else threshold
    sizes = (0.0, sigma, delta / 3, delta / 2)
    changes = tuple(count_changes(series, th, h) for h in sizes)
    return TableRow(len(series), mean, sigma, delta, (changes[0], changes[1], changes[2], changes[3]))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m mbd.robot.planning.series", description=__doc__.splitlines()[0])
    parser.add_argument("--phi", type=float, default=0.95, help="autoregressive coefficient (0: independent noise)")
    parser.add_argument("--seeds", type=int, default=20, help="how many series")
    args = parser.parse_args(argv)
    seed_row = SEED_TABLE_5_1
    print("series           #     mean   sigma   delta    n(h=0) n(h=sigma) n(h=delta/3) n(h=delta/2)")
    print(
        f"seed Table 5.1  {seed_row['count']}  {seed_row['mean']:.0f}  {seed_row['sigma']:.0f}  "
        f"{seed_row['delta']:.0f}    " + "  ".join(f"{n:>9d}" for n in seed_row["changes"])  # type: ignore[attr-defined]
    )
    rows = [table_row(static_series(phi=args.phi, seed=s)) for s in range(args.seeds)]
    for s, row in enumerate(rows):
        print(
            f"phi={args.phi} seed={s:<3d} {row.count}  {row.mean:.0f}  {row.sigma:.0f}  {row.delta:.0f}    "
            + "  ".join(f"{n:>9d}" for n in row.changes)
        )
    means = [statistics.fmean(r.changes[i] for r in rows) for i in range(4)]
    print(f"mean of {args.seeds} series                  " + "  ".join(f"{m:>9.1f}" for m in means))
    return 0


if __name__ == "__main__":
    sys.exit(main())
