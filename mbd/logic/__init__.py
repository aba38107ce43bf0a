"""Propositional logic: formulas, the rule language of model files, and compiled theories.

:mod:`~mbd.logic.formula` holds formulas and their conversion to clauses,
:mod:`~mbd.logic.rules` parses the rule language (docs/contracts.md section 1),
:mod:`~mbd.logic.theory` is the clause set over interned atoms with one AB atom
per component that the provers and engines work on.
"""
