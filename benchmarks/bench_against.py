"""The speed guard: this tree's missions against another commit's, in alternating fresh processes on one
core. Prints one JSON object.

Each round starts one fresh process per tree (this working tree, uncommitted changes included, and
``REV`` exported by ``git archive`` into a cache folder), alternating which goes first; each process is
pinned to one CPU, loads its kernels (numba's cache, warmed before the first round), flies every
mission once untimed and then ``--repeats`` times timed. The figure per tree and mission is the
median over all its timed flights; the ratio is this tree's median over ``REV``'s, with the spread of
the per-round ratios (min, max) beside it, so a change that only moves the noise is seen as such.

The missions are flown with the tether model named explicitly, so both trees fly the same physics
whatever their defaults:

* ``default``: the user's default mission (``ocnet simulate`` with no flags: the paper's tether, the
  known-good action psi (60, 90, -90, -60) deg, theta 40 deg);
* ``massless``: the massless tether with psi (60, 80, -80, -60) deg, theta 45 deg (the mission of the
  speed history in BENCHMARKS.md, the massless line's known-good action).

    python benchmarks/bench_against.py --against 4f8fb62            # 5 rounds, about 2 minutes
    python benchmarks/bench_against.py --against HEAD --rounds 9    # an uncommitted change's cost

``--integrators fast reference`` times the explicit reference too, and reports each tree's reference
time over its fast integrator's (the speed-up the fast integrator is for).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

MISSIONS = {
    "default": ("discretised", [60.0, 90.0, -90.0, -60.0], 40.0),
    "massless": ("massless", [60.0, 80.0, -80.0, -60.0], 45.0),
}

# Run in the fresh process, with the tree's root first on sys.path. Only names that every commit since
# the discretised tether has (Scenario.with_changes, Actions, simulate, ensure_compiled) are used.
_CHILD = r"""
import json, os, sys, time
root, cpu, repeats = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
jobs = [j.split(":") for j in sys.argv[4:]]  # integrator:mission
os.sched_setaffinity(0, {cpu})
sys.path.insert(0, root)
import ocnet
ocnet.__path__.append(root)  # ocnet.problems / ocnet.solvers from this tree, not the installed one
from ocnet.actions import Actions
from ocnet.scenario import Scenario
from ocnet.sim.mission import ensure_compiled, simulate
missions = json.loads(os.environ["OCNET_BENCH_MISSIONS"])
ensure_compiled()
def job(integrator, name):
    tether, psi, theta = missions[name]
    sc = Scenario().with_changes(tether={"mass_model": tether}, mission={"integrator": integrator})
    return sc, Actions(psi_deg=psi, theta_deg=theta, m0_kg=2.5, thrust_n=8.9)
simulate(*job(*jobs[0]))  # untimed: whatever the first mission of a process compiles lazily
runs = {}
for integrator, name in jobs:
    sc, a = job(integrator, name)
    walls = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        o = simulate(sc, a)
        walls.append(time.perf_counter() - t0)
    runs[integrator + ":" + name] = {"walls_s": walls, "success": bool(o.success),
                                     "cqi_settled": float(o.cqi_settled), "burn_time_s": float(o.burn_time_s)}
print(json.dumps({"file": ocnet.__file__, "runs": runs}))
"""


def export_tree(rev: str) -> tuple[str, Path]:
    """``REV``'s tree, exported once into a cache folder (its numba cache then lives there too)."""
    r = subprocess.run(["git", "rev-parse", "--verify", "--quiet", f"{rev}^{{commit}}"], cwd=ROOT,
                       capture_output=True, text=True)
    if r.returncode != 0:
        print(f"bench_against: --against {rev!r} is not a commit of this repository", file=sys.stderr)
        raise SystemExit(2)
    sha = r.stdout.strip()
    base = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "ocnet" / "bench-trees"
    dest = base / sha
    if not (dest / "ocnet" / "__init__.py").exists():
        base.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(dir=base))
        with tempfile.TemporaryFile() as f:
            subprocess.run(["git", "archive", sha], cwd=ROOT, check=True, stdout=f)
            f.seek(0)
            with tarfile.open(fileobj=f) as tar:
                tar.extractall(tmp, filter="data")
        tmp.rename(dest)
    return sha, dest


def fly(tree: Path, cpu: int, repeats: int, jobs: list[str]) -> dict:
    env = {**os.environ, "OCNET_BENCH_MISSIONS": json.dumps(MISSIONS), "NUMBA_NUM_THREADS": "1",
           "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    res = subprocess.run([sys.executable, "-c", _CHILD, str(tree), str(cpu), str(repeats), *jobs],
                         cwd=tree, env=env, capture_output=True, text=True)
    if res.returncode != 0:
        raise SystemExit(f"bench_against: the mission process in {tree} failed:\n{res.stderr[-2000:]}")
    out = json.loads(res.stdout.strip().splitlines()[-1])
    if Path(out["file"]).resolve().parent != (tree / "ocnet").resolve():
        raise SystemExit(f"bench_against: {tree} imported ocnet from {out['file']}")
    return out["runs"]


