"""A propositional theory over interned atoms, with one assumption per component.

Clauses are tuples of non-zero integer literals, DIMACS style: atom ``i`` is
``i``, its negation ``-i``.  Every component ``x`` owns the atom ``AB(x)``;
its *normal* assumption is the literal ``-AB(x)``.  Reading ``not AB(x)`` as a
positive atom (Minoux's renaming) is what makes the SAM rules Horn, so
:meth:`Theory.is_horn` counts positive literals with the AB atoms flipped.

Value components (adder, multiplier) are not clauses; they are kept in
:attr:`Theory.values` and checked by value propagation
(:mod:`mbd.provers.values`).
"""

from __future__ import annotations

from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Iterable, Iterator, Sequence

if TYPE_CHECKING:
    from fractions import Fraction  # value observations; a Horn model never imports fractions

__all__ = ["Theory", "ValueConstraint", "Clause"]

Clause = tuple[int, ...]


@dataclass(frozen=True)
class ValueConstraint:
    """A value component: ``out = in1 + in2`` (adder) or ``out = in1 * in2`` (multiplier)."""

    component: int  # component index
    kind: str  # "adder" or "multiplier"
    in1: str
    in2: str
    out: str


@dataclass
class Theory:
    """Clauses over atoms 1..n (index 0 is unused), and the components' AB atoms."""

    name: str = "model"
    atoms: list[str] = field(default_factory=lambda: [""])
    index: dict[str, int] = field(default_factory=dict)
    clauses: list[Clause] = field(default_factory=list)
    components: list[str] = field(default_factory=list)
    ab: list[int] = field(default_factory=list)  # component index -> AB atom
    component_index: dict[str, int] = field(default_factory=dict)
    values: list[ValueConstraint] = field(default_factory=list)
    value_ports: set[str] = field(default_factory=set)
    _ab_set: frozenset[int] = field(default=frozenset(), repr=False)
    #: The gates :func:`mbd.models.gates.encode_gate` added (component index -> gate) and
    #: the clause count they account for; circuit engines read it through ``gate_structure``.
    gate_record: tuple[dict[int, Any], int] | None = field(default=None, repr=False)
    #: Where each clause comes from, parallel to ``clauses`` (the compiler's labels, such as
    #: ``("output", "MO", "MotionDelta")``; ``()`` where unknown), for explanations.
    origins: list[tuple[str, ...]] = field(default_factory=list, repr=False)
    _origin: tuple[str, ...] = field(default=(), repr=False)
    #: Atom name -> kind of the software observations the compiler declared:
    #: ``"connection"`` for ``correct(e)``, ``"processes"`` for ``correct_processes(x)``
    #: (read through :mod:`mbd.health`).
    observation_kinds: dict[str, str] = field(default_factory=dict)

    # -- atoms -------------------------------------------------------------------
    def atom(self, name: str) -> int:
        """The atom called ``name``, interned on first use."""
        found = self.index.get(name)
        if found is not None:
            return found
        self.atoms.append(name)
        number = len(self.atoms) - 1
        self.index[name] = number
        return number

    def fresh(self, prefix: str = "_t") -> int:
        """A new auxiliary atom (Tseitin variables and the like)."""
        return self.atom(f"{prefix}{len(self.atoms)}")

    @property
    def num_atoms(self) -> int:
        return len(self.atoms) - 1

    def name_of(self, literal: int) -> str:
        """``a`` or ``not a`` for a literal."""
        base = self.atoms[abs(literal)]
        return base if literal > 0 else f"not {base}"

    # -- components ----------------------------------------------------------------
    def add_component(self, name: str) -> int:
        """Register a component and its ``AB(name)`` atom; returns its index."""
        found = self.component_index.get(name)
        if found is not None:
            return found
        index = len(self.components)
        self.components.append(name)
        self.component_index[name] = index
        self.ab.append(self.atom(f"AB({name})"))
        self._ab_set = frozenset(self.ab)
        return index

    def normal(self, component: int) -> int:
        """The normal assumption literal ``not AB(x)`` of a component index."""
        return -self.ab[component]

    # -- clauses ---------------------------------------------------------------------
    @contextmanager
    def origin(self, *label: str) -> Iterator[None]:
        """Label the clauses added inside the block with where they come from."""
        previous, self._origin = self._origin, tuple(label)
        try:
            yield
        finally:
            self._origin = previous

    def origin_of(self, index: int) -> tuple[str, ...]:
        """The label of clause ``index`` (``()`` where unknown)."""
        return self.origins[index] if len(self.origins) == len(self.clauses) else ()

    def add_clause(self, literals: Iterable[int]) -> None:
        """Add a clause; tautologies are dropped and duplicate literals merged."""
        seen: dict[int, None] = {}
        for literal in literals:
            if -literal in seen:
                return
            seen[literal] = None
        if len(self.origins) == len(self.clauses):
            self.origins.append(self._origin)
        self.clauses.append(tuple(seen))

    def add_clauses(self, clauses: Iterable[Sequence[int]]) -> None:
        for clause in clauses:
            self.add_clause(clause)

    # -- properties -------------------------------------------------------------------
    def ab_atoms(self) -> frozenset[int]:
        """The AB atoms of all components."""
        if len(self._ab_set) != len(self.ab):
            self._ab_set = frozenset(self.ab)
        return self._ab_set

    def is_horn_clause(self, clause: Clause, ab_atoms: frozenset[int] | None = None) -> bool:
        """At most one positive literal once AB atoms are read as their negation."""
        abs_ = self.ab_atoms() if ab_atoms is None else ab_atoms
        positives = 0
        for literal in clause:
            positive = literal > 0
            if abs(literal) in abs_:
                positive = not positive
            if positive:
                positives += 1
                if positives > 1:
                    return False
        return True

    def is_horn(self) -> bool:
        """True when every clause is Horn under the normal-assumption renaming."""
        abs_ = self.ab_atoms()
        return all(self.is_horn_clause(c, abs_) for c in self.clauses)

    def observation_literals(self, observations: dict[str, bool]) -> list[int]:
        """Unit literals for boolean observations (names must be atoms of the theory)."""
        return [self.index[name] if value else -self.index[name] for name, value in observations.items()]


ValueMap = dict[str, "Fraction"]
