"""A mission's outcome does not depend on the CPU: the same missions, flown with the kernels compiled for
the generic x86-64 target (SSE2, no FMA) in a subprocess, are bit for bit this CPU's — both integrators,
every outcome field and the recorded trajectory."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from ocnet.problems import known_good_actions
from ocnet.sim.portable import fly, fly_for_cpu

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

}



def _has_fma() -> bool:
    try:
        return " fma " in Path("/proc/cpuinfo").read_text().split("flags", 1)[1].split("\n", 1)[0] + " "
    except (OSError, IndexError):
        return False


def test_missions_are_bit_identical_when_the_kernels_are_compiled_for_the_generic_x86_64_target():
    here = fly(MISSIONS)
    there = fly_for_cpu(MISSIONS, "generic")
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
