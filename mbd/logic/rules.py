"""The rule language of model files (docs/contracts.md section 1).

Atoms are ``name`` or ``name(arg, ...)``; ``true`` and ``false``; operators from
tightest to loosest ``not``, ``and``, ``or``, ``implies``, ``iff``; parentheses.
``implies`` groups to the right (``a implies b implies c`` is
``a implies (b implies c)``); ``and``, ``or`` and ``iff`` to the left.  Words,
not symbols, because ``<`` must be escaped in XML.

Atom names are canonical: ``f(a,b)`` whatever the spacing, so that an
observation file may write ``correct( e )`` or ``correct(e)``.

The parser recurses only into parentheses, at most :data:`MAX_PARENTHESES` deep;
chains of ``not`` and of binary operators are read in loops (a run of ``not`` is
folded by parity), and a formula nested deeper than :data:`MAX_FORMULA_DEPTH`
operators is refused, so that no rule, however written, exhausts the stack of
the parser or of the clause conversion.  Rules are at most :data:`MAX_RULE_CHARS`
characters long.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from mbd.errors import RuleSyntaxError, quoted
from mbd.logic.formula import And, Atom, Const, Formula, Iff, Implies, Not, Or, depth_of

__all__ = [
    "parse_rule",
    "parse_atom",
    "canonical_atom",
    "NAME_PATTERN",
    "KEYWORDS",
    "MAX_PARENTHESES",
    "MAX_FORMULA_DEPTH",
    "MAX_RULE_CHARS",
]

#: Deepest nesting of parentheses in a rule.
MAX_PARENTHESES = 64
#: Deepest nesting of operators in a parsed rule.
MAX_FORMULA_DEPTH = 256
#: Longest rule text (characters).
MAX_RULE_CHARS = 100_000

NAME_PATTERN = r"[A-Za-z_][A-Za-z0-9_.\-]*|[0-9]+"
_NAME = re.compile(NAME_PATTERN)
KEYWORDS = frozenset({"not", "and", "or", "implies", "iff", "true", "false"})
_TOKEN = re.compile(rf"\s*(?:(?P<name>{NAME_PATTERN})|(?P<punct>[(),]))")


@dataclass(frozen=True)
class _Token:
    kind: str  # "name", "punct", "end"
    text: str
    offset: int


def _position(text: str, offset: int, line: int | None) -> tuple[int | None, int]:
    """File line and 1-based column of ``offset`` in rule ``text`` starting at ``line``."""
    before = text[:offset]
    newlines = before.count("\n")
    column = offset - (before.rfind("\n") + 1) + 1
    return (None if line is None else line + newlines), column


def _tokenize(text: str, source: str | None, line: int | None) -> list[_Token]:
    tokens: list[_Token] = []
    pos = 0
    while True:
        while pos < len(text) and text[pos].isspace():
            pos += 1
        if pos >= len(text):
            tokens.append(_Token("end", "", pos))
            return tokens
        match = _TOKEN.match(text, pos)
        if match is None or match.end() == pos:
            ln, col = _position(text, pos, line)
            raise RuleSyntaxError(f"unexpected character {text[pos]!r} in rule {quoted(text)}", source, ln, col)
        kind = "name" if match.group("name") else "punct"
        start = match.start(kind)
        tokens.append(_Token(kind, match.group(kind), start))
        pos = match.end()


class _Parser:
    def __init__(self, text: str, source: str | None, line: int | None) -> None:
        self.text = text
        self.source = source
        self.line = line
        if len(text) > MAX_RULE_CHARS:
            raise RuleSyntaxError(
                f"a rule of {len(text)} characters is over the limit of {MAX_RULE_CHARS}", source, line
            )
        self.tokens = _tokenize(text, source, line)
        self.pos = 0
        self.parentheses = 0

    def error(self, message: str, token: _Token) -> RuleSyntaxError:
        ln, col = _position(self.text, token.offset, self.line)
        return RuleSyntaxError(f"{message} in rule {quoted(self.text)}", self.source, ln, col)

    def peek(self) -> _Token:
        return self.tokens[self.pos]

    def take(self) -> _Token:
        token = self.tokens[self.pos]
        self.pos += 1
        return token

    def accept_word(self, word: str) -> bool:
        token = self.peek()
        if token.kind == "name" and token.text == word:
            self.pos += 1
            return True
        return False

    def expect_punct(self, punct: str) -> None:
        token = self.take()
        if token.kind != "punct" or token.text != punct:
            found = "end of rule" if token.kind == "end" else quoted(token.text)
            raise self.error(f"expected {punct!r}, found {found}", token)

    def parse(self) -> Formula:
        formula = self.iff()
        token = self.peek()
        if token.kind != "end":
            raise self.error(f"unexpected {quoted(token.text)}", token)
        depth = depth_of(formula)
        if depth > MAX_FORMULA_DEPTH:
            raise self.error(
                f"the rule nests {depth} operators deep, over the limit of {MAX_FORMULA_DEPTH}", self.tokens[0]
            )
        return formula

    def iff(self) -> Formula:
        left = self.implies()
        while self.accept_word("iff"):
            left = Iff(left, self.implies())
        return left

    def implies(self) -> Formula:
        operands = [self.disjunction()]
        while self.accept_word("implies"):
            operands.append(self.disjunction())
        formula = operands.pop()
        while operands:  # right-associative
            formula = Implies(operands.pop(), formula)
        return formula

    def disjunction(self) -> Formula:
        args = [self.conjunction()]
        while self.accept_word("or"):
            args.append(self.conjunction())
        return args[0] if len(args) == 1 else Or(tuple(args))

    def conjunction(self) -> Formula:
        args = [self.negation()]
        while self.accept_word("and"):
            args.append(self.negation())
        return args[0] if len(args) == 1 else And(tuple(args))

    def negation(self) -> Formula:
        count = 0
        while self.accept_word("not"):
            count += 1
        inner = self.primary()
        return Not(inner) if count % 2 else inner

    def primary(self) -> Formula:
        token = self.take()
        if token.kind == "punct" and token.text == "(":
            self.parentheses += 1
            if self.parentheses > MAX_PARENTHESES:
                raise self.error(f"parentheses nested over {MAX_PARENTHESES} deep", token)
            inner = self.iff()
            self.expect_punct(")")
            self.parentheses -= 1
            return inner
        if token.kind == "end":
            raise self.error("unexpected end of rule", token)
        if token.kind != "name":
            raise self.error(f"unexpected {quoted(token.text)}", token)
        if token.text == "true":
            return Const(True)
        if token.text == "false":
            return Const(False)
        if token.text in KEYWORDS:
            raise self.error(f"unexpected {quoted(token.text)}", token)
        name = token.text
        nxt = self.peek()
        if nxt.kind == "punct" and nxt.text == "(":
            self.take()
            args: list[str] = []
            while True:
                arg = self.take()
                if arg.kind != "name" or arg.text in KEYWORDS:
                    found = "end of rule" if arg.kind == "end" else quoted(arg.text)
                    raise self.error(f"expected an argument name, found {found}", arg)
                args.append(arg.text)
                sep = self.take()
                if sep.kind == "punct" and sep.text == ")":
                    break
                if not (sep.kind == "punct" and sep.text == ","):
                    found = "end of rule" if sep.kind == "end" else quoted(sep.text)
                    raise self.error(f"expected ',' or ')', found {found}", sep)
            name = f"{name}({','.join(args)})"
        return Atom(name)


def parse_rule(text: str, source: str | None = None, line: int | None = None) -> Formula:
    """Parse a rule; errors are :class:`RuleSyntaxError` with file, line and column."""
    return _Parser(text, source, line).parse()


def parse_atom(text: str, source: str | None = None, line: int | None = None) -> str:
    """The canonical name of a single atom such as ``correct( MotionDelta )``."""
    formula = _Parser(text, source, line).parse()
    if not isinstance(formula, Atom):
        raise RuleSyntaxError(f"{quoted(text)} is not a single atom", source, line)
    return formula.name


_SIMPLE_ATOM = re.compile(rf"^(?:{NAME_PATTERN})(?:\((?:{NAME_PATTERN})(?:,(?:{NAME_PATTERN}))*\))?$")


def canonical_atom(text: str) -> str:
    """Canonical spelling of an atom name; the text itself when it does not parse."""
    if _SIMPLE_ATOM.match(text) and text.split("(", 1)[0] not in KEYWORDS:
        return text  # already canonical: no spaces, well formed
    try:
        return parse_atom(text)
    except RuleSyntaxError:
        return text
