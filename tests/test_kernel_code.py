"""What the fast integrator's hot loops compile to: no reference counting inside them.

numba counts references to arrays with atomic increments and decrements (``NRT_incref`` /
``NRT_decref``) and prunes the pairs it can prove redundant. A helper inlined at numba's IR level
(``inline="always"``) that branches and passes its arrays on to another helper inside the branch
leaves such a pair around every call: inside the thread loop, an atomic pair per taut thread, which
made every mission 1.35x slower while changing no bit (BENCHMARKS.md, "The speed guard"). The loops
are compiled afresh in a subprocess (numba's on-disk cache holds no assembly) and their code read.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

_PROBE = textwrap.dedent("""
    import json, sys
    import numpy as np
    from numba import njit
    from ocnet.sim import physics, xpbd

    # the form that cost 35 %: an IR-inlined helper that branches and hands its arrays on
    @njit(inline="always")
    def branching_helper(pos, prev, inv_mass, a, b, rest, l, ex, ey, ez, gamma, inv_den):
        dl = xpbd.taut_correction(pos, prev, a, b, rest, l, ex, ey, ez, gamma, inv_den)
        if dl < 0.0:
            physics.shift_pair(pos, a, b, inv_mass[a] * dl, inv_mass[b] * dl, ex, ey, ez)

    @njit
    def loop_through_helper(pos, prev, inv_mass, ti, tj, l0, gamma, inv_den):
        for e in range(ti.shape[0]):
            a = ti[e]
            b = tj[e]
            taut, l, ex, ey, ez = physics.taut_thread(pos, a, b, l0[e])
            if taut:
                branching_helper(pos, prev, inv_mass, a, b, l0[e], l, ex, ey, ez, gamma[e], inv_den[e])

    pos = np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [2.0, 2.0, 0.0]])
    prev = pos.copy()
    inv_mass = np.ones(3)
    ti = np.array([0, 1], np.uint64)
    tj = np.array([1, 2], np.uint64)
    ones = np.ones(2)
    st = np.zeros(32)
    p = np.zeros(64)
    xpbd.solve_threads(pos, prev, inv_mass, ti, tj, ones, ones, ones)
    xpbd.solve_chain(pos, prev, inv_mass, st, p, 0, 1, 1.0, 1.0, 1.0, 1.0)
    loop_through_helper(pos, prev, inv_mass, ti, tj, ones, ones, ones)
    out = {}
    for f in (xpbd.solve_threads, xpbd.solve_chain, loop_through_helper):
        asm = f.inspect_asm(f.signatures[0]).split(".Lfunc_end0")[0]  # the function, not its wrappers
        out[f.__name__] = asm.count("NRT_incref") + asm.count("NRT_decref")
    print(json.dumps(out))
""")


def test_the_thread_and_tether_loops_compile_without_reference_counting(tmp_path):
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    res = subprocess.run([sys.executable, "-c", _PROBE], env=env, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-2000:]
    counts = json.loads(res.stdout.strip().splitlines()[-1])
    assert counts["solve_threads"] == 0
    assert counts["solve_chain"] == 0
    # the control: the same loop written through the branching helper does count references, so the
    # reading of the code would see the regression if it came back
    assert counts["loop_through_helper"] > 0
