"""LTUR: linear-time unit resolution for Horn clauses (Minoux 1988), incremental.

The theory's clauses are read with every AB atom renamed to its negation (the
*normal* atom ``not AB(x)``), which makes the SAM rules Horn (CONTRACTS.md,
section 1).  A Horn clause is a body of atoms and a head atom or falsum.
Forward chaining with a counter of not-yet-true body atoms per clause derives
the least model in time linear in the size of the theory (Dowling and Gallier
1984; Minoux 1988).

Incrementality.  The hitting-set search asks for consistency with all normal
assumptions but a few, and successive checks differ by one or two assumptions.
Each true atom keeps the clause that derived it (its *reason*).  Adding an
assumption propagates forward from it; retracting one removes exactly the atoms
whose reason chain rests on it, then re-derives those that have another support
(the counting approach to truth maintenance).  Work is proportional to the part
of the theory the change touches, not to the theory.

The conflict behind a contradiction is read off the reasons: the normal
assumptions in the derivation of falsum.  :class:`LturProver` also answers
:meth:`conflict_of` for conflict minimisation from a base state holding only
the observations, pushing and undoing a few assumptions on a trail.
"""

from __future__ import annotations

from typing import Sequence

from mbd.errors import UsageError
from mbd.logic.theory import Theory
from mbd.models.observations import Observations

__all__ = ["HornProgram", "LturState", "LturProver"]

ASSUMED = -1
FACT = -2


class HornProgram:
    """The static Horn structure of a theory, with AB atoms read as normal atoms."""

    def __init__(self, theory: Theory) -> None:
        abs_ = theory.ab_atoms()
        n = theory.num_atoms
        self.theory = theory
        self.num_atoms = n
        self.body: list[list[int]] = []
        self.head: list[int] = []  # 0 is falsum
        self.occurs: list[list[int]] = [[] for _ in range(n + 1)]
        self.by_head: list[list[int]] = [[] for _ in range(n + 1)]
        self.facts: list[int] = []  # atoms that hold outright
        self.normal_atom: list[int] = list(theory.ab)  # component -> normal atom id
        self.component_of: dict[int, int] = {a: i for i, a in enumerate(theory.ab)}
        for clause in theory.clauses:
            head = 0
            body: list[int] = []
            for lit in clause:
                atom = abs(lit)
                positive = (lit > 0) != (atom in abs_)
                if positive:
                    if head:
                        raise UsageError("LTUR needs a Horn theory; use the SAT prover")
                    head = atom
                else:
                    body.append(atom)
            if not body:
                if head:
                    self.facts.append(head)
                    continue
            index = len(self.head)
            self.body.append(body)
            self.head.append(head)
            for atom in body:
                self.occurs[atom].append(index)
            if head:
                self.by_head[head].append(index)
        self.initial_count = [len(b) for b in self.body]


