"""Learned capture constraints: what the full model's capture phase does, as smooth functions of the
state the reduced-order model predicts at the closing instant, written as CasADi expressions so that
IPOPT differentiates them.

The reduced model has no contact and no closing (model §5): it cannot compute the settled CQI or N_L.
It does predict the state at the closing instant — where the net's centre of mass is, how fast it
moves, where the four MUs (the mouth) are — and after that instant the full model's capture phase is
fixed (the thrusters are off, the winch and the drawstring do the rest). So the capture constraints
become regressions of the full model's outcome on **closing features** (:data:`FEATURES`): the whole
reduced state at the closing instant, relative —

* the net's centre-of-mass offset from the target's centre and its velocity (6),
* every coarse node and every MU relative to the centre of mass, position and velocity (2 × 13 × 3).

(Summaries of the mouth — the MUs' centroid and spread — scored as well on random decisions but
hardly better than the base rate where IPOPT takes them, AUC 0.65 against 0.80 for the whole state:
an asymmetric, skewed mouth has the spread of a good one.)

The features are computed from the **reduced model's own flight** of each decision (not the full
model's): the constraint then learns what the full model does given what the NLP sees, the reduced
model's bias included. Three heads, each a one-hidden-layer tanh network (:class:`MLP`) fitted by
L-BFGS with an L2 penalty chosen on a validation split:

* ``log_cqi`` — the settled CQI's log (clipped to [log 0.05, log 50]), a regression;
* ``locks_ok`` — P(N_L ≥ 8), a logistic classifier;
* ``capture`` — P(CQI and N_L met), a logistic classifier (for chance constraints).

:func:`ocnet.solvers.capture_fit.fit_capture_model` fits them on a dataset
(:mod:`ocnet.solvers.capture_data`) with a held-out fifth (every fifth record) and reports the calibration there: accuracy, Brier score against the
base rate's, AUC, a reliability table (and figure), the regression's RMSE and R², and the precision of
the NLP's rule (what fraction of held-out flights the learned constraints call feasible actually
capture). The shipped models live in ``problems/models/capture_model.json`` with the command that made
them (``python benchmarks/ship_capture_model.py``, which also draws the reliability figure).

Examples
--------
>>> from ocnet.solvers.capture_model import shipped_capture_model
>>> model = shipped_capture_model()  # doctest: +SKIP
>>> sorted(model.heads)  # doctest: +SKIP
['capture', 'locks_ok', 'log_cqi']
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ocnet.errors import OcnetInputError

COARSE_NODES_PER_SIDE = 3
"""The reduced model's coarse-net size the features are laid out for (its default)."""


def feature_names(M: int = COARSE_NODES_PER_SIDE) -> tuple[str, ...]:
    """The closing features of a reduced model with an ``M × M`` coarse net, in order."""
    bodies = [f"node{r}{c}" for r in range(M) for c in range(M)] + [f"mu{q + 1}" for q in range(4)]
    out = [f"com_d{a}_m" for a in "xyz"] + [f"com_v{a}_m_s" for a in "xyz"]
    out += [f"{b}_d{a}_m" for b in bodies for a in "xyz"] + [f"{b}_v{a}_m_s" for b in bodies for a in "xyz"]
    return tuple(out)


FEATURES = feature_names()
"""The closing features, in order (see the module docstring)."""
LOG_CQI_RANGE = (math.log(0.05), math.log(50.0))
HEADS = {"log_cqi": "regression", "locks_ok": "logistic", "capture": "logistic"}


def _shipped_path() -> Path:
    from ocnet.problems import CAPTURE_MODEL_PATH

    return CAPTURE_MODEL_PATH


# ---------------------------------------------------------------- features
def closing_features(rm):
    """CasADi function ``phi(x, target, m_mu) -> features`` of a reduced state ``x`` (the reduced model
    ``rm``'s layout), the target's centre and the four MUs' masses; built once per model."""
    if getattr(rm, "_closing_features", None) is not None:
        return rm._closing_features
    import casadi as ca

    B, C = rm.n_bodies, rm.C
    x = ca.SX.sym("x", rm.n_states)
    target = ca.SX.sym("target", 3)
    m_mu = ca.SX.sym("m_mu", 4)
    pos = ca.reshape(x[: 3 * B], 3, B)
    vel = ca.reshape(x[3 * B:], 3, B)
    w = ca.DM(rm.coarse_mass_kg)
    total = float(rm.coarse_mass_kg.sum()) + ca.sum1(m_mu)
    com = (ca.mtimes(pos[:, :C], w) + ca.mtimes(pos[:, C:], m_mu)) / total
    vcom = (ca.mtimes(vel[:, :C], w) + ca.mtimes(vel[:, C:], m_mu)) / total
    if rm.M != COARSE_NODES_PER_SIDE:
        raise OcnetInputError("coarse_nodes_per_side", f"the capture features are laid out for a "
                                                       f"{COARSE_NODES_PER_SIDE} x {COARSE_NODES_PER_SIDE} coarse net, "
                                                       f"not {rm.M} x {rm.M}")
    rel_pos = pos - ca.repmat(com, 1, B)
    rel_vel = vel - ca.repmat(vcom, 1, B)
    phi = ca.vertcat(com - target, vcom, ca.vec(rel_pos), ca.vec(rel_vel))
    rm._closing_features = ca.Function("closing_features", [x, target, m_mu], [phi], ["x", "target", "m_mu"], ["phi"])
    return rm._closing_features


