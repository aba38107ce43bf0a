"""MaxSAT-style minimum-cardinality diagnosis for circuits (weak fault model).

Two engines behind the :class:`mbd.search.engine.Engine` protocol:

* :class:`PlainRc2Engine` (``rc2-plain``), the peer baseline: per scenario a fresh
  RC2 (Ignatiev, Morgado, Marques-Silva 2018, "RC2: an efficient MaxSAT
  solver") over the hard clauses SD + OBS and one soft clause ``not AB(c)`` per
  component, enumerating the minimum-cost models and blocking each found
  diagnosis by the clause ``not AB(d1) or ... or not AB(dk)``.
* :class:`MaxSatEngine` (``maxsat``), the fast one, in the spirit of the
  SAT-based diagnosers of Metodi, Stern, Kalech and Codish (JAIR 2014, "A novel
  SAT-based approach to model based diagnosis") and of the DXC entries:

  1. one incremental SAT solver per system, built once; observations are
     assumptions, so nothing of a scenario stays in the solver (its blocking
     clauses carry a per-scenario activation literal that is retired after);
  2. an incremental totalizer (Bailleux and Boufkhad 2003; Martins et al.
     2014) over the AB atoms: ``sum AB <= k`` is one assumption literal, so the
     search for the minimum cardinality and the enumeration of the whole
     ambiguity group at that cardinality run on the same solver, one SAT call
     per diagnosis plus one per cardinality level;
  3. on a gates-only theory with every primary input observed, parallel-fault
     simulation (:mod:`mbd.circuits.parallel`) settles the commonest cases
     without SAT: "no fault", the complete group of single-gate diagnoses, and
     the complete group of two-gate diagnoses, each in one or a few wide
     bit-parallel passes; SAT starts at cardinality 3;
  4. cone of influence: a gate from which no observed net can be reached is
     assumed normal (argued at :meth:`MaxSatEngine._relevant`);
  5. dominator regions (the dominator idea of Metodi et al. and of Siddiqi
     and Huang, IJCAI 2007; fanout-free regions are a special case): for
     minimum cardinality, SAT searches diagnoses made of region roots only,
     and each is expanded to the whole group by one wide simulation (argued
     at :meth:`mbd.circuits.parallel.FaultSimulator.expand`);
  6. at minimum cardinality 3, each root of a diagnosis SAT finds is
     expanded by simulation into every three-root diagnosis through it, and
     is then assumed normal: one assumption blocks all of them, and SAT
     calls are as many as the gates it takes to cover the group
     (:meth:`MaxSatEngine._triples_through`); when the roots every diagnosis
     must touch (the frontier) are few enough, they are all expanded, many
     side by side, and SAT is not called at all.

Every reduction keeps the answer exact; each is argued where it is applied.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field
from typing import Callable

from pysat.card import ITotalizer
from pysat.examples.rc2 import RC2
from pysat.formula import WCNF
from pysat.solvers import Solver

from mbd.circuits.netlist import Circuit, circuit_of
from mbd.circuits.parallel import FaultContext, FaultSimulator
from mbd.logic.groups import Group, Product
from mbd.logic.theory import Theory
from mbd.search.engine import EngineResult, Observations

__all__ = ["MaxSatEngine", "PlainRc2Engine", "DEFAULT_SOLVER", "PREBUILT_BOUND", "FRONTIER_LANES"]

#: The incremental SAT solver (python-sat name).  Glucose 4, MiniSat 2.2, CaDiCaL 1.5.3 and
#: MapleChrono measured within 30% of each other on the shared DXC scenarios (0.18-0.28 s).
DEFAULT_SOLVER = "glucose4"
#: At minimum cardinality 3, a frontier is covered by simulation (one pair search per root,
#: run side by side: about 1,500 single-inversion lanes per root plus its grid on the largest
#: ISCAS circuits) rather than left to SAT (whose last call, proving that no other diagnosis is
#: left, takes seconds on a multiplier) when frontier roots x roots is at most this many lanes.
FRONTIER_LANES = 1 << 21
#: The cardinality bound the totalizer covers from the start (raising it later is one step
#: that no deadline can interrupt; DXC scenarios rarely go past it).
PREBUILT_BOUND = 7


#: The simulation of a scenario and each component's dominator-region root.
_Expansion = tuple[FaultContext, dict[int, int]]


@dataclass
class _Scenario:
    """The state of one diagnosis's SAT search (:meth:`MaxSatEngine._search_levels`)."""

    obs_lits: list[int]  # the observations as assumption literals
    fixed: list[int]  # "not AB(c)" for every component that cannot explain them
    relevant: frozenset[int]
    act: int  # activation literal of this scenario's blocking clauses
    limit: int
    all_minimal: bool
    expansion: _Expansion | None  # minimum cardinality over region roots only
    stats: dict[str, float | int]
    level: int
    found: list[frozenset[int]] = field(default_factory=list)
    seen: set[frozenset[int]] = field(default_factory=set)
    expanded: set[int] = field(default_factory=set)  # roots every three-root diagnosis through which is found
    complete: bool = True


