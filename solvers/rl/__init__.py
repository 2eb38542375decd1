"""Learning the thrust plan: the paper's one-step MDP as a Gymnasium environment, the IPOPT expert,
PPO distillation and the robustness evaluation (model §4), installed as ``ocnet.solvers.rl``.

* :mod:`~ocnet.solvers.rl.env` — :class:`TetherNetEnv`, registered as ``ocnet/TetherNetCapture-v0``.
* :mod:`~ocnet.solvers.rl.expert` — the reduced-order IPOPT answer per scenario, flown on the full model.
* :mod:`~ocnet.solvers.rl.distil` — behaviour cloning of PPO's actor and critic, then PPO fine-tuning.
* :mod:`~ocnet.solvers.rl.evaluate` — policy vs fixed optimum vs expert on held-out scenarios.
"""

ENV_ID = "ocnet/TetherNetCapture-v0"
"""The environment's Gymnasium id (registered when this package is imported)."""


def register() -> None:
    """Register :data:`ENV_ID` with Gymnasium (idempotent)."""
    import gymnasium as gym

    if ENV_ID not in gym.registry:
        gym.register(id=ENV_ID, entry_point="ocnet.solvers.rl.env:TetherNetEnv")


register()  # importing ocnet.solvers.rl makes gymnasium.make(ENV_ID) work
