"""The errors of the planning library: bad PDDL (exit 2) and no plan (exit 3)."""

from __future__ import annotations

from mbd.errors import MbdError

__all__ = ["PddlError", "NoPlanError"]


class PddlError(MbdError):
    """A PDDL domain or problem is malformed, uses what this planner does not
    support, or names a predicate, type or object that is not declared."""


class NoPlanError(MbdError):
    """The planning problem has no plan: the goal cannot be reached from the initial state."""
