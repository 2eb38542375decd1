"""A steady-state Kalman filter designed with python-control's ``dlqe``.

:class:`KalmanFilter` estimates the state of a discrete linear system ``x⁺ = A x + B u + G w``,
``y = C x + v`` from its gain (``control.dlqe``): each call corrects the predicted state with the
measurement (the filtered estimate, what a controller uses) and predicts the next one with the
input the controller then applies. :func:`relative_navigation_filter` builds the one the guidance
controllers use: the net's centre of mass relative to the target, per axis a double integrator
whose input gain comes from the linearised reduced model, measured in position and velocity.

Examples
--------
>>> import numpy as np
>>> from ocnet.solvers.control.estimator import KalmanFilter
>>> A = np.array([[1.0, 0.1], [0.0, 1.0]]); B = np.array([[0.005], [0.1]])
>>> kf = KalmanFilter.design(A, B, np.eye(2), G=B, process_cov=np.eye(1) * 0.01, measurement_cov=np.eye(2) * 1e-4)
>>> kf.reset(np.zeros(2)); x = kf.update(np.array([1.0, 0.0])); bool(0.0 < x[0] < 1.0)  # between belief and measurement
True
>>> for _ in range(300): x = kf.update(np.array([1.0, 0.0]))  # the same measurement again and again
>>> np.round(x, 6).tolist()
[1.0, 0.0]

"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ocnet.linalg import matvec, snap


@dataclass
class KalmanFilter:
    """Steady-state Kalman filter of ``(A, B, C)``; ``gain`` is the measurement-update gain
    ``M = P Cᵀ (C P Cᵀ + R)⁻¹`` and ``predictor_gain`` the ``L = A M`` that ``control.dlqe`` returns.
    The matrices are snapped (:func:`ocnet.linalg.snap`) and applied by :func:`ocnet.linalg.matvec`,
    so the filter's estimates are the same bits on every CPU."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    gain: np.ndarray
    predictor_gain: np.ndarray
    covariance: np.ndarray

    @classmethod
    def design(cls, A: np.ndarray, B: np.ndarray, C: np.ndarray, *, G: np.ndarray, process_cov: np.ndarray,
               measurement_cov: np.ndarray) -> "KalmanFilter":
        """Gains from ``control.dlqe(A, G, C, QN, RN)``."""
        import control

        L, P, _ = control.dlqe(A, G, C, process_cov, measurement_cov)
        P = np.asarray(P)
        M = P @ C.T @ np.linalg.inv(C @ P @ C.T + measurement_cov)
        # what the filter flies with, snapped: LAPACK's design differs between CPUs in the last bits
        return cls(snap(A), snap(B), snap(C), snap(M), snap(L), P)

    def reset(self, x0: np.ndarray) -> None:
        """Start from the prediction ``x0``."""
        self.x = np.asarray(x0, float).copy()

    def update(self, y: np.ndarray) -> np.ndarray:
        """Correct the prediction with the measurement ``y``; return the filtered estimate."""
        self.x = self.x + matvec(self.gain, np.asarray(y, float) - matvec(self.C, self.x))
        return self.x

    def predict(self, u: np.ndarray, B: np.ndarray | None = None) -> np.ndarray:
        """Advance one period with input ``u`` (and, for a scheduled model, its current ``B``)."""
        self.x = matvec(self.A, self.x) + matvec(self.B if B is None else B, np.asarray(u, float))
        return self.x


def double_integrator(period_s: float, A_c: np.ndarray, B_c: np.ndarray):
    """``(A, B)`` of the continuous ``(A_c, B_c)`` held over ``period_s`` (zero-order hold, python-control)."""
    import control

    sys = control.c2d(control.ss(A_c, B_c, np.eye(A_c.shape[0]), np.zeros((A_c.shape[0], B_c.shape[1]))),
                      period_s, method="zoh")
    return np.asarray(sys.A), np.asarray(sys.B)


def relative_navigation_filter(period_s: float, A_c: np.ndarray, B_c: np.ndarray, *, accel_sigma_m_s2: float,
                               position_sigma_m: float, velocity_sigma_m_s: float) -> KalmanFilter:
    """The filter of the relative state ``[c − p (3), ċ − ṗ (3)]`` with input each MU's thrust (3, N):
    process noise an unmodelled acceleration of ``accel_sigma_m_s2`` per axis, measurements of the
    relative position and velocity with the given standard deviations."""
    A, B = double_integrator(period_s, A_c, B_c)
    h = period_s
    G = np.vstack([0.5 * h * h * np.eye(3), h * np.eye(3)])
    R = np.diag([position_sigma_m ** 2] * 3 + [velocity_sigma_m_s ** 2] * 3)
    return KalmanFilter.design(A, B, np.eye(6), G=G, process_cov=np.eye(3) * accel_sigma_m_s2 ** 2, measurement_cov=R)


def free_body_filter(period_s: float, *, position_sigma_m: float, velocity_sigma_m_s: float,
                     accel_sigma_m_s2: float = 0.01) -> KalmanFilter:
    """The filter of a body nothing steers — the target, ``[p (3), ṗ (3)]`` — measured in position and
    velocity: :func:`relative_navigation_filter` of a free double integrator (its input unused)."""
    A_c = np.zeros((6, 6))
    A_c[:3, 3:] = np.eye(3)
    return relative_navigation_filter(period_s, A_c, np.zeros((6, 3)), accel_sigma_m_s2=accel_sigma_m_s2,
                                      position_sigma_m=position_sigma_m, velocity_sigma_m_s=velocity_sigma_m_s)
