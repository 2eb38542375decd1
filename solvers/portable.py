"""Whether a mission's outcome depends on the CPU: the same missions flown with the kernels compiled for
another x86-64 target, in a subprocess, and compared bit for bit.

numba compiles for the machine it runs on. Without fast-math flags every operation the kernels use is
correctly rounded IEEE arithmetic (LLVM neither contracts to FMA nor reassociates), so the bits cannot
depend on the instruction set; this module is how that claim is checked, by the suite and by
``benchmarks/bench_portable.py``. ``generic`` is the baseline x86-64 (SSE2, no FMA): the target a
wheel built for "any x86-64" would meet.

A closed-loop mission also runs the controller's NumPy arithmetic, so the subprocess can meet another
CPU's there too: ``blas_core`` picks OpenBLAS's kernel (``OPENBLAS_CORETYPE``, e.g. ``Prescott``, a
pre-AVX one) and ``numpy_baseline`` keeps NumPy's ufuncs on their x86-64 baseline
(``NPY_DISABLE_CPU_FEATURES``: no AVX2, no AVX-512 loops).
"""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
import tempfile

import numpy as np

from ocnet.actions import Actions
from ocnet.outcome import VOLATILE_FIELDS
from ocnet.scenario import Scenario
from ocnet.sim.mission import simulate

VOLATILE = VOLATILE_FIELDS
"""Outcome fields that are timings or cache bookkeeping, not results (:data:`ocnet.outcome.VOLATILE_FIELDS`)."""


def trajectory_digest(tr) -> str:
    """SHA-256 of a recorded trajectory's positions and attitudes (net and MUs, target, chaser, tether masses)."""
    h = hashlib.sha256()
    for a in (tr.net_pos, tr.mu_pos, tr.target_pos, tr.target_quat, tr.chaser_pos):
        h.update(np.ascontiguousarray(a).tobytes())
    if tr.tether_pos is not None:  # the discretised tether's masses
        h.update(np.ascontiguousarray(tr.tether_pos).tobytes())

    return h.hexdigest()


def fly(missions: dict[str, dict]) -> dict[str, dict]:
    """Fly each mission — ``{"integrator", "target", "tether", "actuators", "winch", "closing", "actions",
    "record_interval_s"}``, the target's, tether's, actuators', winch's and closing's changes optional; or, closed loop, ``"controller"`` (a name of
    :func:`~ocnet.solvers.control.design_controller`, designed on the nominal target) and
    ``"sensor_seed"`` flying the guidance nominal plan through the default sensing — from t = 0 (no
    deployment cache) and return its outcome (less :data:`VOLATILE`) and trajectory digest."""
    from ocnet.sim.cache import DeploymentCache

    out = {}
    for name, m in missions.items():
        base = Scenario().with_changes(tether=m.get("tether", {}), actuators=m.get("actuators", {}),
                                       winch=m.get("winch", {}), closing=m.get("closing", {}),
                                       mission={"integrator": m["integrator"]})
        sc = base.with_changes(target=m.get("target", {}))
        controller = sensor = None
        if "controller" in m:
            from ocnet.problems import guidance_nominal_plan
            from ocnet.sensing import NoisySensor
            from ocnet.solvers.control import design_controller

            plan = guidance_nominal_plan()
            controller = design_controller(m["controller"], base, plan)
            sensor = NoisySensor(base.sensing, m["sensor_seed"])
        else:
            plan = Actions.from_dict(m["actions"])
        o = simulate(sc, plan, controller=controller, sensor=sensor, record=True,
                     record_interval_s=m["record_interval_s"], deployment_cache=DeploymentCache())
        out[name] = {"outcome": {k: v for k, v in o.to_dict().items() if k not in VOLATILE},
                     "trajectory_sha256": trajectory_digest(o.trajectory)}
    return out


NUMPY_ABOVE_BASELINE = "X86_V3,X86_V4,AVX512_ICL,AVX512_SPR"
"""NumPy's dispatch targets above its x86-64 baseline (``NPY_DISABLE_CPU_FEATURES``)."""


def fly_for_cpu(missions: dict[str, dict], cpu_name: str = "generic", timeout_s: float = 900.0, *,
                blas_core: str | None = None, numpy_baseline: bool = False) -> dict[str, dict]:
    """:func:`fly` in a fresh Python process whose kernels numba compiles for ``cpu_name`` (an LLVM CPU
    name; ``host``: this machine's), with its own empty numba cache, so nothing compiled for another
    target is loaded; with ``blas_core`` and ``numpy_baseline`` its NumPy meets another CPU too
    (module docstring)."""
    with tempfile.TemporaryDirectory() as tmp:
        env = {**os.environ, "NUMBA_CACHE_DIR": tmp}
        if blas_core is not None:
            env["OPENBLAS_CORETYPE"] = blas_core
        if numpy_baseline:
            env["NPY_DISABLE_CPU_FEATURES"] = NUMPY_ABOVE_BASELINE
        env.pop("NUMBA_CPU_FEATURES", None)
        if cpu_name == "host":
            env.pop("NUMBA_CPU_NAME", None)
        else:
            env["NUMBA_CPU_NAME"] = cpu_name
        r = subprocess.run([sys.executable, "-m", "ocnet.solvers.portable"], input=json.dumps(missions), env=env,
                           capture_output=True, text=True, timeout=timeout_s)
        if r.returncode != 0:
            raise RuntimeError(f"the {cpu_name} flight failed: {r.stderr.strip()[-2000:]}")
        return json.loads(r.stdout)


if __name__ == "__main__":  # the subprocess of fly_for_cpu: missions on stdin, results on stdout
    json.dump(fly(json.loads(sys.stdin.read())), sys.stdout)