class LturState:
    """A propagation state: the least model of the program plus facts and assumptions."""

    __slots__ = (
        "program", "true", "reason", "count", "violated", "forbidden", "bad_atoms", "assumed",
        "_mark", "_stamp",
    )

    def __init__(self, program: HornProgram, facts: Sequence[int], forbidden: Sequence[int]) -> None:
        self.program = program
        n = program.num_atoms
        self.true = bytearray(n + 1)
        self.reason = [0] * (n + 1)
        self.count = list(program.initial_count)
        self.violated: set[int] = set()  # goal clauses whose body holds
        self.forbidden = bytearray(n + 1)  # atoms observed false
        self.bad_atoms: set[int] = set()  # forbidden atoms that hold
        self.assumed = bytearray(n + 1)
        self._mark = [0] * (n + 1)
        self._stamp = 0
        for atom in forbidden:
            self.forbidden[atom] = 1
        for clause, body in enumerate(program.body):
            if not body and program.head[clause] == 0:
                self.violated.add(clause)  # an empty goal clause: the theory is inconsistent
        for atom in program.facts:
            self.derive(atom, FACT)
        for atom in facts:
            self.derive(atom, FACT)

    # -- forward chaining ---------------------------------------------------------------
    def derive(self, atom: int, reason: int, trail: list[int] | None = None) -> None:
        """Make ``atom`` true with ``reason`` and propagate (Minoux's counting)."""
        true = self.true
        if true[atom]:
            return
        program = self.program
        occurs = program.occurs
        head = program.head
        count = self.count
        rsn = self.reason
        true[atom] = 1
        rsn[atom] = reason
        if trail is not None:
            trail.append(atom)
        stack = [atom]
        while stack:
            a = stack.pop()
            if self.forbidden[a]:
                self.bad_atoms.add(a)
            for clause in occurs[a]:
                left = count[clause] - 1
                count[clause] = left
                if left == 0:
                    h = head[clause]
                    if h == 0:
                        self.violated.add(clause)
                    elif not true[h]:
                        true[h] = 1
                        rsn[h] = clause
                        if trail is not None:
                            trail.append(h)
                        stack.append(h)

    def undo(self, trail: list[int]) -> None:
        """Undo derivations recorded on ``trail`` (newest first), for push/pop use."""
        true = self.true
        occurs = self.program.occurs
        head = self.program.head
        count = self.count
        for atom in reversed(trail):
            true[atom] = 0
            if self.forbidden[atom]:
                self.bad_atoms.discard(atom)
            for clause in occurs[atom]:
                if count[clause] == 0 and head[clause] == 0:
                    self.violated.discard(clause)
                count[clause] += 1

    def assume(self, atom: int) -> None:
        """Add an assumption (a normal atom)."""
        self.assumed[atom] = 1
        if not self.true[atom]:
            self.derive(atom, ASSUMED)

    def retract(self, atom: int) -> None:
        """Remove an assumption and everything that rested on it alone."""
        self.assumed[atom] = 0
        if not self.true[atom] or self.reason[atom] != ASSUMED:
            return
        true = self.true
        program = self.program
        occurs = program.occurs
        head = program.head
        count = self.count
        rsn = self.reason
        removed: list[int] = []
        stack = [atom]
        while stack:
            a = stack.pop()
            if not true[a]:
                continue
            true[a] = 0
            removed.append(a)
            if self.forbidden[a]:
                self.bad_atoms.discard(a)
            for clause in occurs[a]:
                if count[clause] == 0:
                    h = head[clause]
                    if h == 0:
                        self.violated.discard(clause)
                    elif true[h] and rsn[h] == clause:
                        stack.append(h)
                count[clause] += 1
        # re-derive what has another support
        by_head = program.by_head
        for a in removed:
            if true[a]:
                continue
            if self.assumed[a]:
                self.derive(a, ASSUMED)
                continue
            for clause in by_head[a]:
                if count[clause] == 0:
                    self.derive(a, clause)
                    break

    # -- answers -------------------------------------------------------------------------
    def inconsistent(self) -> bool:
        return bool(self.violated) or bool(self.bad_atoms)

    def support(self) -> frozenset[int]:
        """The assumed atoms in the derivation of one contradiction."""
        program = self.program
        if self.violated:
            start = list(program.body[min(self.violated)])
        else:
            start = [min(self.bad_atoms)]
        self._stamp += 1
        stamp = self._stamp
        mark = self._mark
        reason = self.reason
        body = program.body
        found: list[int] = []
        stack = start
        while stack:
            a = stack.pop()
            if mark[a] == stamp:
                continue
            mark[a] = stamp
            r = reason[a]
            if r == ASSUMED:
                found.append(a)
            elif r >= 0:
                stack.extend(body[r])
        return frozenset(found)


class LturProver:
    """The incremental Horn prover behind HS-DAG (see the module docstring)."""

    name = "ltur"

    def __init__(self, theory: Theory, program: HornProgram | None = None) -> None:
        self.theory = theory
        self.program = program or HornProgram(theory)
        self.excluded: frozenset[int] = frozenset()
        self.state: LturState | None = None
        self.base: LturState | None = None
        self.checks = 0

    def reset(self, observations: Observations) -> None:
        facts: list[int] = []
        forbidden: list[int] = []
        index = self.theory.index
        for name, value in observations.items():
            atom = index.get(name)
            if atom is None or not isinstance(value, bool):
                continue  # value ports are the value prover's
            (facts if value else forbidden).append(atom)
        self.base = LturState(self.program, facts, forbidden)
        self.state = LturState(self.program, facts, forbidden)
        for atom in self.program.normal_atom:
            self.state.assume(atom)
        self.excluded = frozenset()

    def _move_to(self, excluded: frozenset[int]) -> LturState:
        state = self.state
        assert state is not None, "reset() first"
        normal = self.program.normal_atom
        old = self.excluded
        if excluded is not old:
            for c in excluded - old:
                state.retract(normal[c])
            for c in old - excluded:
                state.assume(normal[c])
            self.excluded = excluded
        return state

    def conflict(self, excluded: frozenset[int]) -> frozenset[int] | None:
        self.checks += 1
        state = self._move_to(excluded)
        if not state.inconsistent():
            return None
        component_of = self.program.component_of
        return frozenset(component_of[a] for a in state.support())

    def consistent_with_faults(self, excluded: frozenset[int]) -> bool:
        # Horn: AB(c) for c in D is the goal clause "normal(c) -> false"; it holds iff
        # normal(c) is not in the least model (which conflict() has just computed).
        state = self._move_to(excluded)
        normal = self.program.normal_atom
        return not state.inconsistent() and not any(state.true[normal[c]] for c in excluded)

    def conflict_of(self, normals: frozenset[int]) -> frozenset[int] | None:
        self.checks += 1
        base = self.base
        assert base is not None, "reset() first"
        normal = self.program.normal_atom
        trail: list[int] = []
        for c in normals:
            base.derive(normal[c], ASSUMED, trail)
        try:
            if not base.inconsistent():
                return None
            component_of = self.program.component_of
            return frozenset(component_of[a] for a in base.support())
        finally:
            base.undo(trail)
