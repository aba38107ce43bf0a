"""Compile a :class:`~mbd.models.model.Model` into a :class:`~mbd.logic.theory.Theory`.

SAM components follow the seed's computeModel and computeOBSModel (Section 6.2)
as docs/contracts.md section 1 fixes them, steps 1-5:

1. ``not AB(x) implies ok_num_processes(x)`` for every component x;
2. ``not AB(x) and ok(e'1) and ... implies ok(e)`` for every e in out(x), over in(x, e);
3. ``correct(e) implies ok(e)`` and ``not correct(e) implies not ok(e)`` for every connection;
4. ``correct(e1) and ... and correct(ek) implies not AB(x)`` over out(x), only for an x
   with at least one output; where x declares ``processes``, the antecedent also holds
   ``correct_processes(x)``: a component is exonerated only when everything observed
   of it is correct.  The seed adds the clause for every x; for an x without outputs
   the empty conjunction would assert ``not AB(x)`` outright and x could never be
   diagnosed.  Without ``correct_processes(x)`` a process too many while the outputs
   stay correct (the seed's spawned-process fault, Section 6.5) would contradict the
   model whatever is assumed faulty;
5. ``correct_processes(x) implies ok_num_processes(x)`` and
   ``not correct_processes(x) implies not ok_num_processes(x)``.  The seed's step 4 gives
   only the first direction; with only that a process observer could never raise a
   conflict, so the second mirrors step 3.

Typed components contribute their type's rules guarded by ``not AB(x)``; guarded
``<rule component="x">`` rules likewise; unguarded rules as they stand; gates their
weak-fault-model clauses (:mod:`mbd.models.gates`); value components a
:class:`~mbd.logic.theory.ValueConstraint`.
"""

from __future__ import annotations

from mbd.errors import ModelError, quoted
from mbd.logic.formula import to_clauses
from mbd.logic.theory import Theory, ValueConstraint
from mbd.models.gates import encode_gate
from mbd.models.model import GATE_TYPES, VALUE_TYPES, Model

__all__ = ["compile_model", "sam_clauses_text", "CONNECTION", "PROCESSES"]

#: Kinds of software observation (:attr:`mbd.logic.theory.Theory.observation_kinds`).
CONNECTION = "connection"
PROCESSES = "processes"


def compile_model(model: Model) -> Theory:
    """The theory of a model: clauses over atoms, one AB atom per component."""
    theory = Theory(name=model.name)
    for name in model.components:
        theory.add_component(name)
    for net in (*model.inputs, *model.outputs):
        theory.atom(net)  # a circuit's ports are atoms even where no gate reads them
    sam = [c for c in model.components.values() if c.type is None]
    for component in sam:
        ab = theory.ab[theory.component_index[component.name]]
        # step 1
        with theory.origin("processes", component.name):
            theory.add_clause((ab, theory.atom(f"ok_num_processes({component.name})")))
        # step 2
        for output in component.outputs:
            body = [-theory.atom(f"ok({e})") for e in output.inputs]
            with theory.origin("output", component.name, output.connection):
                theory.add_clause((ab, *body, theory.atom(f"ok({output.connection})")))
    # step 3
    for connection in model.connections:
        ok = theory.atom(f"ok({connection})")
        correct = theory.atom(f"correct({connection})")
        theory.observation_kinds[f"correct({connection})"] = CONNECTION
        with theory.origin("observer", connection):
            theory.add_clause((-correct, ok))
            theory.add_clause((correct, -ok))
    for component in sam:
        ab = theory.ab[theory.component_index[component.name]]
        # step 4
        if component.outputs:
            observed = [-theory.atom(f"correct({o.connection})") for o in component.outputs]
            if component.processes is not None:
                observed.append(-theory.atom(f"correct_processes({component.name})"))
            with theory.origin("exonerate", component.name):
                theory.add_clause((*observed, -ab))
        # step 5
        okp = theory.atom(f"ok_num_processes({component.name})")
        cp = theory.atom(f"correct_processes({component.name})")
        theory.observation_kinds[f"correct_processes({component.name})"] = PROCESSES
        with theory.origin("process-observer", component.name):
            theory.add_clause((-cp, okp))
            theory.add_clause((cp, -okp))
    for number, rule in enumerate(model.rules):
        try:
            clauses = to_clauses(rule.formula, theory.atom, lambda: theory.fresh("_r"))  # type: ignore[arg-type]
        except ModelError as error:
            where = rule.location
            raise ModelError(
                f"{error.message}: {quoted(rule.text)}", where.source if where else None, where.line if where else None
            ) from None
        if rule.guard is not None:
            ab = theory.ab[theory.component_index[rule.guard]]
            clauses = [(ab, *c) for c in clauses]
        with theory.origin("rule", str(number)):
            theory.add_clauses(clauses)
    for component in model.components.values():
        if component.type in GATE_TYPES:
            with theory.origin("gate", component.name):
                encode_gate(theory, component)
        elif component.type in VALUE_TYPES:
            ports = component.ports
            theory.values.append(
                ValueConstraint(
                    theory.component_index[component.name], component.type, ports["in1"], ports["in2"], ports["out"]
                )
            )
            theory.value_ports.update((ports["in1"], ports["in2"], ports["out"]))
    return theory


def sam_clauses_text(theory: Theory) -> list[str]:
    """Each clause as a readable implication, normal assumptions written ``not AB(x)``."""
    abs_ = theory.ab_atoms()
    lines = []
    for clause in theory.clauses:
        body: list[str] = []
        head: list[str] = []
        for lit in clause:
            atom = abs(lit)
            name = theory.atoms[atom]
            if atom in abs_:
                # AB(x) in a clause reads as premise "not AB(x)"; -AB(x) as conclusion "not AB(x)"
                (body if lit > 0 else head).append(f"not {name}")
            elif lit < 0:
                body.append(name)
            else:
                head.append(name)
        left = " and ".join(body) if body else "true"
        right = " or ".join(head) if head else "false"
        lines.append(right if not body else f"{left} implies {right}")
    return lines
