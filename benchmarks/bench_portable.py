"""Portable kernels: the fast mission's wall time against an earlier commit's, measured in the same run,
and the missions' bits on this CPU's target against the generic x86-64 target's. Prints one JSON object.

* ``timing``: the whole fast mission (default scenario, known-good actions, flown from t = 0, no
  deployment cache) in alternating fresh processes of this tree and of ``--against`` (checked out into
  a temporary git worktree, run with its own numba cache): ``--rounds`` processes each, ``--repeats``
  timed missions per process after a warm-up; medians and the ratio ``this / against``.
* ``portability``: the missions of ``tests/test_portable.py`` flown in subprocesses compiled for this
  CPU (``host``) and for ``generic``; ``identical`` when every outcome field and trajectory digest agree.

    python benchmarks/bench_portable.py                      # against 93f99e7, the last fast-math kernels
    python benchmarks/bench_portable.py --against HEAD~1 --rounds 3
    python benchmarks/bench_portable.py --tether discretised --skip-portability   # the paper's tether too
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

# The timed child uses only the API every commit since the control hook shares.
CHILD = """
import json, sys
from ocnet import Actions, Scenario
from ocnet.sim.cache import DeploymentCache
from ocnet.sim.mission import ensure_compiled, simulate
repeats = int(sys.argv[1])
ensure_compiled()
sc = Scenario().with_changes(mission={"integrator": "fast"})
if len(sys.argv) > 2:  # a tether model of this tree (an older commit is timed on its default)
    sc = sc.with_changes(tether={"mass_model": sys.argv[2]})
a = Actions(psi_deg=(60.0, 80.0, -80.0, -60.0), theta_deg=45.0, m0_kg=2.5, thrust_n=8.9)
simulate(sc, a, deployment_cache=DeploymentCache())
walls = [simulate(sc, a, deployment_cache=DeploymentCache()).wall_time_s for _ in range(repeats)]
o = simulate(sc, a, deployment_cache=DeploymentCache())
print(json.dumps({"walls": walls, "cqi_settled": o.cqi_settled, "locked_pairs": o.locked_pairs}))
"""


def _timed(tree: Path, cache: Path, repeats: int, tether: str | None = None) -> dict:
    env = {**os.environ, "PYTHONPATH": str(tree), "NUMBA_CACHE_DIR": str(cache)}
    env.pop("NUMBA_CPU_NAME", None)
    r = subprocess.run([sys.executable, "-c", CHILD, str(repeats), *([tether] if tether else [])], env=env,
                       capture_output=True, text=True, cwd=tempfile.gettempdir())
    if r.returncode != 0:
        raise SystemExit(f"bench_portable: the timed mission failed in {tree}: {r.stderr.strip()[-500:]}")
    return json.loads(r.stdout)


def timing(against: str, rounds: int, repeats: int, tethers: list[str] = ()) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        old = Path(tmp) / "against"
        r = subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(old), against],
                           capture_output=True, text=True)
        if r.returncode != 0:
            print(f"bench_portable: --against {against!r} is not a commit of this repository", file=sys.stderr)
            raise SystemExit(2)
        try:
            rows: dict[str, list] = {"this": [], "against": [], **{f"this, {t} tether": [] for t in tethers}}
            for _ in range(rounds):  # alternate, so a change of the machine's load hits both alike
                rows["against"].append(_timed(old, Path(tmp) / "numba-against", repeats))
                rows["this"].append(_timed(ROOT, Path(tmp) / "numba-this", repeats))
                for t in tethers:
                    rows[f"this, {t} tether"].append(_timed(ROOT, Path(tmp) / "numba-this", repeats, t))
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(old)], capture_output=True)
    commit = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", against], capture_output=True,
                            text=True).stdout.strip()
    out = {"against": commit, "rounds": rounds, "repeats_per_round": repeats}
    for k, runs in rows.items():
        walls = [w for run in runs for w in run["walls"]]
        out[k] = {"median_s": statistics.median(walls), "min_s": min(walls), "max_s": max(walls),
                  "cqi_settled": runs[0]["cqi_settled"], "locked_pairs": runs[0]["locked_pairs"]}
    out["ratio_this_over_against"] = out["this"]["median_s"] / out["against"]["median_s"]
    for t in tethers:
        out[f"ratio_this_{t}_over_against"] = out[f"this, {t} tether"]["median_s"] / out["against"]["median_s"]
    return out


def portability() -> dict:
    sys.path.insert(0, str(ROOT / "tests"))
    from test_portable import MISSIONS

    from ocnet.sim.portable import fly_for_cpu

    t0 = time.perf_counter()
    host = fly_for_cpu(MISSIONS, "host")
    generic = fly_for_cpu(MISSIONS, "generic")
    return {"missions": {name: {"host": {k: host[name]["outcome"][k] for k in ("cqi_settled", "locked_pairs", "success")},
                                "trajectory_sha256": host[name]["trajectory_sha256"][:16],
                                "identical": host[name] == generic[name]} for name in MISSIONS},
            "identical": host == generic, "wall_s": time.perf_counter() - t0}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--against", default="93f99e7", help="the commit to time against (default 93f99e7)")
    ap.add_argument("--rounds", type=int, default=5, help="fresh processes of each tree, alternating (default 5)")
    ap.add_argument("--repeats", type=int, default=5, help="timed missions per process (default 5)")
    ap.add_argument("--skip-portability", action="store_true", help="time only")
    ap.add_argument("--tether", nargs="*", default=[], choices=("massless", "inertial", "discretised"),
                    help="also time this tree's mission on these tether models (the --against commit flies "
                         "its default)")
    args = ap.parse_args()
    for flag, v in (("--rounds", args.rounds), ("--repeats", args.repeats)):
        if not 1 <= v <= 100:
            print(f"bench_portable: {flag} {v} is out of range; allowed [1, 100]", file=sys.stderr)
            raise SystemExit(2)
    t0 = time.perf_counter()
    out = {"machine": {"platform": platform.platform(), "processor": platform.processor() or platform.machine(),
                       "cpus": os.cpu_count(), "python": platform.python_version()},
           "timing": timing(args.against, args.rounds, args.repeats, args.tether)}

    if not args.skip_portability:
        out["portability"] = portability()
    out["benchmark_wall_s"] = time.perf_counter() - t0
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
