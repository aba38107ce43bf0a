"""Ambiguity groups in compact form: a disjoint union of products of alternatives.

A large ambiguity group is mostly made of interchangeable alternatives: in a
circuit, any gate of a dominator region that flips the region's root can
stand in for the root (see :meth:`mbd.circuits.parallel.FaultSimulator.expand`),
and faults with the same effect on every observation (equivalent faults, as
in fault collapsing: Abramovici, Breuer and Friedman, "Digital Systems Testing
and Testable Design", ch. 4) can stand in for each other.  A :class:`Product`
holds such a set of diagnoses as one choice per position: the diagnoses are
the sets made of one component from each choice.  A :class:`Group` is a list
of products that share no diagnosis, so its size is the sum of the products'
sizes, exact, and it is expanded only on demand.

Invariants, kept by every constructor here: the choices of a product are
pairwise disjoint and non-empty (so every pick is a set of ``len(choices)``
distinct components, and distinct picks are distinct sets), and no two
products of a group share a diagnosis.

:meth:`Group.of` builds the compact form of any list of diagnoses by merging
products that differ in one position only: if P and Q agree on every choice
but the i-th, their i-th choices are disjoint (else P and Q would share a
diagnosis) and P ∪ Q is the product with the union at position i, which again
satisfies the invariants.  Merging is repeated until no two products of the
same length agree on all choices but one, the largest sets of alternatives
first (greedy: the result is compact, not necessarily the fewest products).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from typing import Callable, Iterable, Iterator, Sequence

__all__ = ["Product", "Group"]


@dataclass(frozen=True)
class Product:
    """The diagnoses made of one component from each choice (choices pairwise disjoint)."""

    choices: tuple[tuple[int, ...], ...]

    @property
    def size(self) -> int:
        """How many diagnoses the product holds."""
        return math.prod(len(choice) for choice in self.choices)

    @property
    def cardinality(self) -> int:
        """The size of each of its diagnoses."""
        return len(self.choices)

    def __iter__(self) -> Iterator[tuple[int, ...]]:
        """Its diagnoses, as tuples of components in choice order (not sorted)."""
        return itertools.product(*self.choices)

    @staticmethod
    def canonical(choices: Iterable[Iterable[int]]) -> Product:
        """The product with each choice sorted and the choices in order of their members."""
        return Product(tuple(sorted([tuple(sorted(c)) for c in choices])))


@dataclass(frozen=True)
class Group:
    """An ambiguity group: products that share no diagnosis."""

    products: tuple[Product, ...] = ()
    #: The exact size when the maker knows it (else computed on first use and kept).
    known_size: int | None = field(default=None, compare=False, repr=False)

    @property
    def size(self) -> int:
        """The exact number of diagnoses (computed once)."""
        if self.known_size is None:
            object.__setattr__(self, "known_size", sum(p.size for p in self.products))
        assert self.known_size is not None
        return self.known_size

    def __len__(self) -> int:
        return self.size

    def __bool__(self) -> bool:
        return bool(self.products)

    def __iter__(self) -> Iterator[tuple[int, ...]]:
        """Every diagnosis once, product by product (no order between them)."""
        for product in self.products:
            yield from product

    def sets(self) -> list[frozenset[int]]:
        """Every diagnosis as a set, unsorted."""
        return [frozenset(d) for d in self]

    def sorted_sets(self) -> list[frozenset[int]]:
        """Every diagnosis, sorted by size and then by component index (one sort)."""
        rows = [tuple(sorted(d)) for d in self]
        rows.sort(key=lambda r: (len(r), r))
        return [frozenset(r) for r in rows]

    @staticmethod
    def of(diagnoses: Iterable[Iterable[int]], expired: Callable[[], bool] | None = None) -> Group:
        """The compact form of explicit diagnoses (duplicates dropped; see :meth:`merged`)."""
        unique = {frozenset(d) for d in diagnoses}
        return Group.merged([Product(tuple((c,) for c in sorted(d))) for d in unique], expired)

    @staticmethod
    def merged(products: Iterable[Product], expired: Callable[[], bool] | None = None) -> Group:
        """Merge products that agree on every choice but one (they must share no diagnosis).

        Each product is put in canonical form first; then, per length and per
        position, products whose other choices are equal become one product.
        Every step keeps the group exact, so when ``expired()`` turns true the
        merging stops where it is (before it starts: the products as given).
        """
        if expired is not None and expired():
            return Group(tuple(products))
        by_length: dict[int, list[Product]] = {}
        for product in products:
            canonical = Product.canonical(product.choices)
            by_length.setdefault(canonical.cardinality, []).append(canonical)
        out: list[Product] = []
        for length in sorted(by_length):
            out.extend(_merge_same_length(by_length[length], length, expired))
        return Group(tuple(out))

    def restricted(self, limit: int) -> Group:
        """At most ``limit`` diagnoses of this group, as a group (whole products first)."""
        kept: list[Product] = []
        left = limit
        for product in self.products:
            if left <= 0:
                break
            if product.size <= left:
                kept.append(product)
                left -= product.size
                continue
            for pick in itertools.islice(iter(product), left):
                kept.append(Product(tuple((c,) for c in pick)))
            left = 0
        return Group(tuple(kept))


def _merge_same_length(products: Sequence[Product], length: int, expired: Callable[[], bool] | None) -> list[Product]:
    current = list(products)
    changed = True
    while changed and len(current) > 1:
        if expired is not None and expired():
            return current
        changed = False
        # Products whose choices but one are the same (as choices, at any position) share a key.
        buckets: dict[tuple[tuple[int, ...], ...], list[tuple[int, int]]] = {}
        for index, product in enumerate(current):
            for i in range(length):
                buckets.setdefault(product.choices[:i] + product.choices[i + 1 :], []).append((index, i))
        used: set[int] = set()
        merged: list[Product] = []
        for key, members in sorted(buckets.items(), key=lambda item: -len(item[1])):  # largest first
            free = [(index, i) for index, i in members if index not in used]
            if len(free) < 2:
                continue
            union = itertools.chain.from_iterable(current[index].choices[i] for index, i in free)
            merged.append(Product.canonical((*key, union)))
            used.update(index for index, _ in free)
            changed = True
        merged.extend(p for index, p in enumerate(current) if index not in used)
        current = merged
    return current
