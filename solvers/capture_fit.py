"""Fitting the learned capture constraints (:mod:`ocnet.solvers.capture_model`): a dataset's records
turned into closing features and labels, the three heads fitted, and their calibration on a held-out
fifth. Apart from the model itself because fitting flies the reduced model and records the IPOPT
options the model is for, while IPOPT only reads the fitted model."""

from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np

from ocnet.scenario import Scenario
from ocnet.solvers.capture_model import (
    FEATURES,
    HEADS,
    LOG_CQI_RANGE,
    MLP,
    CaptureModel,
    fit_mlp,
    flight_features,
    full_model_features,
    mirror_permutation,
)

def dataset_arrays(records: Sequence[dict[str, Any]], scenario: Scenario, options=None) -> dict[str, np.ndarray]:
    """Closing features (reduced model) and labels (full model) of every record whose decision reaches
    the closing distance in the reduced model; also the full model's own position features (NaN where
    the full model missed the closing distance)."""
    from ocnet.actions import Actions
    from ocnet.problems.targets import scenario_for
    from ocnet.solvers.capture_data import captured
    from ocnet.solvers.reduced import ReducedModel

    rm = ReducedModel(scenario, (2.0, 2.5), options)
    rows, full_rows, log_cqi, locks, cap, index = [], [], [], [], [], []
    cq = scenario.capture_quality
    for r in records:
        out = r.get("outcome")
        if out is None:
            continue
        a = Actions.from_dict(r["actions"])
        target = np.asarray(scenario_for(scenario, r["params"]).target.centre_m, float)
        flight = rm.simulate(a, target, dt_s=0.02)
        if not flight.closing_reached:
            continue
        rows.append(flight_features(flight))
        ff = full_model_features(out) if out.get("closing_triggered") else None  # not at the miss cap
        full_rows.append(ff if ff is not None else np.full(len(FEATURES), np.nan))
        cqi = out.get("cqi_settled")
        bad = out["diverged"] or cqi is None or not math.isfinite(cqi)
        log_cqi.append(LOG_CQI_RANGE[1] if bad else float(np.clip(math.log(max(cqi, 1e-9)), *LOG_CQI_RANGE)))
        locks.append(float((not out["diverged"]) and out["locked_pairs"] >= cq.min_locked_pairs))
        cap.append(float(captured(out, scenario)))
        index.append(int(r["index"]))
    n = len(FEATURES)
    return {"X": np.array(rows).reshape(-1, n), "X_full": np.array(full_rows).reshape(-1, n),
            "log_cqi": np.array(log_cqi), "locks_ok": np.array(locks), "capture": np.array(cap),
            "index": np.array(index, dtype=int)}


def mirrored(X: np.ndarray) -> np.ndarray:
    """The features of the mirror-image flights. The default scene is symmetric about the X–Z plane (the
    target at y = 0 with its axis along Y, a symmetric ejection), so a flight and its mirror image have
    the same CQI and N_L: fitting on both halves the model's freedom to be asymmetric."""
    index, sign = mirror_permutation()
    return np.asarray(X, float)[:, index] * sign


def _auc(p: np.ndarray, y: np.ndarray) -> float:
    """Area under the ROC curve (the probability a capture ranks above a miss)."""
    from scipy.stats import rankdata

    pos, neg = y > 0.5, y <= 0.5
    if not pos.any() or not neg.any():
        return float("nan")
    r = rankdata(p)
    return float((r[pos].sum() - pos.sum() * (pos.sum() + 1) / 2) / (pos.sum() * neg.sum()))


def reliability(p: np.ndarray, y: np.ndarray, bins: int = 10) -> list[dict[str, float]]:
    """Predicted probability against the observed frequency in ``bins`` equal-width bins."""
    edges = np.linspace(0.0, 1.0, bins + 1)
    out = []
    for lo, hi in zip(edges[:-1], edges[1:]):
        m = (p >= lo) & ((p < hi) if hi < 1.0 else (p <= hi))
        if m.any():
            out.append({"lo": float(lo), "hi": float(hi), "count": int(m.sum()), "predicted": float(p[m].mean()),
                        "observed": float(y[m].mean())})
    return out


def classifier_report(p: np.ndarray, y: np.ndarray) -> dict[str, Any]:
    base = float(y.mean())
    return {"samples": int(len(y)), "base_rate": base, "accuracy": float(np.mean((p >= 0.5) == (y > 0.5))),
            "brier": float(np.mean((p - y) ** 2)), "brier_base_rate": float(np.mean((base - y) ** 2)),
            "auc": _auc(p, y), "reliability": reliability(p, y)}


