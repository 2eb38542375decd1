"""Solvers that plan the thrusters on top of ocnet's models, installed as ``ocnet.solvers``.

Bayesian optimisation on the full model, the reduced-order CasADi model with IPOPT, and PPO
distillation arrive here with the case studies (see the issues); ``ocnet.problems`` defines what
they solve.
"""
