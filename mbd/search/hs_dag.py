"""Reiter's hitting-set search with Greiner, Smith and Wilkerson's correction.

Reiter (1987), *A theory of diagnosis from first principles*, computes the
minimal diagnoses as the minimal hitting sets of the conflicts, growing a tree
whose nodes are labelled by conflicts and whose edges are the components of
the label.  Greiner, Smith and Wilkerson (1989) correct the pruning for
non-minimal conflicts and turn the tree into a DAG (HS-DAG):

- breadth-first, level by level, so diagnoses appear in order of cardinality;
- *reuse*: a node whose path set H already exists is the same node (a DAG);
- *label reuse*: a known conflict disjoint from H labels the node without a
  prover call;
- *closing*: a node whose H contains a diagnosis found earlier is closed;
- *pruning*: when a new conflict S is a proper subset of a label S', the nodes
  labelled S' are relabelled S and their edges for S' - S removed, with every
  node no longer reachable.

The seed (Section 6.4) stops at the first level holding a diagnosis and
reports that whole level: all minimum-cardinality diagnoses.  With
``all_minimal`` the search continues to every subset-minimal diagnosis, up to
``max_card``.

Definition 8 asserts AB(c) for the members of a diagnosis, Reiter's theorem
only not AB(c) for the others; the two agree on minimal sets for any theory.
If H is a minimal hitting set, each H - {h} misses a conflict, so SD + OBS +
not AB(rest) entails AB(h) for every h in H, hence is consistent with AB(H).
The search still checks Definition 8 at every candidate; a node failing it (a
*blocked* node, which the argument above rules out for minimal sets) would be
expanded by every component outside its path, keeping the search exact.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

from mbd.logic.theory import Theory
from mbd.models.observations import Observations
from mbd.provers.prover import Prover, minimize_conflict
from mbd.provers.select import make_prover
from mbd.search.engine import EngineResult

__all__ = ["HsDag", "HsDagEngine"]

_OPEN, _CONFLICT, _DIAGNOSIS, _CLOSED, _BLOCKED = range(5)


@dataclass
class _Node:
    path: frozenset[int]
    status: int = _OPEN
    label: frozenset[int] | None = None
    parents: set[frozenset[int]] = field(default_factory=set)
    children: dict[int, frozenset[int]] = field(default_factory=dict)
    removed: bool = False


class HsDag:
    """One hitting-set search over a prover whose observations are already set."""

    def __init__(self, prover: Prover, num_components: int, minimize: bool = True) -> None:
        self.prover = prover
        self.n = num_components
        self.minimize = minimize
        self.nodes: dict[frozenset[int], _Node] = {}
        self.conflicts: list[frozenset[int]] = []
        self.diagnoses: list[frozenset[int]] = []
        self.stats = {"nodes": 0, "label_reuse": 0, "closed": 0, "pruned": 0}

    def run(
        self,
        all_minimal: bool = False,
        max_card: int | None = None,
        deadline: float | None = None,
        max_nodes: int | None = None,
    ) -> tuple[list[frozenset[int]], bool]:
        """Search; returns the diagnoses and whether the search was complete."""
        root = _Node(frozenset())
        self.nodes[root.path] = root
        level = [root]
        depth = 0
        while level:
            for node in level:
                if node.removed:
                    continue
                if deadline is not None and time.perf_counter() > deadline:
                    return self._live_diagnoses(), False
                if max_nodes is not None and self.stats["nodes"] >= max_nodes:
                    return self._live_diagnoses(), False
                self._label(node)
            found_here = any(n.status == _DIAGNOSIS and not n.removed for n in level)
            if found_here and not all_minimal:
                return self._live_diagnoses(), True
            following = self._expand(level)
            if max_card is not None and depth >= max_card:
                return self._live_diagnoses(), not following
            level = following
            depth += 1
        return self._live_diagnoses(), True

    def _live_diagnoses(self) -> list[frozenset[int]]:
        return [d for d in self.diagnoses if not self.nodes[d].removed]

    def _label(self, node: _Node) -> None:
        self.stats["nodes"] += 1
        path = node.path
        for d in self.diagnoses:
            if d <= path and not self.nodes[d].removed:
                node.status = _CLOSED
                self.stats["closed"] += 1
                return
        for conflict in self.conflicts:
            if not (conflict & path):
                node.status, node.label = _CONFLICT, conflict
                self.stats["label_reuse"] += 1
                return
        found = self.prover.conflict(path)
        if found is None:
            if self.prover.consistent_with_faults(path):
                node.status = _DIAGNOSIS
                self.diagnoses.append(path)
            else:
                node.status = _BLOCKED
            return
        if self.minimize:
            found = minimize_conflict(self.prover, found)
        self._add_conflict(found)
        node.status, node.label = _CONFLICT, found

    def _add_conflict(self, conflict: frozenset[int]) -> None:
        """Record a conflict; prune labels it is a proper subset of (Greiner et al.)."""
        larger = [c for c in self.conflicts if conflict < c]
        if larger:
            for node in list(self.nodes.values()):
                if node.removed or node.label is None or node.label not in larger:
                    continue
                for alpha in node.label - conflict:
                    child = node.children.pop(alpha, None)
                    if child is not None:
                        self._detach(node.path, child)
                node.label = conflict
            self.conflicts = [c for c in self.conflicts if c not in larger]
        self.conflicts.append(conflict)

    def _detach(self, parent: frozenset[int], child_path: frozenset[int]) -> None:
        child = self.nodes.get(child_path)
        if child is None or child.removed:
            return
        child.parents.discard(parent)
        if child.parents:
            return
        child.removed = True
        self.stats["pruned"] += 1
        for grand in list(child.children.values()):
            self._detach(child_path, grand)

    def _expand(self, level: list[_Node]) -> list[_Node]:
        following: list[_Node] = []
        for node in level:
            if node.removed:
                continue
            if node.status == _CONFLICT:
                assert node.label is not None
                edges = sorted(node.label)
            elif node.status == _BLOCKED:
                edges = [c for c in range(self.n) if c not in node.path]
            else:
                continue
            for component in edges:
                path = node.path | {component}
                child = self.nodes.get(path)
                if child is None or child.removed:
                    child = _Node(path)
                    self.nodes[path] = child
                    following.append(child)
                child.parents.add(node.path)
                node.children[component] = path
        return following


class HsDagEngine:
    """The HS-DAG engine over the prover chosen for the theory (LTUR, SAT, values)."""

    def __init__(self, theory: Theory, prover: str = "auto", minimize: bool = True) -> None:
        self.theory = theory
        self.prover = make_prover(theory, prover)
        self.minimize = minimize
        self.name = f"hs-dag+{self.prover.name}"

    def diagnose(
        self,
        observations: Observations,
        *,
        all_minimal: bool = False,
        max_card: int | None = None,
        deadline: float | None = None,
        max_nodes: int | None = None,
    ) -> EngineResult:
        before = getattr(self.prover, "checks", 0)
        self.prover.reset(observations)
        search = HsDag(self.prover, len(self.theory.components), self.minimize)
        diagnoses, complete = search.run(all_minimal, max_card, deadline, max_nodes)
        stats: dict[str, float | int] = dict(search.stats)
        stats["checks"] = getattr(self.prover, "checks", 0) - before
        return EngineResult.of(
            diagnoses,
            conflicts=list(search.conflicts),
            complete=complete,
            engine=self.name,
            stats=stats,
        )
