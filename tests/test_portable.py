"""A mission's outcome does not depend on the CPU: the same missions, flown with the kernels compiled for
the generic x86-64 target (SSE2, no FMA) in a subprocess, are bit for bit this CPU's — both integrators,
every outcome field and the recorded trajectory."""

from __future__ import annotations

import os
import subprocess
import sys

from ocnet.problems import FEEDBACK_POLICY_PATH, known_good_actions
from ocnet.solvers.portable import fly, fly_for_cpu

KG = known_good_actions().to_dict()
MISSIONS = {
    "fast capture": {"integrator": "fast", "actions": KG, "record_interval_s": 0.1},
    # the mission the issue found re-rolled on another CPU (CQI 0.955 against 0.779)
    "fast z -3.7": {"integrator": "fast", "target": {"z_offset_m": -3.7}, "actions": KG, "record_interval_s": 0.5},
    "fast spinning": {"integrator": "fast", "target": {"z_offset_m": 2.0, "angular_velocity_rad_s": (0.05, 0.0, 0.05)},
                      "actions": KG, "record_interval_s": 0.5},
    "reference capture": {"integrator": "reference", "actions": KG, "record_interval_s": 0.5},
    "fast massless tether": {"integrator": "fast", "tether": {"mass_model": "massless"}, "actions": KG,
                             "record_interval_s": 0.5},
    # closed loop: the controllers' own arithmetic (the LQR's design and filter, the policy's network)
    "lqr offset tumbling": {"integrator": "fast", "controller": "lqr", "sensor_seed": [0, 0, 1], "record_interval_s": 0.5,
                            "target": {"position_m": (12.0, -2.0, -50.0), "angular_velocity_rad_s": (0.05, 0.0, 0.03)}},
    # the braked winch (the kernels' brake and the drum's release) and the wrap manoeuvre after the trigger
    "lqr capture scenario": {"integrator": "fast", "controller": "lqr", "sensor_seed": [1, 0, 4], "record_interval_s": 0.5,
                             "winch": {"mode": "brake", "brake_tension_n": 5.0}, "closing": {"force_n": 10.0},
                             "target": {"position_m": (9.2, -3.8, -48.5), "angular_velocity_rad_s": (0.075, 0.0, 0.038)}},
    # the MPC's QP (CasADi's qrqp) and the cold-gas valves' pulses and slews
    "mpc cold gas": {"integrator": "fast", "controller": "mpc", "sensor_seed": [0, 0, 3], "record_interval_s": 0.5,
                     "actuators": {"model": "cold_gas"},
                     "target": {"position_m": (11.0, 3.0, -52.0), "angular_velocity_rad_s": (0.0, 0.0, 0.04)}},
}
if FEEDBACK_POLICY_PATH.exists():
    MISSIONS["feedback policy"] = {"integrator": "fast", "controller": f"policy:{FEEDBACK_POLICY_PATH}",
                                   "sensor_seed": [0, 0, 2], "record_interval_s": 0.5,
                                   "target": {"position_m": (5.0, 0.0, -50.0), "angular_velocity_rad_s": (0.0, 0.0, -0.05)}}



CPU_PROBE = """
import hashlib

import numpy as np
from numba import njit


@njit(fastmath=True)
def product_minus_one(x):
    return x * x - 1.0


@njit(fastmath=True)
def fast_sum(a):
    s = 0.0
    for i in range(a.shape[0]):
        s += a[i]
    return s


def cpu_probe():
    rng = np.random.default_rng(0)
    a = rng.standard_normal(1000) * 10.0 ** rng.integers(-8, 8, 1000)
    A, x = rng.standard_normal((64, 64)), rng.standard_normal(64)
    return {"fma": float(product_minus_one(1.0 + 2.0 ** -30)).hex(), "vector sum": float(fast_sum(a)).hex(),
            "blas": hashlib.sha256((A @ x).tobytes()).hexdigest()}
"""
"""Arithmetic that does depend on the CPU: with fast-math numba contracts ``x·x − 1`` to one FMA where the
target has one (exact: 2⁻²⁹ + 2⁻⁶⁰; the generic target rounds x·x first: 2⁻²⁹) and vectorises the sum with
the target's vector width (AVX's 4 lanes against SSE2's 2: another order of additions); NumPy's ``@`` goes
through OpenBLAS's kernel."""

PROBE_HOOK = CPU_PROBE + """
import ocnet.sim.mission as _mission

_simulate = _mission.simulate


class _Probed:
    def __init__(self, o):
        self.trajectory = o.trajectory
        self._outcome = {**o.to_dict(), "cpu_probe": cpu_probe()}

    def to_dict(self):
        return self._outcome


def _probed_simulate(*args, **kwargs):
    return _Probed(_simulate(*args, **kwargs))


_mission.simulate = _probed_simulate
"""
"""A ``sitecustomize`` for :func:`fly_for_cpu`'s subprocess: each mission it flies also reports
:data:`CPU_PROBE` as that process computes it."""


