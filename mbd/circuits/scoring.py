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

from typing import Collection, Sequence

__all__ = ["utility", "m_utl", "normalised_m_utl"]


def utility(d: Collection[str], t: Collection[str], gates: int) -> float:
    """The utility of diagnosis ``d`` against truth diagnosis ``t``."""
    ds, ts = set(d), set(t)
    n, n_ = len(ds - ts), len(ts - ds)
    big_n = len(ds)
    big_n_ = gates - big_n
    return 1.0 - n * (big_n + 1) / (gates * (n + 1)) - n_ * (big_n_ + 1) / (gates * (n_ + 1))


def m_utl(answer: Sequence[Collection[str]], truth: Sequence[Collection[str]], gates: int) -> float:
    """Mean utility over all pairs; an empty answer counts as the empty diagnosis."""
    answer = list(answer) or [frozenset()]
    if not truth:
        raise ValueError("the truth needs at least one diagnosis")
    total = sum(utility(d, t, gates) for d in answer for t in truth)
    return total / (len(answer) * len(truth))


def normalised_m_utl(answer: Sequence[Collection[str]], truth: Sequence[Collection[str]],
                     gates: int) -> float:
    """m_utl of the answer divided by m_utl of the truth against itself (1.0 = exact)."""
    return m_utl(answer, truth, gates) / m_utl(truth, truth, gates)
