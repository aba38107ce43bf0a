"""PDDL in: a domain and a problem read with the ``pddl`` package, checked and grounded.

The parser is the maintained ``pddl`` package (lark grammar, PDDL 3.1), pinned in
pyproject.toml; this module adds what a planner needs on top: the fragment of
the seed's Section 4.2 (STRIPS with typed objects, negative preconditions and
universally quantified preconditions over finite types), checks that every
predicate, type and object is declared with the right arity and types, and
grounding to :class:`~mbd.robot.planning.strips.Task`.

Every error is a :class:`~mbd.robot.planning.errors.PddlError` that names the file and
the line.  The parser reports lines of syntax errors itself; its objects carry
no positions, so a semantic error is located at the first line of the file's
section (``:init``, ``:goal``, the action) that holds the offending name.

Grounding expands each action schema over the objects of its parameters'
types and drops the ground actions that can never apply (a precondition holding
a literal and its negation).  Actions whose precondition needs a fact that no
effect makes true are kept: a plan executor replans from observed states, in
which such "static" facts do change (a door closes).
"""

from __future__ import annotations

import functools
import itertools
import os
import re
from dataclasses import dataclass
from typing import Any, Iterable, Iterator, Mapping

import lark
from pddl.core import Domain, Problem
from pddl.exceptions import PDDLError
from pddl.logic.base import And, ForallCondition, Not
from pddl.logic.predicates import Predicate
from pddl.logic.terms import Variable
from pddl.parser.domain import DomainParser
from pddl.parser.problem import ProblemParser
from pddl.requirements import Requirements

from mbd.robot.planning.errors import PddlError
from mbd.robot.planning.strips import GroundAction, Literal, Task, atom_name

__all__ = ["read_domain", "read_problem", "load_task", "ground", "DomainFile", "ProblemFile", "SUPPORTED_REQUIREMENTS"]

SUPPORTED_REQUIREMENTS = frozenset(
    {
        Requirements.STRIPS,
        Requirements.TYPING,
        Requirements.NEG_PRECONDITION,
        Requirements.UNIVERSAL_PRECONDITION,
    }
)


@dataclass(frozen=True)
class DomainFile:
    """A parsed domain with its file name and text (for error lines)."""

    domain: Domain
    source: str
    text: str


@dataclass(frozen=True)
class ProblemFile:
    problem: Problem
    source: str
    text: str


def _read(path: str | os.PathLike[str]) -> tuple[str, str]:
    name = os.fspath(path)
    try:
        with open(name, encoding="utf-8") as handle:
            return name, handle.read()
    except OSError as exc:
        raise PddlError(f"cannot read PDDL: {exc.strerror or exc}", name) from None
    except UnicodeDecodeError:
        raise PddlError("the PDDL file is not UTF-8", name) from None


def _parse(parser: Any, text: str, source: str, what: str) -> Any:
    try:
        return parser(text)
    except lark.exceptions.UnexpectedInput as exc:
        token = getattr(exc, "token", None)
        found = f" at {str(token)!r}" if token is not None and str(token) else ""
        raise PddlError(
            f"{what} does not parse{found}", source, getattr(exc, "line", None), getattr(exc, "column", None)
        ) from None
    except lark.exceptions.VisitError as exc:
        original = exc.orig_exc
        meta = getattr(exc.obj, "meta", None)
        line = getattr(meta, "line", None) if meta is not None and not getattr(meta, "empty", True) else None
        raise PddlError(f"bad {what}: {original}", source, line or _guess_line(text, str(original))) from None
    except (PDDLError, ValueError, TypeError, KeyError, AssertionError) as exc:
        raise PddlError(f"bad {what}: {exc}", source, _guess_line(text, str(exc))) from None
    except RecursionError:
        raise PddlError(f"{what} is nested too deeply", source) from None


#: The construct a missing requirement is about: the parser names the requirement only.
_REQUIREMENT_CONSTRUCTS = {
    ":disjunctive-preconditions": "or",
    ":existential-preconditions": "exists",
    ":universal-preconditions": "forall",
    ":negative-preconditions": "not",
    ":conditional-effects": "when",
    ":equality": "=",
}


def _guess_line(text: str, message: str) -> int | None:
    """The line a parser message without a position is about."""
    for requirement, construct in _REQUIREMENT_CONSTRUCTS.items():
        if requirement in message:
            return _line_of(text, construct, call=True)
    return _line_of(text, _first_name(message))


