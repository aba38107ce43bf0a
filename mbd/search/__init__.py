"""Diagnosis search: the engines that find the minimal and minimum-cardinality diagnoses.

:mod:`~mbd.search.diagnose` is the front-end (:class:`~mbd.search.diagnose.Diagnoser`,
engine chosen per theory); :mod:`~mbd.search.hs_dag` is Reiter's hitting-set DAG
(Reiter 1987, with Greiner, Smith and Wilkerson's 1989 correction) over a prover;
:mod:`~mbd.search.maxsat` the MaxSAT engine for large circuits;
:mod:`~mbd.search.engine` the interface they share.
"""
