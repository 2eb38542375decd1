"""Solvers that plan the thrusters on ocnet's models, installed as ``ocnet.solvers``.

* :mod:`ocnet.solvers.reduced` — the reduced-order CasADi model of the approach (coarse net + MUs).
* :mod:`ocnet.solvers.ipopt` — the case studies posed on it and solved by IPOPT.
* :mod:`ocnet.solvers.bo` — constrained Bayesian optimisation of a case study on the full model.
* :mod:`ocnet.solvers.pipeline` — IPOPT → warm-started BO → verification (``ocnet solve``'s default).
* :mod:`ocnet.solvers.rl` — the Gymnasium environment, the IPOPT expert and PPO distillation.

``ocnet.problems.cases`` defines what every solver solves.
"""
