"""Learning a colony's rule from what it did: a mechanism's parameters and feedback fitted to records (docs/fit.md).

- :mod:`~colony_abm.fit.observations`: a run folder or a CSV table as decisions (who could start, seeing what);
- :mod:`~colony_abm.fit.likelihood`: the exact log-likelihood of the decisions under each mechanism;
- :mod:`~colony_abm.fit.estimate`: maximum-likelihood estimates and profile-likelihood intervals;
- :mod:`~colony_abm.fit.compare`: every mechanism on one record, AIC/BIC, Vuong's test of the feedback;
- :mod:`~colony_abm.fit.figure`: the fitted p(theta, n) against the record's draft frequencies.
"""
