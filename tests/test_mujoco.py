"""The MuJoCo twin (ocnet.sim.mujoco): its physics checked on its own, then against ocnet's reference."""

from __future__ import annotations

import importlib.metadata
import os
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest
from packaging.requirements import Requirement


def _missing_from_all_but_mujoco() -> list[str]:
    """The distributions of pyproject's ``.[all]`` (the README's install), less MuJoCo's extra, that are not
    installed: none missing means this is ``.[all]``, where a missing MuJoCo is a broken install."""
    extras = tomllib.loads((Path(__file__).resolve().parent.parent / "pyproject.toml").read_text())
    extras = extras["project"]["optional-dependencies"]
    named = set().union(*(Requirement(r).extras for r in extras["all"])) - {"mujoco"}
    missing = []
    for req in (Requirement(r) for extra in sorted(named) for r in extras[extra]):
        if req.marker is None or req.marker.evaluate():
            try:
                importlib.metadata.version(req.name)
            except importlib.metadata.PackageNotFoundError:
                missing.append(req.name)
    return missing


try:
    import mujoco  # noqa: F401
except ImportError as e:
    if not _missing_from_all_but_mujoco():
        pytest.fail(f"the rest of .[all] is installed but mujoco does not import ({e}): "
                    "pip install -c constraints.txt -e \".[all]\"", pytrace=False)
    pytest.skip("the MuJoCo twin is the optional extra: pip install -e \".[mujoco]\"", allow_module_level=True)

from conftest import linear_momentum  # noqa: E402
from ocnet import Scenario, simulate  # noqa: E402
from ocnet.actions import Actions  # noqa: E402
from ocnet.errors import OcnetInputError  # noqa: E402
from ocnet.model import layout as L  # noqa: E402
from ocnet.model.system import build_model  # noqa: E402
from ocnet.problems import known_good_actions  # noqa: E402
from ocnet.sim import mujoco as twin  # noqa: E402
from ocnet.sim.cache import DeploymentCache  # noqa: E402
from ocnet.sim.mission import ignition_state, stepper  # noqa: E402

SMALL = {"net": {"side_length_m": 4.0, "stowed_side_length_m": 0.4}, "mission": {"integrator": "mujoco"}}


def test_twin_is_a_stepper_of_the_same_bodies():
    sc = Scenario().with_changes(**SMALL)
    model = build_model(sc, m0_kg=2.5, thrust_n=8.9)
    r = stepper(model, sc)
    assert isinstance(r, twin.MujocoStepper)
    # three slide joints per point body and the target's free joint: qpos is the world position
    assert r.mjm.nv == 3 * model.n_bodies + 6
    np.testing.assert_array_equal(r.mjd.qpos[: 3 * model.n_bodies].reshape(-1, 3), model.initial.pos)
    # a thread's limit reference: ω = √(k/m_red) capped at frequency_cap/dt, damping 2ζω, over the impedance
    st = r.settings
    k, a, b = model.thread_k[0], model.thread_i[0], model.thread_j[0]
    m_red = model.initial.mass[a] * model.initial.mass[b] / (model.initial.mass[a] + model.initial.mass[b])
    w = min(np.sqrt(k / m_red), st.frequency_cap / model.dt)
    np.testing.assert_allclose(r.mjm.tendon_solref_lim[0], [-w * w / st.impedance, -2 * sc.net.damping_ratio * w / st.impedance],
                               rtol=1e-12)


def test_twin_conserves_momentum_in_deployment():
    """No thrust, no contact: tendon forces are pairwise and the drum's masses leave at the chaser's
    velocity, so the bodies' momentum holds to round-off while the net opens and the tether pays out."""
    sc = Scenario().with_changes(**SMALL)
    r = stepper(build_model(sc, m0_kg=2.5, thrust_n=8.9), sc)
    p0 = linear_momentum(r)
    scale = float((r.s.mass * np.linalg.norm(r.s.vel, axis=1)).sum())
    r.advance(2500, burning=False, closing=False, tether_locked=False, stop=False)
    assert r.s.scalars[L.S_TETHER_N] >= 1  # the tether paid out masses on the way
    assert r.mjd.nefc > 0  # taut threads acted
    np.testing.assert_allclose(linear_momentum(r), p0, atol=1e-9 * scale)


def test_twin_thrust_is_the_commanded_impulse():
    """MUs at their dry mass (no mass to lose) thrusting along −Z: the momentum grows by 4·F·t exactly."""
    sc = Scenario().with_changes(**SMALL)
    model = build_model(sc, m0_kg=sc.mu.dry_mass_kg, thrust_n=8.9)
    r = stepper(model, sc)
    from ocnet.controller import Command

    r.command(Command(np.tile([0.0, 0.0, -1.0], (4, 1)), np.full(4, 5.0)))
    p0 = linear_momentum(r)
    r.advance(400, burning=True, closing=False, tether_locked=False, stop=False)
    np.testing.assert_allclose(linear_momentum(r) - p0, [0.0, 0.0, -4 * 5.0 * 400 * model.dt], atol=1e-9)
    np.testing.assert_allclose(r.s.scalars[L.S_MU_BURN:L.S_MU_BURN + 4], 400 * model.dt * 5.0 / 8.9, rtol=1e-12)


