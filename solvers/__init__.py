"""Solvers that plan the thrusters on ocnet's models, installed as ``ocnet.solvers``.

* :mod:`ocnet.solvers.bo` — constrained Bayesian optimisation of a case study on the full model.

The reduced-order CasADi model with IPOPT and PPO distillation come next (see the issues);
``ocnet.problems.cases`` defines what every solver solves.
"""