def test_missions_are_bit_identical_when_the_kernels_are_compiled_for_the_generic_x86_64_target(tmp_path, monkeypatch):
    """... and, in the same subprocess, OpenBLAS's pre-AVX kernel and NumPy's baseline loops, which the
    closed loop's arithmetic would otherwise meet on another CPU. The negative control rides in that
    subprocess: each mission it flies reports :data:`CPU_PROBE`, which must be the generic target's and
    differ from this process's — else the comparison would be of this CPU with itself."""
    (tmp_path / "sitecustomize.py").write_text(PROBE_HOOK)
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join(filter(None, [str(tmp_path), os.environ.get("PYTHONPATH")])))
    probe: dict = {}
    exec(CPU_PROBE, probe)
    here_probe = probe["cpu_probe"]()

    here = fly(MISSIONS)
    there = fly_for_cpu(MISSIONS, "generic", blas_core="Prescott", numpy_baseline=True)
    assert sorted(there) == sorted(MISSIONS)
    probes = {tuple(sorted(there[name]["outcome"].pop("cpu_probe").items())) for name in MISSIONS}
    assert len(probes) == 1
    there_probe = dict(probes.pop())
    for name in MISSIONS:
        assert there[name] == here[name], name
    # the missions are not all alike (a comparison of identical flights would prove nothing)
    assert len({r["trajectory_sha256"] for r in here.values()}) == len(MISSIONS)
    assert here["fast capture"]["outcome"]["success"]

    # the subprocess compiled for the generic target (no FMA) and ran another OpenBLAS kernel
    assert there_probe["fma"] == (2.0 ** -29).hex(), "the subprocess's kernels were not compiled for generic"
    assert there_probe["blas"] != here_probe["blas"], "the subprocess ran this process's OpenBLAS kernel"
    differ = [k for k in ("fma", "vector sum") if there_probe[k] != here_probe[k]]
    assert differ, ("no control shows this CPU's numba arithmetic differing from the generic target's "
                    f"({here_probe}): the comparison cannot tell them apart here")


BLAS_PROBE = """
import numpy as np
from ocnet.linalg import matvec
rng = np.random.default_rng(0)
A, x = rng.standard_normal((64, 64)), rng.standard_normal(64)
print((A @ x).tobytes().hex(), matvec(A, x).tobytes().hex())
"""


def test_the_blas_kernel_moves_a_matrix_product_and_not_ocnets():
    """Negative control of the closed loop's half: NumPy's ``@`` goes through OpenBLAS, whose kernel
    (here forced with ``OPENBLAS_CORETYPE``) changes the bits of a 64 × 64 product; ocnet.linalg.matvec,
    what the controllers use, gives the same bits under every kernel and NumPy's baseline loops."""
    def run(core: str, baseline: bool) -> tuple[str, str]:
        env = {**os.environ, "OPENBLAS_CORETYPE": core}
        if baseline:
            from ocnet.solvers.portable import NUMPY_ABOVE_BASELINE

            env["NPY_DISABLE_CPU_FEATURES"] = NUMPY_ABOVE_BASELINE
        r = subprocess.run([sys.executable, "-c", BLAS_PROBE], env=env, capture_output=True, text=True)
        if r.returncode in (-4, 132):  # SIGILL: a kernel this CPU cannot run (AVX-512 code on an AVX2 CPU)
            return None
        assert r.returncode == 0, r.stderr
        blas, ours = r.stdout.split()
        return blas, ours

    cores = (("Haswell", False), ("Prescott", True), ("SkylakeX", False))
    results = [res for res in (run(core, baseline) for core, baseline in cores) if res is not None]
    assert len(results) >= 2 and len({ours for _, ours in results}) == 1
    assert len({blas for blas, _ in results}) > 1, "no two OpenBLAS kernels differ here: the control shows nothing"


ATTITUDE_PROBE = """
import hashlib
import numpy as np
from ocnet import Scenario
from ocnet.model.frames import quat_from_rotation_vector, quat_from_y_to, rotation_angle
from ocnet.model.system import build_model
rng = np.random.default_rng(0)
vs = rng.standard_normal((2000, 3))
ours, blas = hashlib.sha256(), hashlib.sha256()
for v in vs:
    q = quat_from_y_to(v)
    ours.update(q.tobytes() + quat_from_rotation_vector(0.01 * v).tobytes() + np.float64(rotation_angle(q)).tobytes())
    blas.update(np.float64(np.linalg.norm(v)).tobytes())
tilted = Scenario().with_changes(target={"axis": (0.0, 1.0, 0.4), "angular_velocity_rad_s": (0.05, 0.0, 0.03)})
init = build_model(tilted, m0_kg=2.5, thrust_n=1.0).initial
ours.update(init.target_quat.tobytes() + init.target_omega.tobytes() + init.scalars.tobytes())
print(ours.hexdigest(), blas.hexdigest())
"""


def test_a_tilted_targets_attitude_and_the_sensed_attitude_do_not_go_through_the_blas():
    """The attitude helpers (a tilted target's initial attitude and body rate, the attitude sensor's small
    rotations) give the same bits under three OpenBLAS kernels, where ``np.linalg.norm`` of the same
    3-vectors does not (the negative control: a one-ulp start re-rolls a chaotic capture)."""
    def run(core: str) -> tuple[str, str] | None:
        env = {**os.environ, "OPENBLAS_CORETYPE": core}
        r = subprocess.run([sys.executable, "-c", ATTITUDE_PROBE], env=env, capture_output=True, text=True)
        if r.returncode in (-4, 132):  # SIGILL: a kernel this CPU cannot run (AVX-512 code on an AVX2 CPU)
            return None
        assert r.returncode == 0, r.stderr
        ours, blas = r.stdout.split()
        return ours, blas

    results = [res for res in map(run, ("Haswell", "Prescott", "SkylakeX")) if res is not None]
    assert len(results) >= 2 and len({ours for ours, _ in results}) == 1
    assert len({blas for _, blas in results}) > 1, "no two OpenBLAS kernels differ on a 3-vector's norm here"