def test_twin_refuses_what_it_cannot_fly(monkeypatch):
    sc = Scenario().with_changes(**SMALL, tether={"mass_model": "inertial"})
    with pytest.raises(OcnetInputError, match="tether.mass_model"):
        stepper(build_model(sc, m0_kg=2.5, thrust_n=8.9), sc)
    for text, field in [('{"cone": "round"}', "mujoco.cone"), ('{"speed": 1}', twin.SETTINGS_ENV),
                        ("[1]", twin.SETTINGS_ENV), ('{"frequency_cap": 3}', "mujoco.frequency_cap")]:
        monkeypatch.setenv(twin.SETTINGS_ENV, text)
        with pytest.raises(OcnetInputError, match=field.replace(".", r"\.")):
            twin.current_settings()


def test_cli_refuses_bad_twin_settings_in_one_line():
    env = {**os.environ, twin.SETTINGS_ENV: '{"solver": "magic"}'}
    run = subprocess.run([sys.executable, "-m", "ocnet.cli", "simulate", "--integrator", "mujoco", "--json"],
                         capture_output=True, text=True, env=env)
    assert run.returncode == 2
    assert run.stderr.strip().count("\n") == 0 and "mujoco.solver" in run.stderr


def test_twin_speed_limit_is_a_divergence_never_a_capture():
    sc = Scenario().with_changes(**{**SMALL, "mission": {"integrator": "mujoco", "max_speed_m_s": 1.0}})
    out = simulate(sc, Actions(psi_deg=(60, 90, -90, -60), theta_deg=40))
    assert out.diverged and not out.success and out.failure == "diverged"


@pytest.fixture(scope="module")
def deployed():
    """The default scenario's deployment on MuJoCo (kept in a cache) and on ocnet's reference."""
    cache = DeploymentCache()
    a = known_good_actions()
    mj = Scenario().with_changes(mission={"integrator": "mujoco"})
    _, s_mj = ignition_state(mj, a.m0_kg, cache)
    _, s_ref = ignition_state(Scenario().with_changes(mission={"integrator": "reference"}), a.m0_kg, DeploymentCache())
    return cache, s_mj, s_ref


def test_twin_deployment_matches_the_reference(deployed):
    """Issue 26's target: node RMS at ignition ≤ 2 % of the net's side (measured 0.8 %)."""
    _, s_mj, s_ref = deployed
    model = build_model(Scenario(), m0_kg=2.5, thrust_n=8.9)
    n = model.n_net + 4
    rms = float(np.sqrt(((s_mj.pos[:n] - s_ref.pos[:n]) ** 2).sum(axis=1).mean()))
    assert rms <= 0.02 * Scenario().net.side_length_m
    # the payout both fly: the same number of the tether's masses off the drum, within one
    assert abs(s_mj.scalars[L.S_TETHER_N] - s_ref.scalars[L.S_TETHER_N]) <= 1


def test_twin_captures_the_known_good_action_like_the_reference(deployed):
    """One mission both engines capture (the known-good action at the nominal target), with the same
    burn: its end is set by the approach, which contact does not touch (0.2 % measured)."""
    cache, _, _ = deployed
    a = known_good_actions()
    mj = simulate(Scenario().with_changes(mission={"integrator": "mujoco"}), a, deployment_cache=cache)
    ref = simulate(Scenario().with_changes(mission={"integrator": "reference"}), a)
    assert mj.success and ref.success, (mj.failure, ref.failure)
    assert mj.integrator == "mujoco" and mj.burn_end == ref.burn_end
    assert abs(mj.burn_time_s - ref.burn_time_s) <= 0.01 * ref.burn_time_s


def test_twin_mission_from_a_cached_deployment_is_the_mission_flown_whole():
    """The solver starts cold at ignition either way, so the cache changes no bit of the outcome."""
    sc = Scenario().with_changes(net=SMALL["net"], target={"position_m": [1.0, 0.0, -12.0]},
                                 thrusters={"ignition_time_s": 2.0, "closing_cap_s": 6.0},
                                 mission={"integrator": "mujoco", "capture_duration_s": 3.0})
    a = Actions(psi_deg=(60, 90, -90, -60), theta_deg=40, m0_kg=2.5, thrust_n=8.9)
    whole = simulate(sc, a).to_dict()
    cache = DeploymentCache()
    simulate(sc, a, deployment_cache=cache)
    cached = simulate(sc, a, deployment_cache=cache).to_dict()
    assert cached["deployment_cached"] and not whole["deployment_cached"]
    for k in ("wall_time_s", "deployment_cached", "controller_time_s"):
        whole.pop(k), cached.pop(k)
    assert cached == whole
    assert whole["max_penetration_m"] > 0.0  # the net met the target: contact and closing were in it
