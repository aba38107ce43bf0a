"""Ambiguity: ranked diagnoses, the observation worth taking next, and diagnosability.

- :mod:`~mbd.ranking.priors`: each component's prior fault probability (model
  attribute, type, kind);
- :mod:`~mbd.ranking.consistency`: Definition 8 checks with extra assumed
  observations, and what a diagnosis predicts for an atom;
- :mod:`~mbd.ranking.posterior`: the posterior of each diagnosis by Bayes' rule as in
  GDE (de Kleer and Williams 1987) and the probability mass the reported set covers;
- :mod:`~mbd.ranking.entropy`: the next measurement by minimum expected entropy (GDE);
- :mod:`~mbd.ranking.observable`: the atoms a model's observers yield;
- :mod:`~mbd.ranking.diagnosability`: detectability and indistinguishability of
  faults under the declared observers, and observers that would split them.

The assumptions are documented in docs/ambiguity.md.
"""