def _first_name(message: str) -> str | None:
    match = re.search(r"'([A-Za-z][A-Za-z0-9_\-]*)'", message)
    return match.group(1) if match else None


def _line_of(text: str, name: str | None, section: str | None = None, call: bool = False) -> int | None:
    """The first line at or after ``section`` where ``name`` occurs as a word (``(name`` if ``call``)."""
    if name is None:
        return None
    start = 0
    if section is not None:
        found = re.search(re.escape(section) + r"(?![A-Za-z0-9_\-])", text, re.IGNORECASE)
        if found is not None:
            start = found.start()
    word = (
        rf"\(\s*{re.escape(name)}(?![A-Za-z0-9_\-])"
        if call
        else rf"(?<![A-Za-z0-9_\-?]){re.escape(name)}(?![A-Za-z0-9_\-])"
    )
    match = re.compile(word, re.IGNORECASE).search(text, start)
    if match is None and start:
        match = re.compile(word, re.IGNORECASE).search(text)
    return text.count("\n", 0, match.start()) + 1 if match is not None else None


@functools.cache
def _domain_parser() -> DomainParser:
    return DomainParser()  # builds the lark grammar: once per process


@functools.cache
def _problem_parser() -> ProblemParser:
    return ProblemParser()


def read_domain(path: str | os.PathLike[str]) -> DomainFile:
    """Parse a PDDL domain file and check it."""
    source, text = _read(path)
    try:
        domain = _parse(_domain_parser(), text, source, "PDDL domain")
    except PddlError:
        _domain_parser.cache_clear()  # a parser that failed is left in a broken state
        raise
    if not isinstance(domain, Domain):
        raise PddlError("not a PDDL domain (a problem?)", source, 1)
    result = DomainFile(domain, source, text)
    _check_domain(result)
    return result


def read_problem(path: str | os.PathLike[str]) -> ProblemFile:
    """Parse a PDDL problem file (checked against its domain by :func:`ground`)."""
    source, text = _read(path)
    try:
        problem = _parse(_problem_parser(), text, source, "PDDL problem")
    except PddlError:
        _problem_parser.cache_clear()
        raise
    if not isinstance(problem, Problem):
        raise PddlError("not a PDDL problem (a domain?)", source, 1)
    return ProblemFile(problem, source, text)


def load_task(domain_path: str | os.PathLike[str], problem_path: str | os.PathLike[str]) -> Task:
    """Read, check and ground a domain and a problem."""
    return ground(read_domain(domain_path), read_problem(problem_path))


# -- checks --------------------------------------------------------------------------


class _Types:
    """The type hierarchy: every type's ancestors, ``object`` at the root."""

    def __init__(self, raw: Mapping[Any, Any]) -> None:
        self.parent: dict[str, str | None] = {"object": None}
        for name, parent in raw.items():
            self.parent[str(name)] = (
                str(parent) if parent is not None else ("object" if str(name) != "object" else None)
            )

    def known(self, name: str) -> bool:
        return name in self.parent

    def is_a(self, sub: str, sup: str) -> bool:
        seen: set[str] = set()
        current: str | None = sub
        while current is not None and current not in seen:
            if current == sup:
                return True
            seen.add(current)
            current = self.parent.get(current)
        return False


def _tags(term: Any) -> tuple[str, ...]:
    tags = tuple(sorted(str(t) for t in term.type_tags))
    return tags or ("object",)


def _check_domain(df: DomainFile) -> None:
    domain, source, text = df.domain, df.source, df.text
    unsupported = set(domain.requirements) - SUPPORTED_REQUIREMENTS
    if unsupported:
        names = ", ".join(sorted(str(r) for r in unsupported))
        raise PddlError(
            f"requirement {names} is not supported (STRIPS with typing, negative and universal preconditions)",
            source,
            _line_of(text, ":requirements"),
        )
    types = _Types(domain.types)
    for _name, parent in domain.types.items():
        if parent is not None and not types.known(str(parent)):
            raise PddlError(f"type {str(parent)!r} is not declared", source, _line_of(text, str(parent), ":types"))
    predicates = {str(p.name): p for p in domain.predicates}
    for p in domain.predicates:
        for term in p.terms:
            for tag in _tags(term):
                if not types.known(tag):
                    raise PddlError(
                        f"type {tag!r} of predicate {p.name} is not declared",
                        source,
                        _line_of(text, tag, ":predicates"),
                    )
    constants = {str(c.name): c for c in domain.constants}
    for action in domain.actions:
        section = f"(:action {action.name}"
        variables: dict[str, tuple[str, ...]] = {}
        for parameter in action.parameters:
            for tag in _tags(parameter):
                if not types.known(tag):
                    raise PddlError(
                        f"type {tag!r} of action {action.name} is not declared", source, _line_of(text, tag, section)
                    )
            variables[str(parameter.name)] = _tags(parameter)
        if action.precondition is not None:
            _check_formula(action.precondition, variables, predicates, constants, types, df, section, effect=False)
        if action.effect is not None:
            _check_formula(action.effect, variables, predicates, constants, types, df, section, effect=True)