def flight_features(flight) -> np.ndarray:
    """The closing features of a :class:`~ocnet.solvers.reduced.ReducedFlight`."""
    f = closing_features(flight.model)
    return np.asarray(f(flight.closing_state, flight.target_m, flight.mu_mass_at_closing_kg)).ravel()


def full_model_features(outcome: dict[str, Any]) -> np.ndarray | None:
    """The features a full-model flight records at its closing instant — the centre of mass's offset and
    each MU relative to the centre of mass — NaN for the rest (velocities, the coarse nodes)."""
    com, mus = outcome.get("com_offset_at_closing_m"), outcome.get("mu_offset_at_closing_m")
    if com is None or mus is None:
        return None
    com, mus = np.asarray(com, float), np.asarray(mus, float)
    out = np.full(len(FEATURES), np.nan)
    out[0:3] = com
    for q in range(4):
        j = FEATURES.index(f"mu{q + 1}_dx_m")
        out[j: j + 3] = mus[q] - com
    return out


def mirror_permutation(M: int = COARSE_NODES_PER_SIDE) -> tuple[np.ndarray, np.ndarray]:
    """(index, sign) taking a feature vector to its mirror image in the X–Z plane (y → −y): the coarse
    node in row r goes to row M − 1 − r, MU 1 ↔ MU 4 and MU 2 ↔ MU 3, and every y component flips."""
    body_map = [(M - 1 - r) * M + c for r in range(M) for c in range(M)] + [M * M + 3 - q for q in range(4)]
    nb = len(body_map)
    index = list(range(6))
    for block in (6, 6 + 3 * nb):
        index += [block + 3 * body_map[b] + a for b in range(nb) for a in range(3)]
    sign = np.array([-1.0 if name[-3:-2] == "y" or name[-5:-4] == "y" else 1.0 for name in feature_names(M)])
    return np.array(index), sign


# ---------------------------------------------------------------- the networks
@dataclass
class MLP:
    """``out = w2 · tanh(W1 · (f − mean)/std + b1) + b2``: a logit (logistic) or a standardised value
    (regression, ``y = out·y_std + y_mean``)."""

    kind: str
    x_mean: np.ndarray
    x_std: np.ndarray
    W1: np.ndarray
    b1: np.ndarray
    w2: np.ndarray
    b2: float
    y_mean: float = 0.0
    y_std: float = 1.0
    l2: float = 0.0

    def output(self, X: np.ndarray) -> np.ndarray:
        """The raw output (logit, or the regressed value) for rows of features ``X``."""
        Z = (np.atleast_2d(X) - self.x_mean) / self.x_std
        out = np.tanh(Z @ self.W1.T + self.b1) @ self.w2 + self.b2
        return out * self.y_std + self.y_mean if self.kind == "regression" else out

    def predict(self, X: np.ndarray) -> np.ndarray:
        """A probability (logistic) or the regressed value."""
        out = self.output(X)
        return 1.0 / (1.0 + np.exp(-out)) if self.kind == "logistic" else out

    def expression(self, phi):
        """The raw output as a CasADi expression of the feature vector ``phi`` (SX or MX)."""
        import casadi as ca

        z = (phi - ca.DM(self.x_mean)) / ca.DM(self.x_std)
        out = ca.dot(ca.DM(self.w2), ca.tanh(ca.mtimes(ca.DM(self.W1), z) + ca.DM(self.b1))) + self.b2
        return out * self.y_std + self.y_mean if self.kind == "regression" else out

    def to_dict(self) -> dict[str, Any]:
        return {"kind": self.kind, "hidden": int(len(self.b1)), "l2": self.l2, "x_mean": self.x_mean.tolist(),
                "x_std": self.x_std.tolist(), "W1": self.W1.tolist(), "b1": self.b1.tolist(), "w2": self.w2.tolist(),
                "b2": float(self.b2), "y_mean": self.y_mean, "y_std": self.y_std}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> "MLP":
        return cls(d["kind"], np.asarray(d["x_mean"], float), np.asarray(d["x_std"], float), np.asarray(d["W1"], float),
                   np.asarray(d["b1"], float), np.asarray(d["w2"], float), float(d["b2"]), float(d["y_mean"]),
                   float(d["y_std"]), float(d.get("l2", 0.0)))


