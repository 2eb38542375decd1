"""A learnt feedback policy flown through the control hook, on the LQR's estimator.

The policy replaces the LQR's gains, nothing else: the same Kalman filter estimates the net's
centre of mass relative to the target (:class:`~ocnet.solvers.control.lqr.LQRGuidance`), and the same
shaping flies the nominal thrust at the estimated range plus a common correction on every MU. What the
policy sees are the filter's estimate of the deviation from the nominal path and where in the burn
the net is (:data:`FEATURES`); what it returns is the common correction, each component in [−1, 1]
of :data:`ACTION_SCALE` · F. So the expert it is distilled from, the LQR, is a function of the same
observation — ``−K(t)·deviation`` — and can label any state the student visits (DAgger), and a policy
that learnt the gains flies the LQR's mission.

Why the filter's estimate and not the raw measurements: the measurements are noisy, 0.1 s old and
refreshed at 10 Hz (SPEC §7), and the centre of mass is not measured at all; the filter solves that
estimation problem once, with a known answer, and the policy learns the control problem on top.

:class:`MLPPolicy` evaluates a Stable-Baselines3 PPO actor's mean in NumPy (no torch at flight time;
a few microseconds a call, picklable into campaign workers); :func:`load_policy` reads one from a
``PPO.save`` zip and refuses a policy of another form.

Examples
--------
>>> from ocnet.solvers.control.policy import FEATURES
>>> FEATURES
('x_dev', 'y_dev', 'vx_dev', 'vy_dev', 'vz_dev', 'burn_fraction', 'range_fraction')
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ocnet.controller import Command
from ocnet.errors import OcnetInputError
from ocnet.linalg import matvec
from ocnet.sensing import Observation
from ocnet.solvers.control.names import POLICY_PREFIX
from ocnet.solvers.control.lqr import LQRGuidance, LQROptions
from ocnet.solvers.control.nominal import DesignFlight

FEATURES = ("x_dev", "y_dev", "vx_dev", "vy_dev", "vz_dev", "burn_fraction", "range_fraction")
"""The policy's observation, in order: the estimated deviation from the nominal path — lateral
position (X, Y) over the LQR's ``position_scale_m``, lateral velocity and approach speed over its
``velocity_scale_m_s`` — then the time since ignition over the nominal burn time and the estimated
range over the nominal path's first one. Each is clipped to ±:data:`FEATURE_LIMIT`."""
FEATURE_LIMIT = 10.0
EXPERTS = ("lqr", "mpc")
"""The closed-loop controllers that can label a state (``ocnet train --feedback --expert``)."""
ACTIONS = ("fx", "fy", "fz")
"""The policy's action, in order: the common correction of every MU's thrust along X, Y, Z, each in
[−1, 1] of :data:`ACTION_SCALE` · F."""
ACTION_SCALE = 2.0
"""The correction a full action asks for, in units of F: twice F, because the nominal thrust may be
−F on an axis and the shaped command +F (so every command the MUs can fly is within reach)."""


@dataclass(frozen=True)
class MLPPolicy:
    """A feed-forward policy's deterministic action in NumPy: ``layers`` of ``(W, b)``, ``activation``
    between them (``tanh`` or ``relu``), the last layer linear, the action clipped to [−1, 1]."""

    layers: tuple[tuple[np.ndarray, np.ndarray], ...]
    activation: str = "tanh"

    def __call__(self, features: np.ndarray) -> np.ndarray:
        h = np.asarray(features, np.float64)
        act = np.tanh if self.activation == "tanh" else (lambda z: np.maximum(z, 0.0))
        for k, (W, b) in enumerate(self.layers):
            h = matvec(W, h) + b
            if k < len(self.layers) - 1:
                h = act(h)
        return np.clip(h, -1.0, 1.0)

    @property
    def shape(self) -> tuple[int, int]:
        """(observation size, action size)."""
        return self.layers[0][0].shape[1], self.layers[-1][0].shape[0]

    @classmethod
    def from_sb3(cls, model) -> "MLPPolicy":
        """The actor mean of a Stable-Baselines3 ``PPO`` ``MlpPolicy`` (its ``policy_net`` then its
        ``action_net``) with the weights as float64."""
        import torch

        policy = model.policy if hasattr(model, "policy") else model
        layers, activation = [], "tanh"
        for m in list(policy.mlp_extractor.policy_net) + [policy.action_net]:
            if isinstance(m, torch.nn.Linear):
                layers.append((m.weight.detach().double().numpy().copy(), m.bias.detach().double().numpy().copy()))
            elif isinstance(m, torch.nn.ReLU):
                activation = "relu"
            elif not isinstance(m, torch.nn.Tanh):
                raise OcnetInputError("policy", f"a layer {type(m).__name__} is not a Linear, Tanh or ReLU")
        return cls(tuple(layers), activation)


