"""Why each component is suspected: the conflicts behind a diagnosis, in words.

A diagnosis is a minimal hitting set of the minimal conflicts (Reiter 1987,
Theorem 4.4; the seed's Section 6.1): a component is suspected because it is in
a conflict, a set of components that cannot all work given the observations.
This module says, for each conflict, *which* observations and *which* parts of
the model make it one, as a chain a robot engineer can check by hand:

    correct(CAN_1) is true; correct(MotionDelta) is false; MotionDelta is an
    output of MO with input CAN_1; so MO is faulty

The observations are taken as true: the model says ``correct(e)`` exactly when ``e`` is ok
(step 3 of "What a SAM compiles to", docs/contracts.md section 1), and observers are no
components, so no diagnosis can blame one; a chain ends in the components it can blame.

How the chain is found:

- For clause models, the observations and clauses behind a conflict C are a
  minimal unsatisfiable subset (MUS) of ``SD ∪ OBS ∪ {not AB(c) | c ∈ C}``: python-sat's
  unsat core under one selector per clause and per observation, shrunk by
  deletion (Marques-Silva's deletion-based MUS extraction), so every
  statement shown is needed.  Unit propagation over that subset orders it into
  a derivation; for Horn theories (every SAM) it reaches the contradiction,
  since unit resolution is complete for Horn clauses (Dowling and Gallier 1984).
- Each clause carries the label the compiler gave it (``Theory.origins``), so it
  is said in the words of the model ("MotionDelta is an output of MO with input
  CAN_1"), never as compiled clauses.
- For value components (adders, multipliers; Section 6.1.2) the chain is the
  value propagation itself, each derived value with the component and the
  values it came from, ending in the port that gets two different values.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from fractions import Fraction
from typing import Any, Mapping, Sequence

from mbd.logic.theory import Clause, Theory, ValueConstraint
from mbd.models.model import Model
from mbd.models.observations import Observations
from mbd.search.diagnose import Diagnoser, DiagnosisResult

__all__ = ["Step", "ConflictExplanation", "Explanation", "explain", "explain_conflict", "render_explanation"]


@dataclass(frozen=True)
class Step:
    """One line of a chain: an observation, an assumption, or a part of the model and what follows.

    ``kind`` is ``observed``, ``assumed``, ``model`` or ``values``; ``origin`` the
    compiler's label of the model part (empty for observations and assumptions).
    """

    kind: str
    text: str
    concludes: str = ""
    origin: tuple[str, ...] = ()

    def to_json(self) -> dict[str, Any]:
        data: dict[str, Any] = {"kind": self.kind, "text": self.text}
        if self.concludes:
            data["concludes"] = self.concludes
        if self.origin:
            data["origin"] = list(self.origin)
        return data


@dataclass(frozen=True)
class ConflictExplanation:
    """Why ``components`` cannot all work: the observations, the model parts, the chain."""

    components: tuple[str, ...]
    observations: Mapping[str, Any]
    steps: tuple[Step, ...]
    summary: str

    def to_json(self) -> dict[str, Any]:
        return {
            "components": list(self.components),
            "observations": {k: _json_value(v) for k, v in self.observations.items()},
            "rules": [s.text for s in self.steps if s.kind in ("model", "values")],
            "steps": [s.to_json() for s in self.steps],
            "summary": self.summary,
        }


@dataclass(frozen=True)
class Explanation:
    """A diagnosis with, for each suspected component, the conflicts it is in."""

    result: DiagnosisResult
    conflicts: tuple[ConflictExplanation, ...]
    suspects: Mapping[str, tuple[int, ...]] = field(default_factory=dict)

    def to_json(self, max_diagnoses: int | None = None) -> dict[str, Any]:
        """The contract's object (``max_diagnoses`` as there) with ``explanation`` added."""
        data = self.result.to_json(max_diagnoses)
        listed = data["diagnoses"]
        data["explanation"] = {
            "conflicts": [c.to_json() for c in self.conflicts],
            "components": {
                name: {"conflicts": list(indices), "diagnoses": [d for d in listed if name in d]}
                for name, indices in self.suspects.items()
            },
        }
        return data