def choose_and_fit(X: np.ndarray, y: np.ndarray, kind: str, seed: int,
                   grid: Sequence[tuple[int, float]] = ((8, 1e-3), (12, 1e-3), (12, 1e-2), (24, 1e-2))) -> MLP:
    """Pick (hidden units, L2) on a validation fifth of the training rows, then refit on them all."""
    rng = np.random.default_rng([seed, 5])
    val = rng.uniform(size=len(y)) < 0.2
    best = None
    for hidden, l2 in grid:
        m = fit_mlp(X[~val], y[~val], kind, hidden, l2, seed)
        out = m.output(X[val])
        if kind == "logistic":
            score = float(np.mean(np.logaddexp(0.0, out) - y[val] * out))
        else:
            score = float(np.mean((out - y[val]) ** 2))
        if best is None or score < best[0]:
            best = (score, hidden, l2)
    return fit_mlp(X, y, kind, best[1], best[2], seed)


def rule_precision(model: CaptureModel, X: np.ndarray, captured_: np.ndarray, cqi_backoff: float,
                   min_lock_probability: float, limit_cqi: float) -> dict[str, Any]:
    """How the NLP's learned rule (log CQI ≤ log limit − back-off and P(N_L ≥ 8) ≥ p) sorts flights:
    the fraction called feasible, and the fraction of those that capture."""
    pred = model.predict(X)
    ok = (pred["log_cqi"] <= math.log(limit_cqi) - cqi_backoff) & (pred["locks_ok"] >= min_lock_probability)
    return {"cqi_backoff": cqi_backoff, "min_lock_probability": min_lock_probability, "called_feasible": int(ok.sum()),
            "of_samples": int(len(ok)), "precision": float(captured_[ok].mean()) if ok.any() else None,
            "recall": float(ok[captured_ > 0.5].mean()) if (captured_ > 0.5).any() else None}


def fit_capture_model(groups: dict[str, dict[str, np.ndarray]], *, seed: int = 0, command: str = "",
                      scenario: Scenario | None = None) -> CaptureModel:
    """Fit the three heads on every group's rows but each fifth (by record index), mirror images
    included, and report the calibration on those fifths (in the model's ``calibration``): over the
    ``base`` group (random decisions) and over the refinement rounds (where the planner goes)."""
    import platform

    from ocnet.runs import git_commit, package_versions
    from ocnet.solvers.ipopt import IpoptOptions

    scenario = scenario or Scenario()
    keys = ("X", "X_full", "log_cqi", "locks_ok", "capture")
    train = {k: np.concatenate([g[k][g["index"] % 5 != 0] for g in groups.values()]) for k in keys}
    Xt = np.vstack([train["X"], mirrored(train["X"])])
    heads = {name: choose_and_fit(Xt, np.concatenate([train[name], train[name]]), kind, seed)
             for name, kind in HEADS.items()}
    cal: dict[str, Any] = {"train_samples": int(len(train["X"])), "train_rows_with_mirror_images": int(len(Xt)),
                           "groups": {k: int(len(g["X"])) for k, g in groups.items()}}
    model = CaptureModel(heads, cal, {
        "command": command, "commit": git_commit(), "seed": seed, "machine": platform.platform(),
        "versions": package_versions(("numpy", "scipy", "casadi")), "scenario": "default",
    })
    o = IpoptOptions()
    parts = {"base": [g for k, g in groups.items() if k == "base"],
             "refinement": [g for k, g in groups.items() if k != "base"]}
    for part, gs in parts.items():
        if not gs:
            continue
        test = {k: np.concatenate([g[k][g["index"] % 5 == 0] for g in gs]) for k in keys}
        X = test["X"]
        rep: dict[str, Any] = {"held_out_samples": int(len(X))}
        for name, kind in HEADS.items():
            if kind == "logistic":
                rep[name] = classifier_report(heads[name].predict(X), test[name])
            else:
                pred, y = heads[name].predict(X), test[name]
                rep[name] = {"rmse": float(np.sqrt(np.mean((pred - y) ** 2))),
                             "r2": float(1.0 - np.mean((pred - y) ** 2) / np.var(y)),
                             "cqi_ok_accuracy": float(np.mean((pred <= math.log(2.5)) == (y <= math.log(2.5))))}
        gap = test["X_full"] - X
        rep["reduced_vs_full_feature_rms"] = {FEATURES[j]: float(np.sqrt(np.nanmean(gap[:, j] ** 2)))
                                              for j in range(len(FEATURES)) if np.isfinite(gap[:, j]).any()}
        rep["rule"] = rule_precision(model, X, test["capture"], o.cqi_backoff, o.min_lock_probability,
                                     scenario.capture_quality.max_settled_cqi)
        cal[part] = rep
    return model
