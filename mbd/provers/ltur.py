"""LTUR: linear-time unit resolution for Horn clauses (Minoux 1988), incremental.

The theory's clauses are read with every AB atom renamed to its negation (the
*normal* atom ``not AB(x)``), which makes the SAM rules Horn (docs/contracts.md,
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

New observations do not start from scratch either: the least model with every
component normal and nothing observed is computed once per theory (the
*template*); an observation set copies it, roots the atoms the observations
entail as facts, and cuts propagation at every *refuted* atom (one that the
observations and SD alone make false, see :meth:`LturProver.refuted_atoms`).
A contradiction never spreads past its first witness, which keeps both the
reset and later changes local.

The conflict behind a contradiction is read off the reasons: the normal
assumptions in the derivation of falsum.  :class:`LturProver` also answers
:meth:`~LturProver.conflict_of` for conflict minimisation from a base state
holding only the observations, pushing and undoing a few assumptions on a trail.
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
        self.empty_goals = [c for c, b in enumerate(self.body) if not b and self.head[c] == 0]
        self.goal_clauses = [c for c, h in enumerate(self.head) if h == 0]
        self.static_fact = bytearray(n + 1)
        for atom in self.facts:
            self.static_fact[atom] = 1


class LturState:
    """A propagation state: the least model of the program plus facts and assumptions.

    Atoms flagged ``forbidden`` (observed false, or refuted) are contradictions
    when they hold, and nothing is propagated through them: such an atom holds,
    is listed in ``bad_atoms``, and the clauses it appears in never count it.
    """

    __slots__ = (
        "program",
        "true",
        "reason",
        "count",
        "violated",
        "forbidden",
        "bad_atoms",
        "assumed",
        "fact",
        "_mark",
        "_stamp",
    )

    def __init__(
        self,
        program: HornProgram,
        facts: Sequence[int] = (),
        forbidden: Sequence[int] = (),
        trail: list[int] | None = None,
    ) -> None:
        self.program = program
        n = program.num_atoms
        self.true = bytearray(n + 1)
        self.reason = [0] * (n + 1)
        self.count = list(program.initial_count)
        self.violated: set[int] = set(program.empty_goals)  # goal clauses whose body holds
        self.forbidden = bytearray(n + 1)
        self.bad_atoms: set[int] = set()  # forbidden atoms that hold
        self.assumed = bytearray(n + 1)
        self.fact = bytearray(n + 1)
        self._mark = [0] * (n + 1)
        self._stamp = 0
        for atom in forbidden:
            self.forbidden[atom] = 1
        for atom in program.facts:
            self.fact[atom] = 1
        for atom in facts:
            self.fact[atom] = 1
        self.derive_all(program.facts, FACT, trail)
        self.derive_all(facts, FACT, trail)

    def copy_from(self, other: LturState) -> None:
        """Become a copy of ``other`` (same program)."""
        self.true = bytearray(other.true)
        self.reason = list(other.reason)
        self.count = list(other.count)
        self.violated = set(other.violated)
        self.forbidden = bytearray(other.forbidden)
        self.bad_atoms = set(other.bad_atoms)
        self.assumed = bytearray(other.assumed)
        self.fact = bytearray(other.fact)

    # -- forward chaining ---------------------------------------------------------------
    def derive(self, atom: int, reason: int, trail: list[int] | None = None) -> None:
        """Make ``atom`` true with ``reason`` and propagate (Minoux's counting)."""
        if not self.true[atom]:
            self.derive_all((atom,), reason, trail)

    def derive_all(self, atoms: Sequence[int], reason: int, trail: list[int] | None = None) -> None:
        """Make every atom of ``atoms`` true with ``reason``, then propagate once."""
        true = self.true
        rsn = self.reason
        stack: list[int] = []
        for atom in atoms:
            if not true[atom]:
                true[atom] = 1
                rsn[atom] = reason
                stack.append(atom)
        if trail is not None:
            trail.extend(stack)
        self._propagate(stack, trail)

    def _propagate(self, stack: list[int], trail: list[int] | None) -> None:
        """Count the atoms on ``stack`` (true, not yet counted) in their clauses; fire what holds."""
        true = self.true
        program = self.program
        occurs = program.occurs
        head = program.head
        count = self.count
        rsn = self.reason
        forbidden = self.forbidden
        while stack:
            a = stack.pop()
            if forbidden[a]:
                self.bad_atoms.add(a)
                continue  # a contradiction is not propagated further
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

    def release(self, atom: int, trail: list[int] | None = None) -> None:
        """Undo :meth:`cut`: ``atom`` is no longer forbidden; propagate through it if it holds."""
        if not self.forbidden[atom]:
            return
        self.forbidden[atom] = 0
        if self.true[atom]:
            self.bad_atoms.discard(atom)
            self._propagate([atom], trail)

    def add_facts(self, atoms: Sequence[int], trail: list[int] | None = None) -> None:
        """New facts: rooted as facts if they hold already, derived otherwise."""
        reason = self.reason
        fresh = []
        for atom in atoms:
            self.fact[atom] = 1
            if self.true[atom]:
                reason[atom] = FACT
            else:
                fresh.append(atom)
        self.derive_all(fresh, FACT, trail)

    def remove_facts(self, atoms: Sequence[int], also: Sequence[int] = ()) -> list[int]:
        """Facts withdrawn (and ``also`` atoms unrooted); returns the atoms that no longer hold."""
        start: list[int] = []
        static = self.program.static_fact
        for atom in atoms:
            if static[atom]:
                continue  # a fact of the theory itself stays
            self.fact[atom] = 0
            if self.true[atom] and self.reason[atom] == FACT:
                start.append(atom)
        start.extend(a for a in also if self.true[a] and self.reason[a] == FACT and not self.fact[a])
        removed = self._remove(start)
        return [a for a in removed if not self.true[a]]

    def undo(self, trail: list[int]) -> None:
        """Undo derivations recorded on ``trail`` (newest first), for push/pop use."""
        true = self.true
        occurs = self.program.occurs
        head = self.program.head
        count = self.count
        forbidden = self.forbidden
        for atom in reversed(trail):
            true[atom] = 0
            if forbidden[atom]:
                self.bad_atoms.discard(atom)
                continue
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
        self._remove([atom])

    def cut(self, atom: int) -> list[int]:
        """Flag ``atom`` forbidden; if it holds, withdraw what was derived through it.

        Returns the atoms that no longer hold.
        """
        if self.forbidden[atom]:
            return []
        self.forbidden[atom] = 1
        if not self.true[atom]:
            return []
        self.bad_atoms.add(atom)
        dependents: list[int] = []
        self._withdraw(atom, dependents)
        if not dependents:
            return []
        return [a for a in self._remove(dependents) if not self.true[a]]

    def _withdraw(self, atom: int, dependents: list[int]) -> None:
        """Uncount ``atom`` in its clauses; collect the heads whose reason they were."""
        head = self.program.head
        count = self.count
        rsn = self.reason
        true = self.true
        for clause in self.program.occurs[atom]:
            if count[clause] == 0:
                h = head[clause]
                if h == 0:
                    self.violated.discard(clause)
                elif true[h] and rsn[h] == clause:
                    dependents.append(h)
            count[clause] += 1

    def _remove(self, start: list[int]) -> list[int]:
        """Make ``start`` and every atom whose reason rests on them false, then re-support."""
        true = self.true
        program = self.program
        count = self.count
        forbidden = self.forbidden
        withdraw = self._withdraw
        removed: list[int] = []
        stack = start
        while stack:
            a = stack.pop()
            if not true[a]:
                continue
            true[a] = 0
            removed.append(a)
            if forbidden[a]:
                self.bad_atoms.discard(a)
                continue  # it was never counted in its clauses
            withdraw(a, stack)
        # re-derive what has another support
        by_head = program.by_head
        for a in removed:
            if true[a]:
                continue
            if self.fact[a]:
                self.derive(a, FACT)
                continue
            if self.assumed[a]:
                self.derive(a, ASSUMED)
                continue
            for clause in by_head[a]:
                if count[clause] == 0:
                    self.derive(a, clause)
                    break
        return removed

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
        self.template = LturState(self.program)
        for atom in self.program.normal_atom:
            self.template.assumed[atom] = 1
        self.template.derive_all(self.program.normal_atom, ASSUMED)
        self.state = LturState(self.program)
        self.base = LturState(self.program)
        self.excluded: frozenset[int] = frozenset()
        self.ready = False
        self.facts: set[int] = set()
        self.forbidden_set: set[int] = set()
        self.refuted: set[int] = set()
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
        if self.ready:
            changes = len(self.facts.symmetric_difference(facts)) + len(
                self.forbidden_set.symmetric_difference(forbidden)
            )
            if changes <= (len(facts) + len(forbidden)) // 2:
                self._update(set(facts), set(forbidden))
                return
        program = self.program
        # what the observations alone entail; also the base state of conflict_of()
        known: list[int] = []
        base = LturState(program, facts, forbidden, known)
        refuted = self.refuted_atoms(base.true, forbidden)
        for atom in refuted:
            base.cut(atom)
        state = self.state
        state.copy_from(self.template)
        for atom in refuted:
            state.cut(atom)
        for atom in facts:
            state.fact[atom] = 1
        self._root(known, base)
        self.base = base
        self.facts, self.forbidden_set, self.refuted = set(facts), set(forbidden), set(refuted)
        self.excluded = frozenset()
        self.ready = True

    def _root(self, atoms: Sequence[int], base: LturState) -> None:
        """Root in the main state the atoms the observations alone entail (true in ``base``)."""
        state = self.state
        reason = state.reason
        true = state.true
        fresh: list[int] = []
        for atom in atoms:
            if base.true[atom]:
                if true[atom]:
                    reason[atom] = FACT  # entailed by the observations: it rests on no assumption
                else:
                    fresh.append(atom)
        state.derive_all(fresh, FACT)

    def _update(self, facts: set[int], forbidden: set[int]) -> None:
        """Move both states to a new observation set by its differences (truth maintenance).

        A supervisor diagnoses snapshot after snapshot of one system; they differ in a
        few observations, so the work is that of the difference, not of the theory.
        Withdrawn facts are removed with what rested on them, new ones propagated, and
        the refuted atoms recomputed and cut or released; both states stay the least
        models a fresh :meth:`reset` would build.
        """
        base, state = self.base, self.state
        gone = [f for f in self.facts if f not in facts]
        new = [f for f in facts if f not in self.facts]
        if gone:
            lost = base.remove_facts(gone)
            state.remove_facts(gone, lost)
        if new:
            added: list[int] = []
            base.add_facts(new, added)
            for atom in new:
                state.fact[atom] = 1
            self._root(new + added, base)
        # Atoms refuted before may hold now and then entail more: release them until the
        # refuted set, computed from what the observations entail, stops shrinking.
        kept = set(self.refuted)
        while True:
            refuted = set(self.refuted_atoms(base.true, sorted(forbidden)))
            released = kept - refuted
            if not released:
                break
            for atom in released:
                trail: list[int] = []
                base.release(atom, trail)
                state.release(atom)
                self._root(trail, base)
            kept -= released
        for atom in refuted - kept:
            lost = base.cut(atom)
            state.cut(atom)
            if lost:
                state.remove_facts((), lost)
        self.facts, self.forbidden_set, self.refuted = facts, forbidden, refuted

    def refuted_atoms(self, known: bytearray, forbidden: Sequence[int]) -> list[int]:
        """The atoms observed false, and every atom that implies one of them alone.

        ``known`` flags the atoms SD and the observations entail without any
        assumption.  An atom p is refuted when a clause "p and known atoms
        implies q" has a refuted head q, or a goal clause "p and known atoms
        implies false" exists: SD and OBS then entail not p, so deriving p is a
        contradiction whose support is p's own.  (For a SAM, ``ok(e)`` is refuted
        when ``correct(e)`` is observed false, and so is ``not AB(x)`` when x
        computes e from inputs observed correct.)

        Propagating nothing through refuted atoms keeps the answer: the least
        model contains a refuted atom or satisfies a goal clause's body exactly
        when the full least model does (take the first such atom in a
        derivation: it was derived without any refuted atom).
        """
        program = self.program
        refuted = bytearray(program.num_atoms + 1)
        stack = list(forbidden)
        body = program.body
        for clause in program.goal_clauses:
            open_atoms = [a for a in body[clause] if not known[a]]
            if len(open_atoms) == 1:
                stack.append(open_atoms[0])
        out: list[int] = []
        by_head = program.by_head
        while stack:
            atom = stack.pop()
            if refuted[atom]:
                continue
            refuted[atom] = 1
            out.append(atom)
            if known[atom]:
                continue  # SD and OBS are inconsistent; nothing to refine
            for clause in by_head[atom]:
                open_atoms = [a for a in body[clause] if not known[a]]
                if len(open_atoms) == 1:
                    stack.append(open_atoms[0])
        return out

    def _move_to(self, excluded: frozenset[int]) -> LturState:
        state = self.state
        assert self.ready, "reset() first"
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
        assert self.ready, "reset() first"
        base = self.base
        normal = self.program.normal_atom
        trail: list[int] = []
        base.derive_all([normal[c] for c in normals], ASSUMED, trail)
        try:
            if not base.inconsistent():
                return None
            component_of = self.program.component_of
            return frozenset(component_of[a] for a in base.support())
        finally:
            base.undo(trail)