def _json_value(value: Any) -> Any:
    if isinstance(value, Fraction):
        return int(value) if value.denominator == 1 else float(value)
    return value


def _number(value: Fraction) -> str:
    return str(value.numerator) if value.denominator == 1 else f"{value.numerator}/{value.denominator}"


# -- words for atoms and model parts ---------------------------------------------------------


def _inner(atom: str, prefix: str) -> str | None:
    if atom.startswith(prefix + "(") and atom.endswith(")"):
        return atom[len(prefix) + 1 : -1]
    return None


def _literal_words(theory: Theory, literal: int) -> str:
    """A literal in words: "MO works", "MotionDelta is not ok", "correct(CAN_1) is true"."""
    atom = theory.atoms[abs(literal)]
    positive = literal > 0
    ab = _inner(atom, "AB")
    if ab is not None:
        return f"{ab} is faulty" if positive else f"{ab} works"
    ok = _inner(atom, "ok")
    if ok is not None:
        return f"{ok} is ok" if positive else f"{ok} is not ok"
    procs = _inner(atom, "ok_num_processes")
    if procs is not None:
        return f"{procs} runs its expected processes" if positive else f"{procs} does not run its expected processes"
    return f"{atom} is {'true' if positive else 'false'}"


def _join(names: Sequence[str]) -> str:
    names = list(names)
    if len(names) <= 1:
        return "".join(names)
    return ", ".join(names[:-1]) + " and " + names[-1]


def _model_words(model: Model | None, theory: Theory, origin: tuple[str, ...], clause: Clause) -> tuple[str, str]:
    """(the sentence, its short form for the summary) for a labelled clause."""
    kind = origin[0] if origin else ""
    if kind == "output" and model is not None:
        _, name, connection = origin
        component = model.components.get(name)
        inputs: tuple[str, ...] = ()
        if component is not None:
            for output in component.outputs:
                if output.connection == connection:
                    inputs = output.inputs
        if inputs:
            s = "s" if len(inputs) > 1 else ""
            short = f"{connection} is an output of {name} with input{s} {_join(inputs)}"
            return (
                f"{short}: while {name} works and {_join(inputs)} {'are' if s else 'is'} ok, {connection} is ok",
                short,
            )
        short = f"{connection} is an output of {name}"
        return f"{short}: while {name} works, {connection} is ok", short
    if kind == "observer":
        e = origin[1]
        return f"the observer of {e} says whether {e} is ok: correct({e}) exactly when {e} is ok", ""
    if kind == "process-observer":
        x = origin[1]
        return (
            f"the process observer of {x} says whether {x} runs its expected processes: "
            f"correct_processes({x}) exactly when it does",
            "",
        )
    if kind == "processes":
        x = origin[1]
        return f"while {x} works it runs its expected processes", f"{x} runs its expected processes while it works"
    if kind == "exonerate":
        x = origin[1]
        return (
            f"when everything observed of {x} is correct, {x} works",
            f"{x} works when everything observed of it is correct",
        )
    if kind == "rule" and model is not None:
        rule = model.rules[int(origin[1])]
        text = re.sub(r"\bself\b", rule.guard, rule.text) if rule.guard else rule.text
        where = (
            f" ({rule.location.source.rsplit('/', 1)[-1]}:{rule.location.line})"
            if rule.location and rule.location.line
            else ""
        )
        guard = f", which holds while {rule.guard} works" if rule.guard else ""
        return f"the rule {text!r}{where}{guard}", f"the rule {text!r}{guard}"
    if kind == "gate" and model is not None:
        component = model.components[origin[1]]
        nets, out_net = list(component.gate_inputs), component.gate_output
        article = "an" if (component.type or "x")[0] in "aeiou" else "a"
        short = f"{component.name} is {article} {component.type} gate with inputs {_join(nets)} and output {out_net}"
        return f"{short}: while {component.name} works, {out_net} = {component.type}({', '.join(nets)})", short
    text = " or ".join(_literal_words(theory, lit) for lit in clause)
    return f"a clause of the model: {text}", text


