"""Scenario generation for the DXC circuits, with ground truth by exhaustive search.

:func:`exhaustive_group` is the slow, independent reference: it enumerates gate
sets by increasing cardinality and checks each by simulation with every
possible output value of its gates (weak fault model: a set D is a diagnosis
iff some choice of outputs for the gates of D makes every observed net match).
It shares nothing with the SAT engines but the netlist.  Two facts prune it
without losing a diagnosis: a gate that reaches no observed net is in no
minimal diagnosis (cone of influence, see :mod:`mbd.search.maxsat`), and every
wrong observed net must be reachable from some gate of D (otherwise all its
drivers are normal and it keeps its predicted value); so the search picks the
next gate from the fan-in cone of a wrong net that D does not reach yet, and
the last gate of D is tried for all candidates at once, one per simulation
lane.

:func:`generate_scenarios` injects k faults (output inverted) at random gates
under random inputs, keeps the scenarios in which some output shows the fault,
and writes the ground truth, as the DXC'26 scenario generator does for the
shared circuits.
"""

from __future__ import annotations

import itertools
import random
from dataclasses import dataclass
from typing import Iterable, Sequence

from mbd.circuits.netlist import Circuit, circuit_of, compile_circuit
from mbd.circuits.scoring import m_utl
from mbd.logic.theory import Theory
from mbd.models.model import Model

__all__ = ["exhaustive_group", "BudgetExceeded", "GeneratedScenario", "generate_scenarios", "scenario_text"]


class BudgetExceeded(Exception):
    """The exhaustive search needed more simulations than allowed."""


def _reach(circuit: Circuit, observed: Sequence[int]) -> dict[int, int]:
    """Component -> bit mask of the observed atoms reachable from its output."""
    position = {atom: i for i, atom in enumerate(observed)}
    reach: dict[int, int] = {}
    for component in reversed(circuit.order):
        out = circuit.gates[component].output
        mask = 1 << position[out] if out in position else 0
        for reader in circuit.readers.get(out, ()):
            mask |= reach[reader]
        reach[component] = mask
    return reach


def exhaustive_group(
    circuit: Circuit, inputs: dict[int, int], observed: dict[int, int], max_card: int, budget: int = 50_000_000
) -> tuple[list[frozenset[int]], int] | None:
    """Every minimum-cardinality diagnosis up to ``max_card`` (None if there is none).

    ``inputs`` are the primary input values, ``observed`` the observed values
    of driven nets.  Raises :class:`BudgetExceeded` after ``budget`` simulations.
    """
    atoms = [a for a in observed if a in circuit.driver]
    predicted = circuit.simulate(inputs)
    wrong = 0
    for i, atom in enumerate(atoms):
        if predicted[atom] != observed[atom]:
            wrong |= 1 << i
    if not wrong:
        return [frozenset()], 0
    reach = _reach(circuit, atoms)
    relevant = [c for c in circuit.order if reach[c]]
    cones = {i: [c for c in relevant if reach[c] >> i & 1] for i in range(len(atoms)) if wrong >> i & 1}
    spent = [0]

    def lanes_ok(chosen: tuple[int, ...], lanes: list[int]) -> int:
        width = len(lanes)
        full = (1 << width) - 1
        words = {a: (full if v else 0) for a, v in inputs.items()}
        ok_any = 0
        for values in itertools.product((0, full), repeat=len(chosen) + 1):
            spent[0] += len(circuit.steps)
            if spent[0] > budget:
                raise BudgetExceeded
            forced = {c: (full, v) for c, v in zip(chosen, values)}
            for lane, component in enumerate(lanes):
                forced[component] = (1 << lane, values[-1])
            result = circuit.simulate(words, width, forced=forced)
            ok = full
            for atom in atoms:
                ok &= result[atom] if observed[atom] else ~result[atom] & full
                if not ok:
                    break
            ok_any |= ok
            if ok_any == full:
                break
        return ok_any

    for k in range(1, max_card + 1):
        found: set[frozenset[int]] = set()

        def extend(chosen: tuple[int, ...]) -> None:
            covered = 0
            for c in chosen:
                covered |= reach[c]
            uncovered = wrong & ~covered
            if uncovered:
                best = min((i for i in cones if uncovered >> i & 1), key=lambda i: len(cones[i]))
                pool = [c for c in cones[best] if c not in chosen]
            else:
                pool = [c for c in relevant if c not in chosen]
            if len(chosen) == k - 1:
                # The last gate must cover everything still uncovered.
                lanes = [c for c in pool if reach[c] & uncovered == uncovered and frozenset((*chosen, c)) not in found]
                if not lanes:
                    return
                ok = lanes_ok(chosen, lanes)
                for lane, component in enumerate(lanes):
                    if ok >> lane & 1:
                        found.add(frozenset((*chosen, component)))
                return
            for c in pool:
                extend((*chosen, c))

        extend(())
        if found:
            return sorted(found, key=sorted), k
    return None


