"""A mission's outcome does not depend on the CPU: the same missions, flown with the kernels compiled for
the generic x86-64 target (SSE2, no FMA) in a subprocess, are bit for bit this CPU's — both integrators,
every outcome field and the recorded trajectory."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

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
    # the MPC's QP (CasADi's qrqp) and the cold-gas valves' pulses and slews
    "mpc cold gas": {"integrator": "fast", "controller": "mpc", "sensor_seed": [0, 0, 3], "record_interval_s": 0.5,
                     "actuators": {"model": "cold_gas"},
                     "target": {"position_m": (11.0, 3.0, -52.0), "angular_velocity_rad_s": (0.0, 0.0, 0.04)}},
}
if FEEDBACK_POLICY_PATH.exists():
    MISSIONS["feedback policy"] = {"integrator": "fast", "controller": f"policy:{FEEDBACK_POLICY_PATH}",
                                   "sensor_seed": [0, 0, 2], "record_interval_s": 0.5,
                                   "target": {"position_m": (5.0, 0.0, -50.0), "angular_velocity_rad_s": (0.0, 0.0, -0.05)}}



def _has_fma() -> bool:
    try:
        return " fma " in Path("/proc/cpuinfo").read_text().split("flags", 1)[1].split("\n", 1)[0] + " "
    except (OSError, IndexError):
        return False


def test_missions_are_bit_identical_when_the_kernels_are_compiled_for_the_generic_x86_64_target():
    """... and, in the same subprocess, OpenBLAS's pre-AVX kernel and NumPy's baseline loops, which the
    closed loop's arithmetic would otherwise meet on another CPU."""
    here = fly(MISSIONS)
    there = fly_for_cpu(MISSIONS, "generic", blas_core="Prescott", numpy_baseline=True)
    for name in MISSIONS:
        assert there[name] == here[name], name
    # the missions are not all alike (a comparison of identical flights would prove nothing)
    assert len({r["trajectory_sha256"] for r in here.values()}) == len(MISSIONS)
    assert here["fast capture"]["outcome"]["success"]


PROBE = """
import numpy as np
from numba import njit

@njit(fastmath=True)
def product_minus_one(x):
    return x * x - 1.0

print(repr(product_minus_one(1.0 + 2.0 ** -30)))
"""


@pytest.mark.skipif(not _has_fma(), reason="this CPU has no FMA: fast-math arithmetic is the same as the generic target's")
def test_the_comparison_sees_arithmetic_that_does_depend_on_the_cpu(tmp_path):
    """Negative control: with fast-math, numba contracts ``x·x − 1`` to one FMA on this CPU (exact:
    2⁻²⁹ + 2⁻⁶⁰) but not on the generic target (x·x rounded first: 2⁻²⁹) — the kind of difference that
    re-rolled every mission, and that a subprocess compiled for ``generic`` does show."""
    def run(cpu: str | None) -> float:
        env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / (cpu or "host"))}
        env.pop("NUMBA_CPU_NAME", None)
        if cpu:
            env["NUMBA_CPU_NAME"] = cpu
        r = subprocess.run([sys.executable, "-c", PROBE], env=env, capture_output=True, text=True, check=True)
        return float(r.stdout)

    assert run(None) == 2.0 ** -29 + 2.0 ** -60
    assert run("generic") == 2.0 ** -29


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
        r = subprocess.run([sys.executable, "-c", BLAS_PROBE], env=env, capture_output=True, text=True, check=True)
        blas, ours = r.stdout.split()
        return blas, ours

    results = [run(core, baseline) for core, baseline in (("Haswell", False), ("Prescott", True), ("SkylakeX", False))]
    assert len({ours for _, ours in results}) == 1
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