# -- clause models: a minimal unsatisfiable subset, ordered by unit propagation --------------


def _mus(theory: Theory, observed: list[int], normals: list[int]) -> tuple[list[int], list[int]]:
    """(clause indices, observation literals) of a minimal subset inconsistent with ``normals``."""
    from pysat.solvers import Solver

    base = theory.num_atoms
    clause_sel = {i: base + 1 + i for i in range(len(theory.clauses))}
    obs_sel = {lit: base + 1 + len(theory.clauses) + j for j, lit in enumerate(observed)}
    with Solver(name="g4") as solver:
        for i, clause in enumerate(theory.clauses):
            solver.add_clause([*clause, -clause_sel[i]])
        for lit, sel in obs_sel.items():
            solver.add_clause([lit, -sel])
        selectors = list(clause_sel.values()) + list(obs_sel.values())
        if solver.solve(assumptions=normals + selectors):
            return [], []  # not a conflict under these observations
        core = set(solver.get_core() or []) - set(normals)
        kept = [s for s in selectors if s in core]
        index = 0
        while index < len(kept):  # deletion: drop what the contradiction does not need
            trial = kept[:index] + kept[index + 1 :]
            if solver.solve(assumptions=normals + trial):
                index += 1
            else:
                core = set(solver.get_core() or []) - set(normals)
                kept = [s for s in trial if s in core]
    chosen = set(kept)
    return ([i for i, s in clause_sel.items() if s in chosen], [lit for lit, s in obs_sel.items() if s in chosen])


def _clause_chain(
    model: Model | None, theory: Theory, conflict: Sequence[str], observations: Observations
) -> tuple[list[Step], list[str], dict[str, Any]]:
    normals = [theory.normal(theory.component_index[c]) for c in conflict]
    observed = [
        theory.index[a] if v else -theory.index[a]
        for a, v in observations.items()
        if isinstance(v, bool) and a in theory.index
    ]
    clauses, obs_lits = _mus(theory, observed, normals)
    # unit propagation over the subset, remembering what derived each literal
    reason: dict[int, tuple[str, int | None, list[int]]] = {}
    for lit in normals:
        reason[lit] = ("assumed", None, [])
    for lit in obs_lits:
        reason[lit] = ("observed", None, [])
    pending = list(clauses)
    contradiction: tuple[int, list[int]] | None = None
    progress = True
    while progress and contradiction is None:
        progress = False
        for i in list(pending):
            clause = theory.clauses[i]
            false = [lit for lit in clause if -lit in reason]
            if any(lit in reason for lit in clause):
                pending.remove(i)  # satisfied
                continue
            open_ = [lit for lit in clause if -lit not in reason]
            if not open_:
                contradiction = (i, [-lit for lit in false])
                break
            if len(open_) == 1:
                reason[open_[0]] = ("model", i, [-lit for lit in false])
                pending.remove(i)
                progress = True
    # the derivation behind the contradiction, premises first
    steps: list[Step] = []
    short: list[str] = []
    shown_lits: set[int] = set()
    shown_groups: set[tuple[str, ...]] = set()

    def show(lit: int) -> None:
        if lit in shown_lits:
            return
        shown_lits.add(lit)
        kind, index, premises = reason[lit]
        for premise in premises:
            show(premise)
        if kind == "observed":
            text = f"{theory.atoms[abs(lit)]} is {'true' if lit > 0 else 'false'}"
            steps.append(Step("observed", text + " (observed)"))
            short.append(text)
        elif kind == "assumed":
            steps.append(Step("assumed", f"suppose {_literal_words(theory, lit)}"))
        else:
            assert index is not None
            add_model(index, _literal_words(theory, lit))

    def add_model(index: int, concludes: str) -> None:
        origin = theory.origin_of(index)
        sentence, brief = _model_words(model, theory, origin, theory.clauses[index])
        steps.append(Step("model", sentence, concludes, origin))
        group = origin or ("clause", str(index))
        if brief and group not in shown_groups:
            short.append(brief)
        shown_groups.add(group)

    if contradiction is not None:
        index, premises = contradiction
        for premise in premises:
            show(premise)
        add_model(index, "contradiction")
    else:  # not Horn: no single chain; list what is needed
        for lit in obs_lits:
            show(lit)
        for index in clauses:
            add_model(index, "")
    observations_used = {theory.atoms[abs(lit)]: lit > 0 for lit in obs_lits}
    return steps, short, observations_used


