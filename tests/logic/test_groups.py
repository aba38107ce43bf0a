"""Compact ambiguity groups: products of alternatives against the explicit sets they stand for."""

from __future__ import annotations

import itertools

from hypothesis import given, settings
from hypothesis import strategies as st

from mbd.logic.groups import Group, Product
from tests.budget import examples

families = st.lists(st.frozensets(st.integers(0, 7), max_size=4), max_size=40)


@given(families)
@settings(max_examples=examples(100), deadline=None)
def test_the_compact_form_of_any_family_expands_to_exactly_that_family(sets: list[frozenset[int]]) -> None:
    group = Group.of(sets)
    expanded = group.sets()
    assert len(expanded) == group.size == len(set(sets))  # exact size, no diagnosis twice
    assert set(expanded) == set(sets)
    for product in group.products:
        members = [c for choice in product.choices for c in choice]
        assert len(members) == len(set(members)), "choices of a product are disjoint"


@given(st.lists(st.lists(st.integers(0, 30), min_size=1, max_size=4, unique=True), min_size=1, max_size=5))
@settings(max_examples=examples(60), deadline=None)
def test_the_expansion_of_a_product_of_disjoint_choices_merges_back_into_few_products(choices: list[list[int]]) -> None:
    used: set[int] = set()
    disjoint = []
    for choice in choices:
        fresh = [c for c in choice if c not in used]
        if fresh:
            disjoint.append(tuple(fresh))
            used.update(fresh)
    full = {frozenset(pick) for pick in itertools.product(*disjoint)}
    group = Group.of(full)
    assert group.size == len(full) and set(group.sets()) == full
    if sum(1 for choice in disjoint if len(choice) > 1) <= 1:
        assert len(group.products) == 1  # one axis of alternatives: recovered whole
    else:
        assert len(group.products) < len(full)  # merged (greedily: not always into one product)


def test_a_restricted_group_keeps_whole_products_first_and_counts_exactly() -> None:
    group = Group((Product(((1, 2), (3, 4))), Product(((5, 6, 7),))))
    assert group.size == 7
    part = group.restricted(5)
    assert part.size == 5 and set(part.sets()) <= set(group.sets())
    assert part.products[0] == group.products[0]


def test_sorted_sets_are_ordered_by_size_then_members() -> None:
    group = Group.of([{3}, {1, 2}, {0, 5}, {2}])
    assert group.sorted_sets() == [frozenset({2}), frozenset({3}), frozenset({0, 5}), frozenset({1, 2})]
