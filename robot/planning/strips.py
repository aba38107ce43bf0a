"""Ground STRIPS: literals, actions, states (seed Section 4.2, after Fikes and Nilsson 1971).

A *state* is a set of ground literals; under the closed world assumption the
seed's Section 4.2 makes ("any predicate remains false until it is observed as
true") it is stored as the set of its true atoms, and ``not p`` holds in it when
``p`` is absent.  An action has a precondition and an effect, both sets
(tuples, in declaration order) of ground literals; a precondition may hold the
literals of a universal quantifier over a finite type, expanded over the
objects ("all-quantifiers for finite domains can be easily transferred in a
sentence with a conjunction of the predicate instantiated with all members of
the domain").

Atoms are spelled in the rule language of the model files (``isat(letter,room_a)``,
:func:`mbd.logic.rules.canonical_atom`), so that plan invariants and plan
preconditions, written in that language, speak of the same atoms.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import AbstractSet, Iterable, Mapping

__all__ = ["Literal", "GroundAction", "Task", "atom_name", "holds", "apply", "literals_hold", "format_literals"]


def atom_name(predicate: str, args: Iterable[str]) -> str:
    """``p`` or ``p(a,b)``: the rule language's canonical spelling of a ground atom."""
    arguments = tuple(args)
    return f"{predicate}({','.join(arguments)})" if arguments else predicate


@dataclass(frozen=True, order=True)
class Literal:
    """A ground literal: an atom or its negation."""

    atom: str
    positive: bool = True

    def __neg__(self) -> Literal:
        return Literal(self.atom, not self.positive)

    def __str__(self) -> str:
        return self.atom if self.positive else f"not {self.atom}"

    def holds(self, state: AbstractSet[str]) -> bool:
        """True in ``state`` (the set of true atoms, closed world)."""
        return (self.atom in state) == self.positive


@dataclass(frozen=True)
class GroundAction:
    """A ground action: its schema name, arguments, precondition and effect."""

    schema: str
    args: tuple[str, ...]
    pre: tuple[Literal, ...]
    eff: tuple[Literal, ...]

    @property
    def name(self) -> str:
        """``move(room_c, room_a)``: how plans print an action."""
        return f"{self.schema}({', '.join(self.args)})" if self.args else self.schema

    def __str__(self) -> str:
        return self.name

    def applicable(self, state: AbstractSet[str]) -> bool:
        return literals_hold(self.pre, state)

    def apply(self, state: AbstractSet[str]) -> frozenset[str]:
        """The successor state: ``eff(a) ∪ {x ∈ S | ¬x ∉ eff(a)}`` (precondition not checked)."""
        return apply(self.eff, state)


@dataclass(frozen=True)
class Task:
    """A ground planning problem (I, G, A) of Section 4.2, with where it came from."""

    name: str
    domain: str
    objects: Mapping[str, tuple[str, ...]]  # type -> objects of that type (subtypes included)
    predicates: Mapping[str, int]  # name -> arity
    init: frozenset[str]
    goal: tuple[Literal, ...]
    actions: tuple[GroundAction, ...]
    source: str | None = None
    action_index: Mapping[str, GroundAction] = field(default_factory=dict, compare=False, repr=False)

    def action(self, name: str) -> GroundAction:
        """The ground action printed as ``name`` (``move(room_c, room_a)``; spaces optional)."""
        key = "".join(name.split()).lower()
        index = self.action_index or {"".join(a.name.split()): a for a in self.actions}
        try:
            return index[key]
        except KeyError:
            raise KeyError(f"no action {name!r} in {self.domain}") from None

    def with_goal(self, goal: Iterable[Literal], init: Iterable[str] | None = None) -> Task:
        """The same actions with another goal (and initial state)."""
        return Task(
            self.name,
            self.domain,
            self.objects,
            self.predicates,
            self.init if init is None else frozenset(init),
            tuple(goal),
            self.actions,
            self.source,
            self.action_index,
        )


def holds(literal: Literal, state: AbstractSet[str]) -> bool:
    return literal.holds(state)


def literals_hold(literals: Iterable[Literal], state: AbstractSet[str]) -> bool:
    """Every literal holds in ``state`` (a conjunction; the closed world)."""
    return all((lit.atom in state) == lit.positive for lit in literals)


def apply(effect: Iterable[Literal], state: AbstractSet[str]) -> frozenset[str]:
    """``eff ∪ {x ∈ S | ¬x ∉ eff}`` over true atoms: deletes, then adds."""
    effect = tuple(effect)
    deleted = {lit.atom for lit in effect if not lit.positive}
    added = {lit.atom for lit in effect if lit.positive}
    return frozenset((set(state) - deleted) | added)


def format_literals(literals: Iterable[Literal]) -> list[str]:
    return [str(lit) for lit in literals]