_LOADED: dict[str, MLPPolicy] = {}


def load_policy(path: str | Path) -> MLPPolicy:
    """The feedback policy saved by ``PPO.save`` at ``path`` (read once per process), refused in one
    line when the file is missing, not a policy, or a policy of another form (another observation or
    action than :data:`FEATURES` → :data:`ACTIONS`)."""
    key = str(Path(path).resolve())
    if key in _LOADED:
        return _LOADED[key]
    p = Path(path)
    flag = f"--controller {POLICY_PREFIX}{path}"
    if not p.is_file():
        raise OcnetInputError(flag, f"{path} is not a file; give a feedback policy saved by ocnet train --feedback")
    import zipfile

    if not zipfile.is_zipfile(p):
        raise OcnetInputError(flag, f"{path} is not a policy zip (Stable-Baselines3's PPO.save)")
    from stable_baselines3 import PPO

    try:
        model = PPO.load(p, device="cpu")
    except Exception as exc:  # noqa: BLE001 - any unreadable zip is the same one-line refusal
        raise OcnetInputError(flag, f"{path} cannot be read as a PPO policy ({type(exc).__name__})") from None
    obs, act = model.observation_space.shape, model.action_space.shape
    if obs != (len(FEATURES),) or act != (len(ACTIONS),):
        raise OcnetInputError(flag, f"{path} maps an observation {obs} to an action {act}; a feedback policy maps "
                                    f"({len(FEATURES)},) to ({len(ACTIONS)},) (ocnet train --feedback)")
    _LOADED[key] = MLPPolicy.from_sb3(model)
    return _LOADED[key]