# -- value models: the propagation itself ---------------------------------------------------


_SYMBOL = {"add": "+", "sub": "-", "mul": "×", "div": "/"}


def _value_chain(
    theory: Theory, conflict: Sequence[str], observations: Observations
) -> tuple[list[Step], list[str], dict[str, Any]] | None:
    normals = {theory.component_index[c] for c in conflict}
    observed = {p: Fraction(v) for p, v in observations.items() if p in theory.value_ports and not isinstance(v, bool)}
    derived: dict[str, tuple[Fraction, ValueConstraint | None, str, tuple[str, str]]] = {
        p: (v, None, "", ("", "")) for p, v in observed.items()
    }
    rules: list[tuple[ValueConstraint, str, tuple[str, str], str]] = []
    for c in theory.values:
        if c.component not in normals:
            continue
        if c.kind == "adder":
            rules += [
                (c, "add", (c.in1, c.in2), c.out),
                (c, "sub", (c.out, c.in1), c.in2),
                (c, "sub", (c.out, c.in2), c.in1),
            ]
        else:
            rules += [
                (c, "mul", (c.in1, c.in2), c.out),
                (c, "div", (c.out, c.in1), c.in2),
                (c, "div", (c.out, c.in2), c.in1),
            ]
    clash: tuple[str, Fraction, ValueConstraint, str, tuple[str, str]] | None = None
    progress = True
    while progress and clash is None:
        progress = False
        for c, op, (a, b), target in rules:
            if a not in derived or b not in derived:
                continue
            x, y = derived[a][0], derived[b][0]
            if op == "add":
                value: Fraction | None = x + y
            elif op == "sub":
                value = x - y
            elif op == "mul":
                value = x * y
            else:
                value = None if y == 0 else x / y
            if value is None:
                continue
            if target not in derived:
                derived[target] = (value, c, op, (a, b))
                progress = True
            elif derived[target][0] != value:
                clash = (target, value, c, op, (a, b))
                break
    if clash is None:
        return None
    steps: list[Step] = []
    short: list[str] = []
    shown: set[str] = set()
    used: dict[str, Any] = {}

    def line(c: ValueConstraint, op: str, args: tuple[str, str], target: str, value: Fraction) -> tuple[str, str]:
        name = theory.components[c.component]
        x, y = (derived[p][0] for p in args)
        sentence = (
            f"{name} is {'an' if c.kind == 'adder' else 'a'} {c.kind} ({c.out} = {c.in1} "
            f"{'+' if c.kind == 'adder' else '×'} {c.in2}): {target} = {args[0]} {_SYMBOL[op]} {args[1]} = "
            f"{_number(x)} {_SYMBOL[op]} {_number(y)} = {_number(value)}"
        )
        return sentence, f"{name} gives {target} = {_number(value)}"

    def show(port: str) -> None:
        if port in shown:
            return
        shown.add(port)
        value, c, op, args = derived[port]
        if c is None:
            steps.append(Step("observed", f"{port} = {_number(value)} (observed)"))
            short.append(f"{port} = {_number(value)}")
            used[port] = value
            return
        for p in args:
            show(p)
        sentence, brief = line(c, op, args, port, value)
        steps.append(Step("values", sentence, f"{port} = {_number(value)}", ("value", theory.components[c.component])))
        short.append(brief)

    target, value, c, op, args = clash
    show(target)
    for p in args:
        show(p)
    sentence, brief = line(c, op, args, target, value)
    steps.append(
        Step(
            "values",
            sentence + f", but {target} = {_number(derived[target][0])}",
            "contradiction",
            ("value", theory.components[c.component]),
        )
    )
    short.append(brief)
    return steps, short, used


