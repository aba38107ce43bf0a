"""The DXC'26 synthetic-track score: normalised m_utl.

For a diagnosis d and a truth diagnosis t over a system of f gates, with
n = |d - t| false positives, N = |d|, n' = |t - d| false negatives and
N' = f - N, the utility is ``1 - n(N+1)/(f(n+1)) - n'(N'+1)/(f(n'+1))``
(Feldman, Provan and van Gemund's utility metric of DXC'09).  A diagnoser's
answer D (a set of diagnoses) scores the mean utility over all pairs
(d in D, t in T); the normalised score divides by the score of T against
itself, which is the ``normalizationFactor`` the scenario files carry (checked
in the tests), so the exact ambiguity group scores 1.0.
"""

from __future__ import annotations

import itertools
from collections import Counter
from math import comb
from typing import Collection, Sequence

__all__ = ["utility", "m_utl", "normalised_m_utl"]


def utility(d: Collection[str], t: Collection[str], gates: int) -> float:
    """The utility of diagnosis ``d`` against truth diagnosis ``t``."""
    ds, ts = set(d), set(t)
    n, n_ = len(ds - ts), len(ts - ds)
    big_n = len(ds)
    big_n_ = gates - big_n
    return 1.0 - n * (big_n + 1) / (gates * (n + 1)) - n_ * (big_n_ + 1) / (gates * (n_ + 1))


def _utility_of_sizes(a: int, b: int, common: int, gates: int) -> float:
    n, n_ = a - common, b - common
    return 1.0 - n * (a + 1) / (gates * (n + 1)) - n_ * (gates - a + 1) / (gates * (n_ + 1))


def _overlaps(left: list[frozenset[str]], right: list[frozenset[str]]) -> Counter[int]:
    """How many pairs (d, t) share exactly i gates, for same-size groups, by subset counting.

    M_j = sum over j-sets S of (#d containing S)(#t containing S) counts pairs
    weighted by C(|d & t|, j); binomial inversion gives the exact counts
    N_i = sum_j (-1)^(j-i) C(j, i) M_j in time linear in the groups (times 2^k),
    where the pairwise sum is quadratic (groups of 10^4 diagnoses occur).
    """
    k = min(len(left[0]), len(right[0]))
    moments = [len(left) * len(right)] + [0] * k
    for j in range(1, k + 1):
        count_left: Counter[tuple[str, ...]] = Counter()
        for d in left:
            count_left.update(itertools.combinations(sorted(d), j))
        total = 0
        for t in right:
            for subset in itertools.combinations(sorted(t), j):
                total += count_left.get(subset, 0)
        moments[j] = total
    out: Counter[int] = Counter()
    for i in range(k + 1):
        out[i] = sum((-1) ** (j - i) * comb(j, i) * moments[j] for j in range(i, k + 1))
    return out


def m_utl(answer: Sequence[Collection[str]], truth: Sequence[Collection[str]], gates: int) -> float:
    """Mean utility over all pairs; an empty answer counts as the empty diagnosis."""
    left = [frozenset(d) for d in answer] or [frozenset()]
    right = [frozenset(t) for t in truth]
    if not right:
        raise ValueError("the truth needs at least one diagnosis")
    by_size_left: dict[int, list[frozenset[str]]] = {}
    by_size_right: dict[int, list[frozenset[str]]] = {}
    for d in left:
        by_size_left.setdefault(len(d), []).append(d)
    for t in right:
        by_size_right.setdefault(len(t), []).append(t)
    total = 0.0
    for a, group_left in by_size_left.items():
        for b, group_right in by_size_right.items():
            if len(group_left) * len(group_right) <= 4096 or min(a, b) > 10:
                total += sum(utility(d, t, gates) for d in group_left for t in group_right)
                continue
            for common, count in _overlaps(group_left, group_right).items():
                if count:
                    total += count * _utility_of_sizes(a, b, common, gates)
    return total / (len(left) * len(right))


def normalised_m_utl(answer: Sequence[Collection[str]], truth: Sequence[Collection[str]], gates: int) -> float:
    """m_utl of the answer divided by m_utl of the truth against itself (1.0 = exact)."""
    return m_utl(answer, truth, gates) / m_utl(truth, truth, gates)