class PolicyGuidance(LQRGuidance):
    """The LQR's filter and shaping with the correction from ``policy`` (module docstring).

    ``expert`` (:data:`EXPERTS`) is who labels a state: ``lqr``, the LQR's own gains, or ``mpc``, the
    MPC's QP (:class:`~ocnet.solvers.control.mpc.MPCGuidance`) solved from this guidance's filter
    state. ``policy`` ``None`` flies the expert, with the correction per axis limited to
    ±:data:`ACTION_SCALE`·F, which the MUs' limits reach first in every case but a lateral correction
    past 2F on one axis (the MPC's stays within ±F); short of that limit its mission is the LQR's (or
    the MPC's) to the bit. With ``record`` every call appends ``(features, expert action)`` to
    :attr:`samples` (emptied at each reset): the labels of DAgger.
    """

    def __init__(self, design: DesignFlight, policy=None, options: LQROptions | None = None,
                 record: bool = False, expert: str = "lqr"):
        super().__init__(design, options)
        self.policy = policy
        self.record = record
        if expert not in EXPERTS:
            raise OcnetInputError("--expert", f"{expert!r} is not a feedback expert; allowed {', '.join(EXPERTS)}")
        self.expert = expert
        self._mpc = None
        if expert == "mpc":  # the MPC on this guidance's own filter state (its own filter stays unused)
            from ocnet.solvers.control.mpc import MPCGuidance, MPCOptions

            self._mpc = MPCGuidance(design, MPCOptions(control_rate_hz=self.options.control_rate_hz))
        o = self.options
        self._scale = np.array([o.position_scale_m] * 2 + [o.velocity_scale_m_s] * 3)
        self.samples: list[tuple[np.ndarray, np.ndarray]] = []

    def reset(self, scenario, plan) -> None:
        super().reset(scenario, plan)
        if self._mpc is not None:
            self._mpc.reset(scenario, plan)
        self.samples = []
        self._dev, self._j = np.zeros(5), 0
        self._expert_u = None

    def features(self, obs: Observation) -> np.ndarray:
        """Filter ``obs`` and return what the policy sees (:data:`FEATURES`, float32)."""
        self._dev, self._j = self.estimate(obs)
        self._expert_u = None  # the expert's correction at this estimate, solved once when asked
        path = self.path
        f = np.concatenate([self._dev / self._scale,
                            [obs.time_s / path.burn_time_s, self._range / float(path.range_m[0])]])
        return np.clip(f, -FEATURE_LIMIT, FEATURE_LIMIT).astype(np.float32)

    def expert_correction(self) -> np.ndarray:
        """The expert's correction at the last estimate, N: the LQR's gains on the deviation, or the
        MPC's QP from the filter's state (the LQR's where the QP fails)."""
        if self._expert_u is None:
            u = None if self._mpc is None else self._mpc.correction_at(self.filter.x, self._range)
            self._expert_u = -matvec(self.gains[self._j], self._dev) if u is None else u
        return self._expert_u

    def expert_action(self) -> np.ndarray:
        """The expert's correction at the last estimate, in the policy's action units."""
        return np.clip(self.expert_correction() / (ACTION_SCALE * self.thrust_n), -1.0, 1.0)

    def act(self, action) -> Command:
        """The command of ``action`` (:data:`ACTIONS`) at the last estimate; a non-finite action or one of
        another shape is refused."""
        a = np.asarray(action, np.float64).reshape(-1)
        if a.shape != (len(ACTIONS),) or not np.all(np.isfinite(a)):
            raise OcnetInputError("action", f"needs {len(ACTIONS)} finite values in [-1, 1], got {action!r}")
        return self.apply(np.clip(a, -1.0, 1.0) * (ACTION_SCALE * self.thrust_n), self._j)

    def __call__(self, obs: Observation) -> Command:
        f = self.features(obs)
        if self.record:
            self.samples.append((f, self.expert_action()))
        if self.policy is None:  # the expert's own arithmetic, so it flies the LQR's (or MPC's) mission to the bit
            limit = ACTION_SCALE * self.thrust_n
            return self.apply(np.clip(self.expert_correction(), -limit, limit), self._j)
        return self.act(self.policy(f))

    def learnt_gains(self, times_s: np.ndarray | None = None, step: float = 1e-3) -> np.ndarray:
        """The policy's gains in the LQR's units — ``−∂correction/∂deviation`` (N per m or m/s; rows
        :data:`~ocnet.solvers.control.lqr.INPUTS`, columns :data:`~ocnet.solvers.control.lqr.GAIN_STATES`)
        on the nominal path (zero deviation) at ``times_s`` (default the LQR's ``schedule_s``), by central
        differences of ``step`` in the features: what the policy learnt, beside :attr:`gains`."""
        if self.policy is None:
            raise OcnetInputError("policy", "the expert has the LQR's gains; learnt gains need a policy")
        path = self.path
        times = self.schedule_s if times_s is None else np.asarray(times_s, float)
        scale = ACTION_SCALE * self.plan.thrust_n
        out = []
        for t in times:
            k = int(np.clip(np.searchsorted(path.time_s, t), 0, len(path.time_s) - 1))
            base = np.concatenate([np.zeros(5), [t / path.burn_time_s, path.range_m[k] / float(path.range_m[0])]])
            J = np.empty((len(ACTIONS), 5))
            for i in range(5):
                e = np.zeros(len(FEATURES))
                e[i] = step
                J[:, i] = (self.policy(base + e) - self.policy(base - e)) / (2 * step)
            out.append(-scale * J / self._scale[None, :])
        return np.array(out)
