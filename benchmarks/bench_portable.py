"""Portable kernels: the missions' bits on this CPU's target against the generic x86-64 target's, and
the fast missions' wall time against an earlier commit's, measured in the same run. Prints one JSON
object.

* ``portability``: the missions of ``tests/test_portable.py`` flown in subprocesses compiled for this
  CPU (``host``) and for ``generic``; ``identical`` when every outcome field and trajectory digest agree.
* ``timing``: the speed guard's comparison (:mod:`bench_against`: alternating fresh processes on one
  core, both tether models named explicitly) against ``--against``.

    python benchmarks/bench_portable.py                      # against 93f99e7, the last fast-math kernels
    python benchmarks/bench_portable.py --against HEAD~1 --rounds 3 --skip-portability
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_against import compare  # noqa: E402

def portability() -> dict:
    sys.path.insert(0, str(ROOT / "tests"))
    from test_portable import MISSIONS

    from ocnet.solvers.portable import fly_for_cpu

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
    ap.add_argument("--repeats", type=int, default=1, help="timed missions per process (default 1)")
    ap.add_argument("--skip-portability", action="store_true", help="time only")
    args = ap.parse_args()
    for flag, v in (("--rounds", args.rounds), ("--repeats", args.repeats)):
        if not 1 <= v <= 100:
            print(f"bench_portable: {flag} {v} is out of range; allowed [1, 100]", file=sys.stderr)
            raise SystemExit(2)
    t0 = time.perf_counter()
    out = {"machine": {"platform": platform.platform(), "processor": platform.processor() or platform.machine(),
                       "cpus": os.cpu_count(), "python": platform.python_version()},
           "timing": compare(args.against, rounds=args.rounds, repeats=args.repeats)}

    if not args.skip_portability:
        out["portability"] = portability()
    out["benchmark_wall_s"] = time.perf_counter() - t0
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
