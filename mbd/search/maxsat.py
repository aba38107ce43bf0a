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
     (:meth:`MaxSatEngine._triples_through`).

Every reduction keeps the answer exact; each is argued where it is applied.
"""

from __future__ import annotations

import threading
import time
from typing import Callable

from pysat.card import ITotalizer
from pysat.examples.rc2 import RC2
from pysat.formula import WCNF
from pysat.solvers import Solver

from mbd.circuits.netlist import Circuit, circuit_of
from mbd.circuits.parallel import FaultSimulator
from mbd.logic.theory import Theory
from mbd.search.engine import EngineResult, Observations
from mbd.logic.groups import Group, Product

__all__ = ["MaxSatEngine", "PlainRc2Engine", "DEFAULT_SOLVER", "PREBUILT_BOUND", "FRONTIER"]

#: The incremental SAT solver (python-sat name).  Glucose 4, MiniSat 2.2, CaDiCaL 1.5.3 and
#: MapleChrono measured within 30% of each other on the shared DXC scenarios (0.18-0.28 s).
DEFAULT_SOLVER = "glucose4"
#: At minimum cardinality 3, a frontier of at most this many roots is covered by simulation
#: (one pair search each, tens of milliseconds on the largest ISCAS circuit) rather than
#: left to SAT (whose last call, proving that no other diagnosis is left, takes seconds there).
FRONTIER = 48
#: The cardinality bound the totalizer covers from the start (raising it later is one step
#: that no deadline can interrupt; DXC scenarios rarely go past it).
PREBUILT_BOUND = 7


class _Deadline:
    """Interrupts a solver at a ``time.perf_counter()`` deadline (one timer per diagnosis)."""

    def __init__(self, solver: Solver, deadline: float | None) -> None:
        self.solver = solver
        self.deadline = deadline
        self.timer: threading.Timer | None = None

    def __enter__(self) -> "_Deadline":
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
        self._expansion: tuple[object, dict[int, int]] | None = None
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
                self.solver.append_formula(self.totalizer.cnf.clauses[-self.totalizer.nof_new:])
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

    def _by_simulation(self, observations: Observations, stats: dict[str, float | int],
                       pairs: bool, expired: Callable[[], bool]) -> tuple[Group | None, int, bool]:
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
        checks = [(index[name], bool(value)) for name, value in observations.items()
                  if index[name] in circuit.driver]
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
    def diagnose(self, observations: Observations, *, all_minimal: bool = False,
                 max_card: int | None = None, deadline: float | None = None) -> EngineResult:
        """Every minimum-cardinality diagnosis (or every minimal one with ``all_minimal``).

        Every step checks ``deadline``: simulation between two wide passes, SAT
        by an interrupt, the expansion between two regions; past it the
        diagnoses found so far are returned with ``complete=False``.
        """
        start = time.perf_counter()
        calls_before = self.sat_calls
        stats: dict[str, float | int] = {}

        def expired() -> bool:
            return deadline is not None and time.perf_counter() >= deadline

        theory = self.theory
        obs_lits = [theory.index[name] if value else -theory.index[name]
                    for name, value in observations.items()]
        limit = len(self.ab) if max_card is None else max_card
        quick, lower, settled = self._by_simulation(
            observations, stats, pairs=not all_minimal and limit >= 2, expired=expired)
        if quick is not None and lower == 0:  # nothing is wrong
            return self._result(quick, True, start, calls_before, stats, lower)
        if not all_minimal and lower > limit:  # the minimum cardinality exceeds the limit
            return self._result(Group(), False, start, calls_before, stats, lower)
        if quick is not None and (not all_minimal or limit <= 1):
            return self._result(quick if lower <= limit else Group(), settled, start, calls_before,
                                stats, lower)
        found: list[frozenset[int]] = []
        self._plain: list[Product] = []  # found, each as a product of singletons
        complete = True
        observed = frozenset(theory.index[name] for name in observations)
        relevant = self._relevant(observed)
        stats["relevant"] = len(relevant)
        expansion = self._expansion if not all_minimal else None
        if expansion is not None:
            # Minimum cardinality only: search diagnoses made of dominator-region roots
            # and expand them afterwards (argued at FaultSimulator.expand).
            root = expansion[1]
            relevant = frozenset(c for c in relevant if root.get(c, c) == c)
            stats["roots"] = len(relevant)
        fixed = [-self.ab[c] for c in range(len(self.ab)) if c not in relevant]
        self.top += 1
        act = self.top  # activation literal of this scenario's blocking clauses
        for diagnosis in (quick.sets() if quick is not None else ()):  # single faults (all_minimal)
            found.append(diagnosis)
            self._plain.append(Product(tuple((c,) for c in sorted(diagnosis))))
            self.solver.add_clause([-act] + [-self.ab[c] for c in diagnosis])
        level = 2 if quick is not None else lower
        seen: set[frozenset[int]] = set(found)
        expanded: set[int] = set()  # roots every three-root diagnosis through which is found
        by_member = expansion is not None and not all_minimal
        with _Deadline(self.solver, deadline) as guard:
            while level <= limit:
                bound = self._at_most(level)
                base = obs_lits + fixed + [act]
                if by_member and level == 3:
                    frontier = self._frontier(expansion[0], relevant, expanded)  # type: ignore[index]
                    if len(frontier) <= FRONTIER:
                        # Covering the frontier settles level 3 without another SAT call.
                        batch = self._triples_through(frontier, expansion, relevant, expanded,  # type: ignore[arg-type]
                                                      stats, guard)
                        self._record(batch, seen, found, act, block=False)
                        if not frontier <= expanded:
                            complete = False
                            break
                        stats["covered"] = len(frontier)
                        if found:
                            break
                        level += 1
                        continue
                    base += [-self.ab[c] for c in sorted(expanded)]
                assumptions = base + ([bound] if bound is not None else [])
                answer = self._solve(assumptions, guard)
                if answer is None:
                    complete = False
                    break
                if not answer:
                    if found and not all_minimal:
                        break
                    if all_minimal:
                        # every minimal diagnosis is blocked once no model is left at any cardinality
                        rest = self._solve(base, guard)
                        if rest is None:
                            complete = False
                            break
                        if not rest:
                            break
                    level += 1
                    continue
                model = self.solver.get_model()
                diagnosis = frozenset(c for c in relevant if model[self.ab[c] - 1] > 0)
                # With sum AB <= level and no diagnosis below `level` left unblocked, the
                # true AB atoms are a diagnosis (weak fault model: these gates abnormal, the
                # rest normal is exactly this model) of cardinality `level`, and minimal.
                batch = [diagnosis]
                if by_member and level == 3:
                    batch += self._triples_through(diagnosis, expansion, relevant, expanded, stats, guard)  # type: ignore[arg-type]
                    # Every diagnosis through an expanded root is found: the assumption
                    # "not AB(root)" blocks them all, so no clause per diagnosis is added,
                    # except for this one when none of its roots could be expanded.
                    self._record(batch, seen, found, act, block=not diagnosis & expanded)
                    continue
                fresh = self._record(batch, seen, found, act)
                if by_member:
                    self._swap_closure(fresh, expansion, relevant, seen, found, act, stats, guard)  # type: ignore[arg-type]
            else:
                if level > limit and not all_minimal and not found:
                    complete = False
        self.solver.add_clause([-act])  # retire this scenario's blocking clauses
        if expired():
            # Out of time: hand over the diagnoses as found, each already a product (built
            # by _record while there was time), so nothing here grows with their number.
            group = Group(tuple(self._plain), len(self._plain))
            complete = False
            if found:
                level = min(map(len, found))
        elif expansion is not None and found and self.simulator is not None:
            smallest = min(len(x) for x in found)
            tops = [d for d in found if len(d) == smallest]
            products, done = self.simulator.expand(expansion[0], tops, expansion[1], expired,  # type: ignore[arg-type]
                                                   plain=[p for p in self._plain if p.cardinality == smallest])
            group = Group.merged(products, expired)
            complete = complete and done
            stats["top_level"] = len(tops)
        else:
            group = Group.of(found, expired)
            complete = complete and not expired()
        self._plain = []
        return self._result(group, complete, start, calls_before, stats, level)

    def _record(self, batch: list[frozenset[int]], seen: set[frozenset[int]],
                found: list[frozenset[int]], act: int, block: bool = True) -> list[frozenset[int]]:
        """Add the new diagnoses of ``batch`` (and block them in the solver); the new ones."""
        fresh = []
        for item in batch:
            if item not in seen:
                seen.add(item)
                found.append(item)
                fresh.append(item)
                self._plain.append(Product(tuple((c,) for c in sorted(item))))
                if block:
                    self.solver.add_clause([-act] + [-self.ab[c] for c in item])
        return fresh

    def _swap_closure(self, fresh: list[frozenset[int]], expansion: tuple[object, dict[int, int]],
                      relevant: frozenset[int], seen: set[frozenset[int]], found: list[frozenset[int]],
                      act: int, stats: dict[str, float | int], guard: _Deadline) -> None:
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
            swapped = simulator.swaps(expansion[0], step, candidates,  # type: ignore[arg-type]
                                      expired=guard.expired)
            new = self._record(swapped, seen, found, act)
            stats["swapped"] = int(stats.get("swapped", 0)) + len(new)
            frontier.extend(new)

    def _frontier(self, ctx: object, relevant: frozenset[int], expanded: set[int]) -> frozenset[int]:
        """The fewest roots not yet expanded that every remaining three-root diagnosis must touch.

        Every diagnosis holds an abnormal gate in the cone of each observed net
        that differs from the prediction (with that cone normal, the net takes
        its predicted value); at roots only, a root of that cone.  A diagnosis
        through an expanded root is already found, so every other one holds a
        root of ``cone(w) - expanded`` for each wrong net w: the smallest such
        set is returned.  Once each of its roots is expanded, every three-root
        diagnosis is found.
        """
        reach: dict[int, int] = ctx.reach  # type: ignore[attr-defined]
        wrong: int = ctx.wrong  # type: ignore[attr-defined]
        best: frozenset[int] | None = None
        position = 0
        while wrong >> position:
            if wrong >> position & 1:
                cone = frozenset(c for c in relevant if c not in expanded and reach.get(c, 0) >> position & 1)
                if best is None or len(cone) < len(best):
                    best = cone
            position += 1
        return best if best is not None else frozenset()

    def _triples_through(self, diagnosis: frozenset[int], expansion: tuple[object, dict[int, int]],
                         relevant: frozenset[int], expanded: set[int],
                         stats: dict[str, float | int], guard: _Deadline) -> list[frozenset[int]]:
        """Every three-root diagnosis through a member of ``diagnosis``, by simulation.

        At minimum cardinality 3 every faulty gate inverts its output, so the
        diagnoses {x, a, b} are the double faults of the circuit with x
        inverted (:meth:`FaultSimulator.with_base` and ``pairs``); one call per
        member finds all of them at once, where SAT would need one call each.
        A member joins ``expanded`` only when its call ran to the end, so
        every three-root diagnosis through a member of ``expanded`` is found:
        through an earlier one, or by this call, whose candidates are the
        roots not yet expanded.
        """
        simulator = self.simulator
        if simulator is None:
            return []
        ctx = expansion[0]
        out: list[frozenset[int]] = []
        for x in sorted(diagnosis - expanded):
            if guard.expired():  # SAT alone goes on; it sees the deadline too
                break
            pairs = simulator.pairs(simulator.with_base(ctx, frozenset({x})),  # type: ignore[arg-type]
                                    candidates=set(relevant - expanded - {x}), expired=guard.expired)
            if pairs is None:
                continue
            expanded.add(x)
            stats["expanded"] = int(stats.get("expanded", 0)) + 1
            out.extend(frozenset({x}) | pair for pair in pairs)
        return out

    def _result(self, group: Group, complete: bool, start: float,
                calls_before: int, stats: dict[str, float | int], level: int) -> EngineResult:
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

    def diagnose(self, observations: Observations, *, all_minimal: bool = False,
                 max_card: int | None = None, deadline: float | None = None) -> EngineResult:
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
        return EngineResult.of(found, complete=complete, engine=self.name,
                            stats={"seconds": time.perf_counter() - start, "maxsat_calls": calls})