def _check_formula(
    formula: Any,
    variables: Mapping[str, tuple[str, ...]],
    predicates: Mapping[str, Predicate],
    objects: Mapping[str, Any],
    types: _Types,
    where: DomainFile | ProblemFile,
    section: str,
    effect: bool,
) -> None:
    source, text = where.source, where.text
    what = "effect" if effect else "condition"
    if isinstance(formula, And):
        for operand in formula.operands:
            _check_formula(operand, variables, predicates, objects, types, where, section, effect)
        return
    if isinstance(formula, Not):
        if not isinstance(formula.argument, Predicate):
            raise PddlError(
                f"only a predicate may be negated in a {what}, not {formula.argument}",
                source,
                _line_of(text, "not", section, call=True),
            )
        _check_formula(formula.argument, variables, predicates, objects, types, where, section, effect)
        return
    if isinstance(formula, ForallCondition) and not effect:
        inner = dict(variables)
        for variable in formula.variables:
            for tag in _tags(variable):
                if not types.known(tag):
                    raise PddlError(f"type {tag!r} is not declared", source, _line_of(text, tag, section))
            inner[str(variable.name)] = _tags(variable)
        _check_formula(formula.condition, inner, predicates, objects, types, where, section, effect)
        return
    if isinstance(formula, Predicate):
        name = str(formula.name)
        declared = predicates.get(name)
        if declared is None:
            raise PddlError(
                f"predicate {name!r} is not declared in the domain", source, _line_of(text, name, section, call=True)
            )
        if len(formula.terms) != len(declared.terms):
            raise PddlError(
                f"predicate {name!r} takes {len(declared.terms)} arguments, not {len(formula.terms)}",
                source,
                _line_of(text, name, section, call=True),
            )
        for term, parameter in zip(formula.terms, declared.terms):
            if isinstance(term, Variable):
                if str(term.name) not in variables:
                    raise PddlError(
                        f"variable ?{term.name} is not a parameter", source, _line_of(text, f"?{term.name}", section)
                    )
                term_types = variables[str(term.name)]
            else:
                obj = objects.get(str(term.name))
                if obj is None:
                    raise PddlError(
                        f"object {str(term.name)!r} is not declared", source, _line_of(text, str(term.name), section)
                    )
                term_types = _tags(obj)
            wanted = _tags(parameter)
            if not all(any(types.is_a(t, w) for w in wanted) for t in term_types):
                raise PddlError(
                    f"argument {term.name} of {name} is of type {'/'.join(term_types)}, not {'/'.join(wanted)}",
                    source,
                    _line_of(text, name, section, call=True),
                )
        return
    kind = type(formula).__name__
    raise PddlError(
        f"{kind} in a {what} is not supported (STRIPS with negative and universal preconditions)",
        source,
        _line_of(text, section.split()[-1], section) if section.startswith("(:action") else _line_of(text, section),
    )


# -- grounding -------------------------------------------------------------------------


def _objects_by_type(types: _Types, objects: Iterable[Any]) -> dict[str, tuple[str, ...]]:
    out: dict[str, list[str]] = {t: [] for t in types.parent}
    for obj in sorted(objects, key=lambda o: str(o.name)):
        for tag in _tags(obj):
            for t in types.parent:
                if types.is_a(tag, t) and str(obj.name) not in out[t]:
                    out[t].append(str(obj.name))
    return {t: tuple(names) for t, names in out.items()}


def _candidates(tags: tuple[str, ...], by_type: Mapping[str, tuple[str, ...]]) -> list[str]:
    seen: dict[str, None] = {}
    for tag in tags:
        for name in by_type.get(tag, ()):
            seen[name] = None
    return list(seen)


