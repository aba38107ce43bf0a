"""Consistency checks: is a set of components assumed normal consistent with the observations?

:mod:`~mbd.provers.ltur` is the incremental linear-time Horn prover (Minoux 1988),
:mod:`~mbd.provers.sat` the SAT prover (python-sat) for theories that are not Horn,
:mod:`~mbd.provers.values` value propagation for arithmetic components;
:mod:`~mbd.provers.select` chooses among them, :mod:`~mbd.provers.prover` is
their interface and the conflict minimisation they share.
"""
