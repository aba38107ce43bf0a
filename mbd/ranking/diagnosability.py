"""Diagnosability of a model under its declared observers: which faults can be detected,
which cannot be told apart, and which further observations would tell them apart.

The observation patterns a fault set ``F`` can produce are the assignments of the
observable atoms ``O`` (:mod:`mbd.ranking.observable`; a circuit's primary inputs and
outputs, its sensors) that some model of
``SD + {AB(c) | c in F} + {not AB(c) | c not in F}`` gives them: the projection of
those models on ``O``.  Then (the usual reading of diagnosability, for example
Sampath et al. 1995 for discrete-event systems and Struss's 'discriminability' of
fault modes):

- ``F`` is *detectable* when it can produce a pattern that the all-normal model
  cannot (that pattern makes ``{}`` inconsistent: a fault is diagnosed);
- ``F`` and ``G`` are *indistinguishable* when they produce exactly the same patterns
  (no observation of ``O`` can favour one over the other).

The theory falls apart into blocks that share no atom (the software architecture
and the hardware part of a Chapter 7 model, for example); the patterns of ``F`` are
the product of the patterns of its restriction to each block, so each block's
patterns are enumerated once per restriction (all-solutions SAT projected on the
block's observable atoms, one blocking clause per pattern) and compared blockwise.

A *suggestion* is an atom the model has but does not observe, with the number of
extra classes it would split off the indistinguishable classes (the sum over classes
of the number of parts it cuts the class into, minus one).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field
from typing import Any, Sequence

from pysat.solvers import Solver

from mbd.errors import UsageError
from mbd.logic.theory import Theory
from mbd.models.model import Model
from mbd.provers.sat import DEFAULT_SOLVER
from mbd.ranking.observable import is_internal, observable_atoms

__all__ = ["Analysis", "FaultReport", "analyze", "MAX_PATTERNS"]

#: A block whose fault produces more patterns than this is refused (the analysis would not end).
MAX_PATTERNS = 1 << 16

Pattern = tuple[bool, ...]
Key = tuple[frozenset[Pattern], ...] | None  # None: the fault contradicts the model whatever is observed


@dataclass
class FaultReport:
    """One fault set: detectable or not, and the other fault sets it cannot be told apart from."""

    fault: list[str]
    detectable: bool
    indistinguishable_from: list[list[str]] = field(default_factory=list)

    def to_json(self) -> dict[str, Any]:
        return {
            "fault": self.fault,
            "detectable": self.detectable,
            "indistinguishable_from": self.indistinguishable_from,
        }


@dataclass
class Analysis:
    """The faults analysed, the observable atoms and the suggested observations."""

    model: str
    observable: list[str]
    faults: list[FaultReport]
    suggestions: list[dict[str, Any]]
    seconds: float = 0.0

    def to_json(self) -> dict[str, Any]:
        return {
            "model": self.model,
            "observable": self.observable,
            "faults": [f.to_json() for f in self.faults],
            "suggestions": self.suggestions,
            "stats": {"seconds": round(self.seconds, 6)},
        }

    def classes(self) -> list[list[list[str]]]:
        """The indistinguishable classes of two or more faults, largest first."""
        seen: set[tuple[str, ...]] = set()
        out: list[list[list[str]]] = []
        for report in self.faults:
            if not report.indistinguishable_from or tuple(report.fault) in seen:
                continue
            members = sorted([report.fault, *report.indistinguishable_from], key=lambda f: (len(f), f))
            seen.update(tuple(m) for m in members)
            out.append(members)
        return sorted(out, key=lambda c: (-len(c), c))


class _Blocks:
    """The theory cut into blocks of clauses that share no atom."""

    def __init__(self, theory: Theory) -> None:
        parent = list(range(theory.num_atoms + 1))

        def find(x: int) -> int:
            while parent[x] != x:
                parent[x] = parent[parent[x]]
                x = parent[x]
            return x

        for clause in theory.clauses:
            atoms = [abs(lit) for lit in clause]
            for a in atoms[1:]:
                ra, rb = find(atoms[0]), find(a)
                if ra != rb:
                    parent[ra] = rb
        self.find = find
        roots: dict[int, int] = {}
        self.clauses: list[list[list[int]]] = []
        self.empty_clause = any(len(c) == 0 for c in theory.clauses)
        for clause in theory.clauses:
            if not clause:
                continue
            root = find(abs(clause[0]))
            if root not in roots:
                roots[root] = len(self.clauses)
                self.clauses.append([])
            self.clauses[roots[root]].append(list(clause))
        self.roots = roots
        self.component_block = [roots.get(find(a)) for a in theory.ab]

    def block_of_atom(self, atom: int) -> int | None:
        return self.roots.get(self.find(atom))


class _Signatures:
    """What a fault set lets one observe: per independent block of the theory, the set of
    observation patterns its SAT models give (one solver per block and fault restriction, cached)."""

    def __init__(self, theory: Theory) -> None:
        self.theory = theory
        self.blocks = _Blocks(theory)
        self.cache: dict[tuple[int, frozenset[int], tuple[int, ...]], frozenset[Pattern] | None] = {}

    def block_atoms(self, atoms: Sequence[str]) -> dict[int, tuple[int, ...]]:
        """The atoms by the block they belong to (atoms of no block left out)."""
        index = self.theory.index
        out: dict[int, list[int]] = {}
        for name in atoms:
            b = self.blocks.block_of_atom(index[name])
            if b is not None:
                out.setdefault(b, []).append(index[name])
        return {b: tuple(sorted(v)) for b, v in out.items()}

    def patterns(self, block: int, faulty: frozenset[int], atoms: tuple[int, ...]) -> frozenset[Pattern] | None:
        """Every pattern of ``atoms`` a model of ``block`` has with exactly ``faulty`` abnormal
        (None: no model)."""
        key = (block, faulty, atoms)
        if key in self.cache:
            return self.cache[key]
        ab = self.theory.ab
        members = [c for c, b in enumerate(self.blocks.component_block) if b == block]
        assumptions = [ab[c] if c in faulty else -ab[c] for c in members]
        found: set[Pattern] = set()
        with Solver(name=DEFAULT_SOLVER, bootstrap_with=self.blocks.clauses[block]) as solver:
            while solver.solve(assumptions=assumptions):
                model_ = solver.get_model() or []
                pattern = tuple(model_[a - 1] > 0 for a in atoms)
                found.add(pattern)
                if len(found) > MAX_PATTERNS:
                    raise UsageError(
                        f"a fault produces more than {MAX_PATTERNS} observation patterns; analyze handles small models"
                    )
                if not atoms:
                    break
                solver.add_clause([-a if v else a for a, v in zip(atoms, pattern)])
        result = frozenset(found) if found else None
        self.cache[key] = result
        return result

    def key_of(self, faulty: frozenset[int], by_block: dict[int, tuple[int, ...]]) -> Key:
        """The fault set's signature: its patterns in every block (None: inconsistent)."""
        blocks = self.blocks
        if blocks.empty_clause:
            return None
        parts: list[frozenset[Pattern]] = []
        for b in range(len(blocks.clauses)):
            restriction = frozenset(c for c in faulty if blocks.component_block[c] == b)
            got = self.patterns(b, restriction, by_block.get(b, ()))
            if got is None:
                return None
            parts.append(got)
        return tuple(parts)


