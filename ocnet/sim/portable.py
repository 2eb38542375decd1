"""Whether a mission's outcome depends on the CPU: the same missions flown with the kernels compiled for
another x86-64 target, in a subprocess, and compared bit for bit.

numba compiles for the machine it runs on. Without fast-math flags every operation the kernels use is
correctly rounded IEEE arithmetic (LLVM neither contracts to FMA nor reassociates), so the bits cannot
depend on the instruction set; this module is how that claim is checked, by the suite and by
``benchmarks/bench_portable.py``. ``generic`` is the baseline x86-64 (SSE2, no FMA): the target a
wheel built for "any x86-64" would meet.
"""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
import tempfile

import numpy as np

from ..actions import Actions
from ..scenario import Scenario
from .mission import simulate

VOLATILE = ("wall_time_s", "deployment_cached", "controller_time_s")
"""Outcome fields that are timings or cache bookkeeping, not results."""


def trajectory_digest(tr) -> str:
    """SHA-256 of a recorded trajectory's positions and attitudes (net and MUs, target, chaser, tether masses)."""
    h = hashlib.sha256()
    for a in (tr.net_pos, tr.mu_pos, tr.target_pos, tr.target_quat, tr.chaser_pos):
        h.update(np.ascontiguousarray(a).tobytes())
    if tr.tether_pos is not None:  # the discretised tether's masses
        h.update(np.ascontiguousarray(tr.tether_pos).tobytes())

    return h.hexdigest()


def fly(missions: dict[str, dict]) -> dict[str, dict]:
    """Fly each mission — ``{"integrator", "target", "tether", "actions", "record_interval_s"}``, the
    target's and tether's changes optional — from t = 0 (no deployment cache) and return its outcome
    (less :data:`VOLATILE`) and trajectory digest."""
    from .cache import DeploymentCache

    out = {}
    for name, m in missions.items():
        sc = Scenario().with_changes(target=m.get("target", {}), tether=m.get("tether", {}),
                                     mission={"integrator": m["integrator"]})

        o = simulate(sc, Actions.from_dict(m["actions"]), record=True, record_interval_s=m["record_interval_s"],
                     deployment_cache=DeploymentCache())
        out[name] = {"outcome": {k: v for k, v in o.to_dict().items() if k not in VOLATILE},
                     "trajectory_sha256": trajectory_digest(o.trajectory)}
    return out


def fly_for_cpu(missions: dict[str, dict], cpu_name: str = "generic", timeout_s: float = 900.0) -> dict[str, dict]:
    """:func:`fly` in a fresh Python process whose kernels numba compiles for ``cpu_name`` (an LLVM CPU
    name; ``host``: this machine's), with its own empty numba cache, so nothing compiled for another
    target is loaded."""
    with tempfile.TemporaryDirectory() as tmp:
        env = {**os.environ, "NUMBA_CACHE_DIR": tmp}
        env.pop("NUMBA_CPU_FEATURES", None)
        if cpu_name == "host":
            env.pop("NUMBA_CPU_NAME", None)
        else:
            env["NUMBA_CPU_NAME"] = cpu_name
        r = subprocess.run([sys.executable, "-m", "ocnet.sim.portable"], input=json.dumps(missions), env=env,
                           capture_output=True, text=True, timeout=timeout_s)
        if r.returncode != 0:
            raise RuntimeError(f"the {cpu_name} flight failed: {r.stderr.strip()[-2000:]}")
        return json.loads(r.stdout)


if __name__ == "__main__":  # the subprocess of fly_for_cpu: missions on stdin, results on stdout
    json.dump(fly(json.loads(sys.stdin.read())), sys.stdout)