def _settled_by_simulation(
    quick: Group | None, lower: int, settled: bool, limit: int, all_minimal: bool
) -> tuple[Group, bool] | None:
    """The group and completeness when simulation's answer (``quick``, the proven ``lower``
    bound) ends the diagnosis without SAT, else None."""
    if quick is not None and lower == 0:  # nothing is wrong
        return quick, True
    if not all_minimal and lower > limit:  # the minimum cardinality exceeds the limit
        return Group(), False
    if quick is not None and (not all_minimal or limit <= 1):
        return (quick if lower <= limit else Group()), settled
    return None


class _Deadline:
    """Interrupts a solver at a ``time.perf_counter()`` deadline (one timer per diagnosis)."""

    def __init__(self, solver: Solver, deadline: float | None) -> None:
        self.solver = solver
        self.deadline = deadline
        self.timer: threading.Timer | None = None

    def __enter__(self) -> _Deadline:
        if self.deadline is not None:
            delay = max(0.0, self.deadline - time.perf_counter())
            self.timer = threading.Timer(delay, self._interrupt)
            self.timer.daemon = True
            self.timer.start()
        return self

    def _interrupt(self) -> None:
        try:
            self.solver.interrupt()
        except NotImplementedError:
            pass

    def expired(self) -> bool:
        return self.deadline is not None and time.perf_counter() >= self.deadline

    def __exit__(self, *exc: object) -> None:
        if self.timer is not None:
            self.timer.cancel()
            self.timer.join()
            try:
                self.solver.clear_interrupt()
            except NotImplementedError:  # a solver without interrupts: checked between calls
                pass