def _suggestions(
    signatures: _Signatures, groups: dict[Key, list[frozenset[int]]], observed: list[str]
) -> list[dict[str, Any]]:
    """The unobserved atoms that would split indistinguishable fault sets, most splits first."""
    theory = signatures.theory
    classes = [members for members in groups.values() if len(members) > 1]
    seen = set(observed)
    candidates = [a for a in theory.atoms[1:] if not is_internal(a) and a not in seen and a not in theory.value_ports]
    suggestions: list[dict[str, Any]] = []
    for atom in candidates:
        more = signatures.block_atoms([*observed, atom])
        splits = 0
        for members in classes:
            splits += len({signatures.key_of(s, more) for s in members}) - 1
        if splits > 0:
            suggestions.append({"observe": atom, "splits": splits})
    suggestions.sort(key=lambda s: (-int(s["splits"]), str(s["observe"])))
    return suggestions


def analyze(
    model: Model, theory: Theory, faults: int = 1, observable: Sequence[str] | None = None, suggest: bool = True
) -> Analysis:
    """Detectability and indistinguishability of every fault of up to ``faults`` components.

    Two fault sets are indistinguishable when their signatures (:class:`_Signatures`) agree;
    one is detectable when its signature leaves a pattern the normal one has not."""
    import time

    started = time.perf_counter()
    if faults not in (1, 2):
        raise UsageError("--faults takes 1 or 2")
    if theory.values:
        raise UsageError(
            f"{model.source}: analyze handles Boolean models; this one has value components (adders, multipliers)"
        )
    if observable is None:
        # a circuit is observed at its ports (the DXC sensors); probes are for --next
        ports = [*model.inputs, *model.outputs] if model.format in ("bench", "dxc") else []
        observable = ports or observable_atoms(model, theory)
    observed = [a for a in observable if a in theory.index]
    signatures = _Signatures(theory)
    n = len(theory.components)
    names = theory.components
    sets = [frozenset([c]) for c in range(n)]
    if faults == 2:
        sets += [frozenset(p) for p in itertools.combinations(range(n), 2)]
    by_block = signatures.block_atoms(observed)
    keys = {s: signatures.key_of(s, by_block) for s in sets}
    normal = signatures.key_of(frozenset(), by_block)

    def detectable(key: Key) -> bool:
        if key is None:
            return False
        if normal is None:
            return True
        return any(not part <= base for part, base in zip(key, normal))

    groups: dict[Key, list[frozenset[int]]] = {}
    for s in sets:
        groups.setdefault(keys[s], []).append(s)

    def label(s: frozenset[int]) -> list[str]:
        return sorted(names[c] for c in s)

    reports: list[FaultReport] = []
    for s in sets:
        others = [label(o) for o in groups[keys[s]] if o != s]
        reports.append(FaultReport(label(s), detectable(keys[s]), sorted(others, key=lambda f: (len(f), f))))
    suggestions = _suggestions(signatures, groups, observed) if suggest else []
    return Analysis(theory.name, observed, reports, suggestions, time.perf_counter() - started)