def fit_mlp(X: np.ndarray, y: np.ndarray, kind: str, hidden: int = 12, l2: float = 1e-3, seed: int = 0) -> MLP:
    """Fit an :class:`MLP` by L-BFGS: mean cross-entropy (logistic) or mean squared error of the
    standardised target (regression), plus ``l2`` times the squared weights."""
    from scipy.optimize import minimize

    X, y = np.asarray(X, float), np.asarray(y, float)
    n, d = X.shape
    x_mean, x_std = X.mean(axis=0), X.std(axis=0) + 1e-9
    Z = (X - x_mean) / x_std
    y_mean, y_std = (float(y.mean()), float(y.std() + 1e-9)) if kind == "regression" else (0.0, 1.0)
    t = (y - y_mean) / y_std
    H = hidden
    sizes = (H * d, H, H, 1)

    def unpack(p):
        W1 = p[: H * d].reshape(H, d)
        b1 = p[H * d: H * d + H]
        w2 = p[H * d + H: H * d + 2 * H]
        return W1, b1, w2, p[-1]

    def loss(p):
        W1, b1, w2, b2 = unpack(p)
        h = np.tanh(Z @ W1.T + b1)
        out = h @ w2 + b2
        if kind == "logistic":
            value = np.mean(np.logaddexp(0.0, out) - t * out)
            d_out = (1.0 / (1.0 + np.exp(-out)) - t) / n
        else:
            value = np.mean((out - t) ** 2)
            d_out = 2.0 * (out - t) / n
        value += l2 * (np.sum(W1**2) + np.sum(w2**2))
        dh = np.outer(d_out, w2) * (1.0 - h**2)
        grad = np.concatenate([(dh.T @ Z + 2 * l2 * W1).ravel(), dh.sum(axis=0), h.T @ d_out + 2 * l2 * w2,
                               [d_out.sum()]])
        return value, grad

    rng = np.random.default_rng(seed)
    p0 = np.concatenate([rng.normal(0.0, 1.0 / math.sqrt(d), H * d), np.zeros(H), rng.normal(0.0, 1.0 / math.sqrt(H), H),
                         [0.0]])
    assert p0.size == sum(sizes)
    res = minimize(loss, p0, jac=True, method="L-BFGS-B", options={"maxiter": 3000})
    W1, b1, w2, b2 = unpack(res.x)
    return MLP(kind, x_mean, x_std, W1, b1.copy(), w2.copy(), float(b2), y_mean, y_std, l2)


# ---------------------------------------------------------------- the model of capture
@dataclass
class CaptureModel:
    """The three learned heads over :data:`FEATURES`, their calibration and how they were made."""

    heads: dict[str, MLP]
    calibration: dict[str, Any]
    record: dict[str, Any]

    def predict(self, X: np.ndarray) -> dict[str, np.ndarray]:
        return {name: head.predict(X) for name, head in self.heads.items()}

    def to_dict(self) -> dict[str, Any]:
        return {"features": list(FEATURES), "heads": {k: h.to_dict() for k, h in self.heads.items()},
                "calibration": self.calibration, "record": self.record}

    def save(self, path: str | Path) -> None:
        from ocnet.files import write_text_atomic

        write_text_atomic(Path(path), json.dumps(self.to_dict(), indent=1) + "\n")

    @classmethod
    def load(cls, path: str | Path) -> "CaptureModel":
        from ocnet.files import parse_json, read_input_text

        path = Path(path)
        d = parse_json(read_input_text(path, "capture_model"), "capture_model", str(path))
        try:
            if d.get("features") != list(FEATURES):
                raise ValueError(f"its features are {d.get('features')}, not {list(FEATURES)}")
            heads = {k: MLP.from_dict(d["heads"][k]) for k in HEADS}
        except (AttributeError, ValueError, KeyError, TypeError) as exc:
            raise OcnetInputError("capture_model", f"{path} is not a capture model: {exc}") from None

        return cls(heads, d.get("calibration", {}), d.get("record", {}))


_SHIPPED: dict[str, CaptureModel] = {}


def shipped_capture_model() -> CaptureModel:
    """The capture model shipped with ocnet (``problems/models/capture_model.json``), read once."""
    key = str(_shipped_path())
    if key not in _SHIPPED:
        _SHIPPED[key] = CaptureModel.load(key)
    return _SHIPPED[key]


def load_capture_model(path: str | Path | None) -> CaptureModel:
    """The model at ``path``, or the shipped one for ``None``."""
    return shipped_capture_model() if path is None else CaptureModel.load(path)