def compare(against: str, *, rounds: int = 5, repeats: int = 1, cpu: int = 0,
            integrators: tuple[str, ...] = ("fast",), missions: tuple[str, ...] = tuple(MISSIONS)) -> dict:
    """This working tree's missions against ``against``'s: medians, ratios and their per-round spread
    (the module docstring says how)."""
    sha, other = export_tree(against)
    head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True, text=True).stdout.strip()
    dirty = bool(subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=ROOT,
                                capture_output=True, text=True).stdout.strip())
    jobs = [f"{i}:{m}" for i in integrators for m in missions]
    trees = {"this": ROOT, "against": other}
    for tree in trees.values():  # numba's cache warmed in each tree, untimed
        fly(tree, cpu, 1, jobs[:1])
    walls: dict[str, dict[str, list[float]]] = {k: {j: [] for j in jobs} for k in trees}
    per_round: dict[str, list[float]] = {j: [] for j in jobs}
    checks: dict[str, dict] = {}
    for r in range(rounds):
        order = ["this", "against"] if r % 2 == 0 else ["against", "this"]
        medians: dict[str, dict[str, float]] = {}
        for who in order:
            runs = fly(trees[who], cpu, repeats, jobs)
            medians[who] = {}
            for j, run in runs.items():
                walls[who][j].extend(run["walls_s"])
                medians[who][j] = statistics.median(run["walls_s"])
                checks.setdefault(who, {})[j] = {k: run[k] for k in ("success", "cqi_settled", "burn_time_s")}
        for j in jobs:
            per_round[j].append(medians["this"][j] / medians["against"][j])
    table = {}
    for j in jobs:
        integrator, m = j.split(":")
        this_med, other_med = statistics.median(walls["this"][j]), statistics.median(walls["against"][j])
        table[j] = {
            "integrator": integrator, "mission": m,
            "tether": MISSIONS[m][0], "psi_deg": MISSIONS[m][1], "theta_deg": MISSIONS[m][2],
            "this_median_s": this_med, "against_median_s": other_med, "ratio": this_med / other_med,
            "round_ratio_min": min(per_round[j]), "round_ratio_max": max(per_round[j]),
            "this_walls_s": walls["this"][j], "against_walls_s": walls["against"][j],
            "same_outcome": checks["this"][j] == checks["against"][j],
            "outcome": checks["this"][j],
        }
    out = {
        "this": {"head": head, "uncommitted_changes": dirty}, "against": {"rev": against, "commit": sha},
        "rounds": rounds, "repeats": repeats, "cpu": cpu,
        "machine": {"platform": platform.platform(), "processor": platform.processor() or platform.machine(),
                    "cpus": os.cpu_count(), "python": platform.python_version()},
        "missions": table,
    }
    if {"fast", "reference"} <= set(integrators):
        out["reference_over_fast"] = {
            who: {m: statistics.median(walls[who][f"reference:{m}"]) / statistics.median(walls[who][f"fast:{m}"])
                  for m in missions} for who in trees}
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--against", required=True, metavar="REV", help="the commit to compare with (any git revision)")
    ap.add_argument("--rounds", type=int, default=5, help="fresh processes per tree, alternating (default 5)")
    ap.add_argument("--repeats", type=int, default=1, help="timed flights per mission in each process (default 1)")
    ap.add_argument("--cpu", type=int, default=0, help="the CPU both trees are pinned to (default 0)")
    ap.add_argument("--integrators", nargs="+", choices=("fast", "reference"), default=["fast"],
                    help="the integrators to time (default fast; with both, the reference's time over the "
                         "fast integrator's is reported for each tree)")
    ap.add_argument("--missions", nargs="+", choices=sorted(MISSIONS), default=list(MISSIONS),
                    help="which missions to fly (default all)")
    args = ap.parse_args()
    for flag, v in (("--rounds", args.rounds), ("--repeats", args.repeats)):
        if not 1 <= v <= 100:
            print(f"bench_against: {flag} {v} is out of range; allowed [1, 100]", file=sys.stderr)
            raise SystemExit(2)
    if not 0 <= args.cpu < (os.cpu_count() or 1):
        print(f"bench_against: --cpu {args.cpu} is out of range; allowed [0, {(os.cpu_count() or 1) - 1}]",
              file=sys.stderr)
        raise SystemExit(2)
    out = compare(args.against, rounds=args.rounds, repeats=args.repeats, cpu=args.cpu,
                  integrators=tuple(args.integrators), missions=tuple(args.missions))
    print(json.dumps({"command": "python benchmarks/bench_against.py " + " ".join(sys.argv[1:]), **out}, indent=2))


if __name__ == "__main__":
    main()