class MaxSatEngine:
    """Minimum-cardinality (or all minimal) diagnoses with one reusable SAT solver per theory."""

    name = "maxsat"

    def __init__(self, theory: Theory, *, solver: str = DEFAULT_SOLVER, simulate: bool = True) -> None:
        if theory.values:
            raise ValueError("the maxsat engine handles propositional theories only")
        self.theory = theory
        self.circuit: Circuit | None = circuit_of(theory) if simulate else None
        self.simulator = FaultSimulator(self.circuit) if self.circuit is not None else None
        self.solver = Solver(name=solver, bootstrap_with=theory.clauses)
        self.top = theory.num_atoms
        self.ab = list(theory.ab)
        self.component_of = {atom: index for index, atom in enumerate(self.ab)}
        # Prefer "normal": the solver's first guess for every AB atom is false.
        self.solver.set_phases([-a for a in self.ab])
        self.totalizer: ITotalizer | None = None
        self._at_most(PREBUILT_BOUND)  # built with the system: scenarios need bounds up to here
        self._expansion: _Expansion | None = None
        #: The diagnoses of the current search as found, each as a product of singletons.
        self._plain: list[Product] = []
        self._relevant_cache: dict[frozenset[int], frozenset[int]] = {}
        self.sat_calls = 0

    # -- cardinality ---------------------------------------------------------------------
    def _at_most(self, k: int) -> int | None:
        """An assumption literal meaning ``sum AB <= k`` (None when k >= all components)."""
        n = len(self.ab)
        if k >= n:
            return None
        if self.totalizer is None:
            self.totalizer = ITotalizer(lits=self.ab, ubound=max(k + 1, 3), top_id=self.top)
            self.solver.append_formula(self.totalizer.cnf.clauses)
            self.top = self.totalizer.top_id
        elif self.totalizer.ubound < k + 1:
            self.totalizer.increase(ubound=min(n, max(k + 1, 2 * self.totalizer.ubound)), top_id=self.top)
            if self.totalizer.nof_new:
                self.solver.append_formula(self.totalizer.cnf.clauses[-self.totalizer.nof_new :])
            self.top = max(self.top, self.totalizer.top_id)
        return -int(self.totalizer.rhs[k])

    def _solve(self, assumptions: list[int], guard: _Deadline) -> bool | None:
        if guard.expired():
            return None
        self.sat_calls += 1
        if guard.deadline is None:
            return bool(self.solver.solve(assumptions=assumptions))
        try:
            answer = self.solver.solve_limited(assumptions=assumptions, expect_interrupt=True)
        except NotImplementedError:
            answer = self.solver.solve(assumptions=assumptions)
        return None if answer is None else bool(answer)

    # -- reductions ------------------------------------------------------------------------
    def _relevant(self, observed: frozenset[int]) -> frozenset[int]:
        """Components that can be in a minimal diagnosis given which atoms are observed.

        Cone of influence (weak fault model).  Claim: a gate g from which no
        observed net is reachable is in no subset-minimal diagnosis.  Proof: let
        D contain g and let M be a model of SD + OBS + AB(D) + not AB(rest).
        Recompute, in topological order, g's output by g's function and every
        net downstream of g by its gate's function if that gate is normal, and
        keep its value in M if it is abnormal (weak model: anything goes).  No
        net outside g's fan-out cone changes, and no net inside it is observed,
        so the result is a model of SD + OBS + AB(D - g) + not AB(rest + g):
        D - g is a diagnosis and D was not minimal.  Hence assuming not AB(g)
        loses no minimal (and so no minimum-cardinality) diagnosis.

        Without circuit structure every component is relevant.
        """
        if self.circuit is None:
            return frozenset(range(len(self.ab)))
        cached = self._relevant_cache.get(observed)
        if cached is None:
            cached = frozenset(self.circuit.fanin_cone(observed))
            if len(self._relevant_cache) < 64:
                self._relevant_cache[observed] = cached
        return cached

    def _by_simulation(
        self, observations: Observations, stats: dict[str, float | int], pairs: bool, expired: Callable[[], bool]
    ) -> tuple[Group | None, int, bool]:
        """Settle cardinalities 0, 1 (and 2) by parallel-fault simulation, if it applies.

        Applies to a gates-only, acyclic theory whose primary inputs are all
        observed (:mod:`mbd.circuits.parallel` argues exactness).  Returns
        the group ``{{}}`` and 0 when nothing is wrong, the complete group and
        its cardinality when one was found, ``(None, lower)`` with a proven
        lower bound otherwise, and ``(None, 0)`` when simulation does not
        apply; the third value is False when the deadline cut the expansion
        of the group short (or stopped the pair search, which then reports
        ``(None, 2)`` and leaves the rest to the SAT loop's own deadline).
        """
        self._expansion = None
        simulator = self.simulator
        circuit = self.circuit
        if simulator is None or circuit is None:
            return None, 0, True
        index = self.theory.index
        inputs: dict[int, bool] = {}
        for atom in circuit.primary_inputs:
            value = observations.get(self.theory.atoms[atom])
            if not isinstance(value, bool):
                return None, 0, True
            inputs[atom] = value
        checks = [(index[name], bool(value)) for name, value in observations.items() if index[name] in circuit.driver]
        before = simulator.simulations
        try:
            ctx = simulator.prepare(inputs, checks)
            if ctx is None:
                return Group.of([()]), 0, True
            singles = simulator.singles(ctx)
            if singles:
                return Group((Product((tuple(singles),)),)), 1, True
            root = simulator.regions(tuple(sorted(atom for atom, _ in checks)))
            self._expansion = (ctx, root)
            if not pairs:
                return None, 2, True
            roots = {c for c, r in root.items() if c == r}
            tops = simulator.pairs(ctx, candidates=roots, expired=expired)
            if tops is None:  # too many candidate pairs (or no time): SAT over the roots from 2
                return None, 2, True
            if not tops:  # no two roots explain it, so no two gates do (see expand)
                return None, 3, True
            products, done = simulator.expand(ctx, tops, root, expired)
            return Group.merged(products, expired), 2, done
        finally:
            stats["simulations"] = simulator.simulations - before

    # -- the search ------------------------------------------------------------------------
    def diagnose(
        self,
        observations: Observations,
        *,
        all_minimal: bool = False,
        max_card: int | None = None,
        deadline: float | None = None,
    ) -> EngineResult:
        """Every minimum-cardinality diagnosis (or every minimal one with ``all_minimal``).

        The steps: settle what parallel-fault simulation settles (cardinalities 0 to 2,
        :meth:`_by_simulation`); else scope the SAT search (:meth:`_scenario`), raise the
        cardinality one level at a time (:meth:`_search_levels`) and group what was found
        (:meth:`_group_found`).  Every step checks ``deadline``: simulation between two wide
        passes, SAT by an interrupt, the expansion between two regions; past it the
        diagnoses found so far are returned with ``complete=False``.
        """
        start = time.perf_counter()
        calls_before = self.sat_calls
        stats: dict[str, float | int] = {}

        def expired() -> bool:
            return deadline is not None and time.perf_counter() >= deadline

        limit = len(self.ab) if max_card is None else max_card
        quick, lower, settled = self._by_simulation(
            observations, stats, pairs=not all_minimal and limit >= 2, expired=expired
        )
        early = _settled_by_simulation(quick, lower, settled, limit, all_minimal)
        if early is not None:
            return self._result(early[0], early[1], start, calls_before, stats, lower)
        scenario = self._scenario(observations, quick, lower, limit, all_minimal, stats)
        with _Deadline(self.solver, deadline) as guard:
            self._search_levels(scenario, guard)
        self.solver.add_clause([-scenario.act])  # retire this scenario's blocking clauses
        group = self._group_found(scenario, expired)
        self._plain = []
        return self._result(group, scenario.complete, start, calls_before, stats, scenario.level)

    def _scenario(
        self,
        observations: Observations,
        quick: Group | None,
        lower: int,
        limit: int,
        all_minimal: bool,
        stats: dict[str, float | int],
    ) -> _Scenario:
        """The SAT search of one diagnosis: the observations as assumptions, the components that
        can explain them (only dominator-region roots at minimum cardinality: they are expanded
        afterwards, as argued at :meth:`FaultSimulator.expand`), a fresh activation literal for
        the blocking clauses, and the single faults simulation found already (``all_minimal``)."""
        theory = self.theory
        self._plain = []
        relevant = self._relevant(frozenset(theory.index[name] for name in observations))
        stats["relevant"] = len(relevant)
        expansion = self._expansion if not all_minimal else None
        if expansion is not None:
            root = expansion[1]
            relevant = frozenset(c for c in relevant if root.get(c, c) == c)
            stats["roots"] = len(relevant)
        self.top += 1
        scenario = _Scenario(
            obs_lits=[theory.index[name] if value else -theory.index[name] for name, value in observations.items()],
            fixed=[-self.ab[c] for c in range(len(self.ab)) if c not in relevant],
            relevant=relevant,
            act=self.top,
            limit=limit,
            all_minimal=all_minimal,
            expansion=expansion,
            stats=stats,
            level=2 if quick is not None else lower,
        )
        for diagnosis in quick.sets() if quick is not None else ():  # single faults (all_minimal)
            scenario.found.append(diagnosis)
            self._plain.append(Product(tuple((c,) for c in sorted(diagnosis))))
            self.solver.add_clause([-scenario.act] + [-self.ab[c] for c in diagnosis])
        scenario.seen.update(scenario.found)
        return scenario

    def _search_levels(self, sc: _Scenario, guard: _Deadline) -> None:
        """Raise the cardinality bound from ``sc.level`` to ``sc.limit``, taking every model
        at each level as a diagnosis and blocking it, until a level ends the search."""
        expansion = sc.expansion
        while sc.level <= sc.limit:
            bound = self._at_most(sc.level)
            base = sc.obs_lits + sc.fixed + [sc.act]
            if expansion is not None and sc.level == 3:
                frontier = self._frontier(expansion[0], sc.relevant, sc.expanded)
                if len(frontier) * len(sc.relevant) <= FRONTIER_LANES:  # covering it settles level 3 without SAT
                    if not self._cover_frontier(sc, expansion, frontier, guard):
                        return
                    sc.level += 1
                    continue
                base += [-self.ab[c] for c in sorted(sc.expanded)]
            answer = self._solve(base + ([bound] if bound is not None else []), guard)
            if answer is None:
                sc.complete = False
                return
            if not answer:
                if not self._next_level(sc, base, guard):
                    return
                continue
            self._take_model(sc, guard)
        if not sc.all_minimal and not sc.found:
            sc.complete = False

    def _cover_frontier(self, sc: _Scenario, expansion: _Expansion, frontier: frozenset[int], guard: _Deadline) -> bool:
        """Find every three-root diagnosis through the frontier by simulation; whether the
        search goes on to level 4 (nothing found, and the whole frontier covered)."""
        self._triples_through(frontier, expansion, sc.relevant, sc.expanded, sc.stats, guard, sc.seen, sc.found, sc.act)
        if not frontier <= sc.expanded:
            sc.complete = False
            return False
        sc.stats["covered"] = len(frontier)
        return not sc.found

    def _next_level(self, sc: _Scenario, base: list[int], guard: _Deadline) -> bool:
        """No model is left at this level: whether the search goes on to the next one (at
        minimum cardinality, not once something was found; for every minimal diagnosis, while
        a model is left at any cardinality)."""
        if sc.found and not sc.all_minimal:
            return False
        if sc.all_minimal:
            rest = self._solve(base, guard)
            if rest is None:
                sc.complete = False
                return False
            if not rest:
                return False
        sc.level += 1
        return True

    def _take_model(self, sc: _Scenario, guard: _Deadline) -> None:
        """Record the solver's model as a diagnosis, with what simulation finds around it."""
        model = self.solver.get_model()
        diagnosis = frozenset(c for c in sc.relevant if model[self.ab[c] - 1] > 0)
        # With sum AB <= level and no diagnosis below `level` left unblocked, the
        # true AB atoms are a diagnosis (weak fault model: these gates abnormal, the
        # rest normal is exactly this model) of cardinality `level`, and minimal.
        batch = [diagnosis]
        expansion = sc.expansion
        if expansion is not None and sc.level == 3:
            self._triples_through(
                diagnosis, expansion, sc.relevant, sc.expanded, sc.stats, guard, sc.seen, sc.found, sc.act
            )
            # Every diagnosis through an expanded root is found: the assumption
            # "not AB(root)" blocks them all, so no clause per diagnosis is added,
            # except for this one when none of its roots could be expanded (then
            # nothing was recorded above, and it is recorded and blocked here).
            self._record(batch, sc.seen, sc.found, sc.act, block=not diagnosis & sc.expanded)
            return
        fresh = self._record(batch, sc.seen, sc.found, sc.act)
        if expansion is not None:
            self._swap_closure(fresh, expansion, sc.relevant, sc.seen, sc.found, sc.act, sc.stats, guard)

    def _group_found(self, sc: _Scenario, expired: Callable[[], bool]) -> Group:
        """The diagnoses found as a compact group: expanded from the roots at minimum
        cardinality, as found when out of time."""
        expansion = sc.expansion
        if expired():
            # Out of time: hand over the diagnoses as found, each already a product (built
            # by _record while there was time), so nothing here grows with their number.
            sc.complete = False
            if sc.found:
                sc.level = min(map(len, sc.found))
            return Group(tuple(self._plain), len(self._plain))
        if expansion is not None and sc.found and self.simulator is not None:
            smallest = min(len(x) for x in sc.found)
            tops = [d for d in sc.found if len(d) == smallest]
            products, done = self.simulator.expand(
                expansion[0], tops, expansion[1], expired, plain=[p for p in self._plain if p.cardinality == smallest]
            )
            sc.complete = sc.complete and done
            sc.stats["top_level"] = len(tops)
            return Group.merged(products, expired)
        group = Group.of(sc.found, expired)
        sc.complete = sc.complete and not expired()
        return group

    def _record(
        self,
        batch: list[frozenset[int]],
        seen: set[frozenset[int]],
        found: list[frozenset[int]],
        act: int,
        block: bool = True,
        expired: Callable[[], bool] | None = None,
    ) -> list[frozenset[int]]:
        """Add the new diagnoses of ``batch`` (and block them in the solver); the new ones.

        With ``expired``, recording stops once it turns true (checked every 1,024
        diagnoses): the rest of ``batch`` is dropped, and the answer is cut short anyway.
        """
        fresh = []
        for count, item in enumerate(batch):
            if expired is not None and count & 1023 == 1023 and expired():
                break
            if item not in seen:
                seen.add(item)
                found.append(item)
                fresh.append(item)
                self._plain.append(Product(tuple((c,) for c in sorted(item))))
                if block:
                    self.solver.add_clause([-act] + [-self.ab[c] for c in item])
        return fresh

    def _swap_closure(
        self,
        fresh: list[frozenset[int]],
        expansion: _Expansion,
        relevant: frozenset[int],
        seen: set[frozenset[int]],
        found: list[frozenset[int]],
        act: int,
        stats: dict[str, float | int],
        guard: _Deadline,
    ) -> None:
        """Every root diagnosis reachable from ``fresh`` by swapping one root at a time.

        Each swap is checked by simulation (:meth:`FaultSimulator.swaps`, exact
        at minimum cardinality); what it finds is blocked in the solver, so SAT
        is left to find a diagnosis no swap reaches and to prove none is left.
        Large ambiguity groups are mostly such swap classes (equivalent faults
        in different places), found here in one wide simulation per few
        hundred diagnoses instead of one SAT call each.
        """
        simulator = self.simulator
        if simulator is None:
            return
        candidates = sorted(relevant)
        frontier = fresh
        while frontier and not guard.expired():
            step = frontier[:1024]
            frontier = frontier[1024:]
            swapped = simulator.swaps(expansion[0], step, candidates, expired=guard.expired)
            new = self._record(swapped, seen, found, act)
            stats["swapped"] = int(stats.get("swapped", 0)) + len(new)
            frontier.extend(new)

    def _frontier(self, ctx: FaultContext, relevant: frozenset[int], expanded: set[int]) -> frozenset[int]:
        """The fewest roots not yet expanded that every remaining three-root diagnosis must touch.

        Every diagnosis holds an abnormal gate in the cone of each observed net
        that differs from the prediction (with that cone normal, the net takes
        its predicted value); at roots only, a root of that cone.  A diagnosis
        through an expanded root is already found, so every other one holds a
        root of ``cone(w) - expanded`` for each wrong net w: the smallest such
        set is returned.  Once each of its roots is expanded, every three-root
        diagnosis is found.
        """
        reach, wrong = ctx.reach, ctx.wrong
        best: frozenset[int] | None = None
        position = 0
        while wrong >> position:
            if wrong >> position & 1:
                cone = frozenset(c for c in relevant if c not in expanded and reach.get(c, 0) >> position & 1)
                if best is None or len(cone) < len(best):
                    best = cone
            position += 1
        return best if best is not None else frozenset()

    def _triples_through(
        self,
        diagnosis: frozenset[int],
        expansion: _Expansion,
        relevant: frozenset[int],
        expanded: set[int],
        stats: dict[str, float | int],
        guard: _Deadline,
        seen: set[frozenset[int]],
        found: list[frozenset[int]],
        act: int,
    ) -> None:
        """Record every three-root diagnosis through a member of ``diagnosis``, by simulation.

        At minimum cardinality 3 every faulty gate inverts its output, so the
        diagnoses {x, a, b} are the double faults of the circuit with x
        inverted (:meth:`FaultSimulator.with_base` and ``pairs``); one pair search
        per member finds all of them at once, where SAT would need one call
        each, and :meth:`FaultSimulator.iter_triples` runs the pair searches of
        many members side by side.  A member joins ``expanded`` only when its
        search ran to the end, so every three-root diagnosis through a member
        of ``expanded`` is found: through an earlier one, or by this call, whose
        candidates are the roots not yet expanded.  What is found is recorded
        chunk by chunk (not blocked: the members' assumptions block it), so
        nothing is left to build once the deadline has passed.
        """
        simulator = self.simulator
        if simulator is None:
            return
        bases = sorted(diagnosis - expanded)
        done = 0
        # SAT alone goes on past the deadline; it sees the deadline too.
        for chunk, through in simulator.iter_triples(
            expansion[0], bases, set(relevant - expanded), expired=guard.expired
        ):
            self._record(chunk, seen, found, act, block=False, expired=guard.expired)
            done = through
        expanded.update(bases[:done])
        stats["expanded"] = int(stats.get("expanded", 0)) + done

    def _result(
        self, group: Group, complete: bool, start: float, calls_before: int, stats: dict[str, float | int], level: int
    ) -> EngineResult:
        stats["sat_calls"] = self.sat_calls - calls_before
        if complete or len(group.products) < 1024:
            stats["cardinality"] = min((p.cardinality for p in group.products), default=level)
        else:  # cut short: `level` is the smallest cardinality found (no scan past the deadline)
            stats["cardinality"] = level
        stats["size"] = group.size
        stats["seconds"] = time.perf_counter() - start
        return EngineResult(group, complete=complete, engine=self.name, stats=stats)


