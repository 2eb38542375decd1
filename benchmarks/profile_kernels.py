"""Where a step of the fast integrator spends its time, phase by phase: a sampling profile of the
compiled kernels under Linux ``perf``. Prints one JSON object.

Each phase of the default mission (deployment, burn, capture) is flown in a child process under
``perf record -e cpu-clock`` (a software clock, so it works in a VM without hardware counters); the
child compiles the kernels afresh with ``NUMBA_DEBUGINFO=1`` into an empty numba cache and writes the
address range of every compiled function, read from the object code numba keeps. The samples taken
while the phase flies are attributed to those functions. With debug information LLVM keeps
``solve_threads`` out of line (it inlines it into ``advance_fast`` otherwise), so the thread pass shows
as its own entry; the helpers of :mod:`ocnet.sim.physics` are inlined into their callers and counted
there.

    python benchmarks/profile_kernels.py                 # all three phases, about a minute
    python benchmarks/profile_kernels.py --phases capture

Needs ``perf`` (Debian: ``apt-get install linux-perf``) and ``readelf``.
"""

from __future__ import annotations

import argparse
import collections
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

PHASES = ("deploy", "burn", "capture")


def child(phase: str, out: Path) -> None:
    """Fly the default mission up to ``phase``, then ``phase`` itself between two recorded times."""
    os.sched_setaffinity(0, {0})
    from numba.core.registry import CPUDispatcher

    from ocnet import Actions, Scenario
    from ocnet.sim import physics, xpbd
    from ocnet.sim.stepper import Stepper

    sc = Scenario()
    actions = Actions(psi_deg=[60, 90, -90, -60], theta_deg=40, m0_kg=2.5, thrust_n=8.9)
    st = Stepper.holding(sc, actions)
    dt = st.model.dt
    flags = {"deploy": dict(burning=False, closing=False, tether_locked=False, stop=False),
             "burn": dict(burning=True, closing=False, tether_locked=False, stop=True),
             "capture": dict(burning=False, closing=True, tether_locked=True, stop=False)}
    steps = {"deploy": int(round(sc.thrusters.ignition_time_s / dt)),
             "burn": int(round(sc.thrusters.closing_cap_s / dt)),
             "capture": int(round(sc.mission.capture_duration_s / dt))}
    warm = st.s.copy()
    st.advance(2, **flags["deploy"])  # compiles the kernel
    st.s = warm
    functions = []
    with tempfile.TemporaryDirectory() as tmp:
        for module in (xpbd, physics):
            for name in dir(module):
                d = getattr(module, name)
                if not isinstance(d, CPUDispatcher):
                    continue
                for ov in d.overloads.values():
                    obj = Path(tmp) / f"{len(functions)}.o"
                    try:
                        obj.write_bytes(ov.library._get_compiled_object())
                    except Exception:  # noqa: BLE001 - a library without object code holds nothing to map
                        continue
                    table = subprocess.run(["readelf", "-sW", str(obj)], capture_output=True, text=True).stdout
                    syms = [(int(f[1], 16), int(f[2]), f[7]) for f in (line.split() for line in table.splitlines())
                            if len(f) >= 8 and f[3] == "FUNC" and f[6] != "UND"]
                    own = [s0 for s0, _, n in syms if n == ov.fndesc.llvm_func_name]
                    if own:
                        base = ov.library.get_pointer_to_function(ov.fndesc.llvm_func_name) - own[0]
                        functions += [(base + s0, size, n) for s0, size, n in syms]
    for earlier in PHASES[: PHASES.index(phase)]:
        st.advance(steps[earlier], **flags[earlier])
    t0 = time.monotonic()
    st.advance(steps[phase], **flags[phase])
    t1 = time.monotonic()
    out.write_text(json.dumps({"functions": functions, "start": t0, "end": t1,
                               "steps": int(steps[phase]) if phase != "burn" else None}))


def short(symbol: str) -> str:
    """``ocnet.sim.xpbd.solve_threads`` from numba's mangled name."""
    m = re.match(r"(?:cfunc\.)?_ZN(?:7cpython)?((?:\d+[A-Za-z_]\w*?)+?)B\d", symbol)
    if not m:
        return symbol
    parts, rest = [], m.group(1)
    while rest:
        n = re.match(r"\d+", rest).group(0)
        parts.append(rest[len(n): len(n) + int(n)])
        rest = rest[len(n) + int(n):]
    return ".".join(parts)


def profile(phase: str, frequency: int) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        data, info = Path(tmp) / "perf.data", Path(tmp) / "info.json"
        env = {**os.environ, "NUMBA_DEBUGINFO": "1", "NUMBA_CACHE_DIR": str(Path(tmp) / "numba")}
        subprocess.run(["perf", "record", "-q", "-k", "CLOCK_MONOTONIC", "-e", "cpu-clock", "-F", str(frequency),
                        "-o", str(data), sys.executable, __file__, "--child", phase, str(info)],
                       env=env, check=True, capture_output=True)
        meta = json.loads(info.read_text())
        script = subprocess.run(["perf", "script", "-i", str(data), "-F", "time,ip"], capture_output=True,
                                text=True, check=True).stdout
    functions = sorted(meta["functions"])
    starts = [f[0] for f in functions]
    import bisect

    shares: collections.Counter = collections.Counter()
    total = 0
    for line in script.splitlines():
        t, _, ip = line.partition(":")
        if not meta["start"] <= float(t) <= meta["end"]:
            continue
        ip = int(ip.strip(), 16)
        total += 1
        k = bisect.bisect_right(starts, ip) - 1
        if k >= 0 and ip < functions[k][0] + functions[k][1]:
            shares[short(functions[k][2])] += 1
        else:
            shares["(outside the kernels)"] += 1
    wall = meta["end"] - meta["start"]
    return {"wall_s": wall, "samples": total,
            "share": {name: round(c / max(total, 1), 4) for name, c in shares.most_common()}}


def main() -> None:
    if len(sys.argv) == 4 and sys.argv[1] == "--child":
        child(sys.argv[2], Path(sys.argv[3]))
        return
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--phases", nargs="+", choices=PHASES, default=list(PHASES), help="phases to profile (default all)")
    ap.add_argument("--frequency", type=int, default=20000, help="samples per second (default 20000)")
    args = ap.parse_args()
    for tool in ("perf", "readelf"):
        if shutil.which(tool) is None:
            raise SystemExit(f"profile_kernels: needs {tool!r} on the PATH (Debian: apt-get install linux-perf binutils)")
    print(json.dumps({"command": "python benchmarks/profile_kernels.py " + " ".join(sys.argv[1:]),
                      "phases": {p: profile(p, args.frequency) for p in args.phases}}, indent=2))


if __name__ == "__main__":
    main()