# -- the front end -----------------------------------------------------------------------


def _conclusion(conflict: Sequence[str]) -> str:
    if len(conflict) == 1:
        return f"so {conflict[0]} is faulty"
    return f"so one of {_join(conflict).replace(' and ', ' or ')} is faulty"


def explain_conflict(
    diagnoser: Diagnoser, conflict: Sequence[str], observations: Observations, model: Model | None = None
) -> ConflictExplanation:
    """Why the components of ``conflict`` cannot all work under ``observations`` (validated)."""
    theory = diagnoser.theory
    names = tuple(sorted(conflict))
    chain = _value_chain(theory, names, observations) if theory.values else None
    if chain is None:
        chain = _clause_chain(model, theory, names, observations)
    steps, short, used = chain
    summary = "; ".join([s for s in short if s] + [_conclusion(names)])
    return ConflictExplanation(names, used, tuple(steps), summary)


def explain(
    model: Model,
    observations: Mapping[str, Any],
    *,
    diagnoser: Diagnoser | None = None,
    result: DiagnosisResult | None = None,
    validated: bool = False,
    **options: Any,
) -> Explanation:
    """The diagnosis of ``observations`` with each of its conflicts explained.

    ``options`` go to :meth:`Diagnoser.diagnose` (``all_minimal``, ``max_card``,
    ``timeout``); pass ``diagnoser`` to reuse a compiled model and ``result`` to
    explain a diagnosis already made.
    """
    diagnoser = diagnoser or Diagnoser(model)
    obs: Observations = dict(observations) if validated else diagnoser.validate(observations)
    if result is None:
        result = diagnoser.diagnose(obs, validated=True, **options)
    conflicts = tuple(explain_conflict(diagnoser, c, obs, model) for c in result.conflicts)
    suspects: dict[str, tuple[int, ...]] = {}
    members = {name for group in result.groups for choice in group for name in choice}
    for name in sorted(members):
        suspects[name] = tuple(i for i, c in enumerate(conflicts) if name in c.components)
    return Explanation(result, conflicts, suspects)


def _set(names: Sequence[str]) -> str:
    return "{" + ", ".join(names) + "}"


def render_explanation(explanation: Explanation) -> list[str]:
    """The explanation as plain text lines."""
    lines: list[str] = []
    result = explanation.result
    if result.consistent:
        return ["nothing is suspected: the observations agree with the model."]
    for name, indices in explanation.suspects.items():
        which = ", ".join(f"conflict {i + 1} {_set(explanation.conflicts[i].components)}" for i in indices)
        lines.append(f"{name} is suspected: it is in {which}" if which else f"{name} is suspected")
    for number, conflict in enumerate(explanation.conflicts, 1):
        lines.append("")
        lines.append(f"conflict {number}: {_set(conflict.components)} cannot all work")
        for step in conflict.steps:
            tail = ""
            if step.concludes == "contradiction":
                tail = " - a contradiction"
            elif step.concludes and step.kind != "values":
                tail = f"; so {step.concludes}"
            lines.append(f"  - {step.text}{tail}")
        lines.append(f"  in short: {conflict.summary}")
    return lines