class PlainRc2Engine:
    """The peer baseline: a fresh RC2 per scenario, straightforward encoding, no reductions."""

    name = "rc2-plain"

    def __init__(self, theory: Theory) -> None:
        self.theory = theory

    def diagnose(
        self,
        observations: Observations,
        *,
        all_minimal: bool = False,
        max_card: int | None = None,
        deadline: float | None = None,
    ) -> EngineResult:
        start = time.perf_counter()
        theory = self.theory
        wcnf = WCNF()
        for clause in theory.clauses:
            wcnf.append(list(clause))
        for name, value in observations.items():
            wcnf.append([theory.index[name] if value else -theory.index[name]])
        for atom in theory.ab:
            wcnf.append([-atom], weight=1)
        found: list[frozenset[int]] = []
        complete = True
        calls = 0
        best: int | None = None
        with RC2(wcnf) as rc2:
            while True:
                if deadline is not None and time.perf_counter() >= deadline:
                    complete = False
                    break
                model = rc2.compute()
                calls += 1
                if model is None:
                    break
                cost = rc2.cost
                if max_card is not None and cost > max_card:
                    break
                if best is None:
                    best = cost
                if cost > best and not all_minimal:
                    break
                diagnosis = frozenset(c for c, atom in enumerate(theory.ab) if model[atom - 1] > 0)
                found.append(diagnosis)
                rc2.add_clause([-theory.ab[c] for c in diagnosis])
                if not diagnosis:
                    break
        return EngineResult.of(
            found,
            complete=complete,
            engine=self.name,
            stats={"seconds": time.perf_counter() - start, "maxsat_calls": calls},
        )
