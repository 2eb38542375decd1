"""Shared fixtures: full missions are flown once per test session and reused."""

from __future__ import annotations

import contextlib
import functools
import io
import os
import signal
import subprocess
import time

import numpy as np
import pytest

from ocnet import Actions, Scenario, simulate
from ocnet.model.frames import quat_matrix
from ocnet.problems import default_scenario, known_good_actions
from ocnet.problems.agreement import MISS_ACTIONS  # thrust away from the target: -X and back
from ocnet.sim.mission import Stepper


def _on(integrator: str) -> Scenario:
    return default_scenario().with_changes(mission={"integrator": integrator})


@functools.lru_cache(maxsize=None)
def flight(name: str, integrator: str):
    """The suite's shared full missions, flown once per session: the known-good ``capture`` of the
    default scenario (recorded every 0.1 s) and the deliberate ``miss`` (every 0.5 s)."""
    if name == "capture":
        return simulate(_on(integrator), known_good_actions(), record=True, record_interval_s=0.1)
    return simulate(_on(integrator), MISS_ACTIONS, record=True, record_interval_s=0.5)


@pytest.fixture(scope="session", params=["fast", "reference"])
def capture(request):
    """The known-good capture of the default scenario on each integrator."""
    return flight("capture", request.param)


@pytest.fixture(scope="session", params=["fast", "reference"])
def miss(request):
    return flight("miss", request.param)


def run_cli(argv: list[str]) -> tuple[int, str, str]:
    """``ocnet ARGV`` in this process: (exit code, stdout, stderr); argparse's refusals included."""
    from ocnet.cli import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
        try:
            code = main(argv)
        except SystemExit as exc:
            code = exc.code
    return code, out.getvalue(), err.getvalue()


def start(cmd: list[str]) -> subprocess.Popen:
    """Start ``cmd`` in the background (e.g. the uninterrupted twin of a run a test kills, so the two
    share the machine's two cores); :func:`finish` collects it."""
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def finish(proc: subprocess.Popen, timeout_s: float = 900.0) -> subprocess.CompletedProcess:
    """Wait for a command :func:`start` began; its exit status and output as ``subprocess.run`` gives."""
    out, err = proc.communicate(timeout=timeout_s)
    return subprocess.CompletedProcess(proc.args, proc.returncode, out, err)


def kill_when(cmd: list[str], ready, deadline_s: float = 400.0) -> None:
    """Start ``cmd`` and SIGKILL it as soon as ``ready()`` holds (or it ends, or the deadline passes),
    with its process group: its pool workers die with it, as on a crashed machine, not left orphaned."""
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    deadline = time.time() + deadline_s
    while time.time() < deadline and proc.poll() is None and not ready():
        time.sleep(0.02)
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except ProcessLookupError:  # it ended by itself, workers and all: the caller's checks say whether in time
        pass
    proc.wait()


def small_scenario(**changes) -> Scenario:
    """A 6 m net (7 x 7 nodes) with the target just in front of it: cheap runs with contact."""
    base = {
        "net": {"side_length_m": 6.0, "stowed_side_length_m": 0.6},
        "target": {"position_m": (0.0, 0.0, -4.5)},
    }
    for k, v in changes.items():
        base.setdefault(k, {}).update(v)
    return Scenario().with_changes(**base)


def stepper(scenario: Scenario, actions: Actions | None = None) -> Stepper:
    actions = actions or Actions(psi_deg=(45.0, 135.0, 225.0, 315.0), theta_deg=30.0)
    return Stepper.holding(scenario, actions)


def linear_momentum(st: Stepper) -> np.ndarray:
    s = st.s
    return (s.mass[:, None] * s.vel).sum(axis=0) + st.scenario.target.mass_kg * s.target_vel


def angular_momentum(st: Stepper) -> np.ndarray:
    """About the origin: point bodies, target translation and target spin."""
    s = st.s
    L = np.cross(s.pos, s.mass[:, None] * s.vel).sum(axis=0)
    L += np.cross(s.target_pos, st.scenario.target.mass_kg * s.target_vel)
    R = quat_matrix(s.target_quat)
    L += R @ (st.model.target_inertia * s.target_omega)
    return L


def tree(folder) -> dict[str, tuple]:
    """Every path under ``folder`` (itself included): its kind, mode, modification time and, for a
    file, its bytes' digest; a link's target, never followed. Two equal trees: nothing was changed."""
    import hashlib
    import stat

    out = {}
    for p in [folder, *sorted(folder.rglob("*"))]:
        st_ = p.lstat()
        body = os.readlink(p) if stat.S_ISLNK(st_.st_mode) else \
            hashlib.sha256(p.read_bytes()).hexdigest() if stat.S_ISREG(st_.st_mode) else None
        out[str(p.relative_to(folder))] = (stat.S_IFMT(st_.st_mode), st_.st_mode, st_.st_mtime_ns, body)
    return out


def rewrite_entry(path, *, sign: bool = False, drop: tuple[str, ...] = (), **changes) -> None:
    """Replace arrays of the deployment-cache entry ``path`` (and ``drop`` some); ``sign``: sign its
    state anew under its own key, as the cache does, so the digest passes it and only the checks
    behind the digest can refuse it."""
    from ocnet.sim import cache as cache_module

    with np.load(path) as data:
        arrays = {k: data[k] for k in data.files if k not in drop}
    arrays.update(changes)
    if sign:
        key = str(arrays[cache_module.KEY_FIELD])
        arrays[cache_module.DIGEST_FIELD] = np.array(cache_module._digest(key, arrays))
    np.savez(path.with_suffix(".tmp.npz"), **arrays)
    path.with_suffix(".tmp.npz").replace(path)


@functools.lru_cache(maxsize=None)
def nominal_design(*, tether: str = "discretised", density: float | None = None, m0: float | None = None):
    """The guidance nominal plan's design flight (a controller's path) on the default scenario with
    that tether model, net density and initial MU mass; cached: every test of one design shares it."""
    import dataclasses

    from ocnet.problems import guidance_nominal_plan
    from ocnet.solvers.control.nominal import design_flight

    plan = guidance_nominal_plan()
    if m0 is not None:
        plan = dataclasses.replace(plan, m0_kg=m0)
    net = {} if density is None else {"density_kg_m3": density}
    return design_flight(Scenario().with_changes(net=net, tether={"mass_model": tether}), plan)


def spaces_env(observations: int, actions: int) -> type:
    """A stand-in ``gym.Env`` class with only spaces (boxes on [-1, 1]) and a zero reset: enough to
    build a fresh, untrained model of that shape. gymnasium is imported here, not with conftest."""
    import gymnasium as gym

    class Spaces(gym.Env):
        observation_space = gym.spaces.Box(-1.0, 1.0, (observations,), np.float32)
        action_space = gym.spaces.Box(-1.0, 1.0, (actions,), np.float32)

        def reset(self, seed=None, options=None):
            return np.zeros(observations, np.float32), {}

    return Spaces