@dataclass
class GeneratedScenario:
    """One generated scenario, in the DXC system's port and gate names."""

    name: str
    nominal: dict[str, bool]
    faults: list[str]
    observed: dict[str, bool]
    truth: list[frozenset[str]]
    min_card: int
    gates: int


def scenario_text(s: GeneratedScenario) -> str:
    """The ``.scn`` text of a generated scenario (the DXC'26 statement layout)."""

    def sensors(values: dict[str, bool]) -> str:
        return ", ".join(f"{k} = {'true' if v else 'false'}" for k, v in values.items())

    groups = ", ".join("{ " + ", ".join(sorted(d)) + " }" for d in sorted(s.truth, key=sorted))
    factor = m_utl(s.truth, s.truth, s.gates)
    faults = ", ".join(f"{g} = faulty" for g in s.faults)
    return (
        f"sensors @0 {{ {sensors(s.nominal)} }};\n"
        f"faultInjection @5000 isInjection = true, fault = {{ {faults} }}, parameters = {{}};\n"
        f"sensors @6000 {{ {sensors(s.observed)} }};\n"
        f"ambiguityGroup @7000 size = {len(s.truth)}, minCardinality = {s.min_card}, "
        f"diagnoses = {{ {groups} }};\n\n"
        f"normalizationFactor = {factor:.10f};\n"
    )


def _port_order(model: Model) -> list[str]:
    def key(name: str) -> tuple[int, int]:
        digits = "".join(ch for ch in name if ch.isdigit())
        return (0 if name.startswith("i") else 1, int(digits) if digits else 0)

    return sorted((*model.inputs, *model.outputs), key=key)


def generate_scenarios(
    model: Model,
    count: int,
    seed: int,
    cards: Iterable[int] = (1, 2),
    budget: int = 20_000_000,
    attempts: int = 2000,
    min_card: int = 0,
) -> list[GeneratedScenario]:
    """``count`` scenarios with 1, 2, ... injected faults (cycling through ``cards``).

    Deterministic for a given seed: a draw whose fault does not show at the
    outputs, or whose ground truth would need more than ``budget``
    gate evaluations, is skipped and the next draw is taken.
    """
    theory: Theory = compile_circuit(model)
    circuit = circuit_of(theory)
    if circuit is None:
        raise ValueError(f"{model.name}: not a gates-only acyclic circuit")
    rng = random.Random(seed)
    ports = _port_order(model)
    gate_names = list(model.components)
    plan = list(cards)
    out: list[GeneratedScenario] = []
    tries = 0
    while len(out) < count and tries < attempts:
        tries += 1
        k = plan[len(out) % len(plan)]
        inputs = {theory.index[p]: rng.getrandbits(1) for p in model.inputs if p in theory.index}
        faults = sorted(rng.sample(gate_names, k), key=lambda g: (len(g), g))
        flips = {theory.component_index[g]: 1 for g in faults}
        nominal = circuit.simulate(inputs)
        faulty = circuit.simulate(inputs, flips=flips)
        driven = [theory.index[p] for p in model.outputs if theory.index.get(p) in circuit.driver]
        if all(nominal[a] == faulty[a] for a in driven):
            continue
        observed = {a: faulty[a] for a in driven}
        try:
            group = exhaustive_group(circuit, inputs, observed, k, budget)
        except BudgetExceeded:
            continue
        assert group is not None, "the injected faults are a diagnosis"
        if group[1] < min_card:
            continue

        def reading(values: dict[int, int], port: str) -> bool:
            atom = theory.index[port]
            return bool(values.get(atom, inputs.get(atom, 0)))

        unread_value = {
            p: bool(rng.getrandbits(1))
            for p in ports
            if theory.index[p] not in circuit.driver and theory.index[p] not in inputs
        }
        out.append(
            GeneratedScenario(
                name=f"{model.name}.{len(out):03d}",
                nominal={p: unread_value.get(p, reading(nominal, p)) for p in ports},
                faults=faults,
                observed={p: unread_value.get(p, reading(faulty, p)) for p in ports},
                truth=[frozenset(theory.components[c] for c in d) for d in group[0]],
                min_card=group[1],
                gates=len(gate_names),
            )
        )
    return out