def _literals(
    formula: Any, binding: Mapping[str, str], by_type: Mapping[str, tuple[str, ...]], positive: bool = True
) -> Iterator[Literal]:
    if isinstance(formula, And):
        for operand in formula.operands:
            yield from _literals(operand, binding, by_type, positive)
    elif isinstance(formula, Not):
        yield from _literals(formula.argument, binding, by_type, not positive)
    elif isinstance(formula, ForallCondition):
        variables = sorted(formula.variables, key=lambda v: str(v.name))
        pools = [_candidates(_tags(v), by_type) for v in variables]
        for values in itertools.product(*pools):
            inner = dict(binding)
            inner.update({str(v.name): value for v, value in zip(variables, values)})
            yield from _literals(formula.condition, inner, by_type, positive)
    elif isinstance(formula, Predicate):
        args = [binding[str(t.name)] if isinstance(t, Variable) else str(t.name) for t in formula.terms]
        yield Literal(atom_name(str(formula.name), args), positive)
    else:  # pragma: no cover - rejected by the checks
        raise PddlError(f"unsupported formula {formula}")


def _unique(literals: Iterable[Literal]) -> tuple[Literal, ...]:
    return tuple(dict.fromkeys(literals))


def ground(df: DomainFile, pf: ProblemFile) -> Task:
    """The ground task (I, G, A) of a checked domain and a problem of it."""
    domain, problem = df.domain, pf.problem
    source, text = pf.source, pf.text
    if problem.domain_name is not None and str(problem.domain_name) != str(domain.name):
        raise PddlError(
            f"the problem is for domain {str(problem.domain_name)!r}, not {str(domain.name)!r}",
            source,
            _line_of(text, ":domain"),
        )
    unsupported = set(problem.requirements) - SUPPORTED_REQUIREMENTS
    if unsupported:
        names = ", ".join(sorted(str(r) for r in unsupported))
        raise PddlError(f"requirement {names} is not supported", source, _line_of(text, ":requirements"))
    types = _Types(domain.types)
    objects: dict[str, Any] = {str(c.name): c for c in domain.constants}
    for obj in problem.objects:
        for tag in _tags(obj):
            if not types.known(tag):
                raise PddlError(
                    f"type {tag!r} of object {obj.name} is not declared in the domain",
                    source,
                    _line_of(text, tag, ":objects"),
                )
        objects[str(obj.name)] = obj
    predicates = {str(p.name): p for p in domain.predicates}
    init: set[str] = set()
    for fact in problem.init:
        if not isinstance(fact, Predicate):
            raise PddlError(f"initial fact {fact} is not a ground atom (STRIPS)", source, _line_of(text, ":init"))
        _check_formula(fact, {}, predicates, objects, types, pf, "(:init", effect=True)
        init.add(atom_name(str(fact.name), [str(t.name) for t in fact.terms]))
    if problem.goal is None:
        raise PddlError("the problem has no goal", source, _line_of(text, "(:problem") or 1)
    _check_formula(problem.goal, {}, predicates, objects, types, pf, "(:goal", effect=False)
    by_type = _objects_by_type(types, objects.values())
    goal = _unique(_literals(problem.goal, {}, by_type))
    actions: list[GroundAction] = []
    for schema in sorted(domain.actions, key=lambda a: str(a.name)):
        parameters = [str(p.name) for p in schema.parameters]
        pools = [_candidates(_tags(p), by_type) for p in schema.parameters]
        for values in itertools.product(*pools):
            binding = dict(zip(parameters, values))
            pre = _unique(_literals(schema.precondition, binding, by_type)) if schema.precondition is not None else ()
            eff = _unique(_literals(schema.effect, binding, by_type)) if schema.effect is not None else ()
            atoms = {lit.atom: lit.positive for lit in pre}
            if any(atoms.get(lit.atom) is (not lit.positive) for lit in pre):
                continue  # p and not p: never applicable
            actions.append(GroundAction(str(schema.name), tuple(values), pre, eff))
    index = {"".join(a.name.split()): a for a in actions}
    return Task(
        name=str(problem.name),
        domain=str(domain.name),
        objects=by_type,
        predicates={name: len(p.terms) for name, p in predicates.items()},
        init=frozenset(init),
        goal=goal,
        actions=tuple(actions),
        source=source,
        action_index=index,
    )
