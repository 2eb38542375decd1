"""NLPs compiled once and kept on disk (ocnet.solvers.compiled): the same answers to the bit, a second
build served from the cache, a damaged entry compiled again rather than loaded, and refusals."""

from __future__ import annotations

import json

import numpy as np
import pytest

ca = pytest.importorskip("casadi")

from ocnet.errors import OcnetInputError  # noqa: E402
from ocnet.solvers import compiled  # noqa: E402
from ocnet.solvers.compiled import compiled_nlpsol  # noqa: E402

OPTS = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes", "ipopt.hessian_approximation": "limited-memory"}


def rosenbrock(scale: float = 100.0):
    """A parametric Rosenbrock valley with one inequality: enough iterations that an evaluation which
    differed in one bit would move the iterates."""
    x = ca.MX.sym("x", 2)
    p = ca.MX.sym("p")
    nlp = {"x": x, "p": p, "f": (1 - x[0]) ** 2 + scale * (x[1] - x[0] ** 2) ** 2, "g": x[0] ** 2 + x[1] ** 2 - p}
    return ca.nlpsol("demo", "ipopt", nlp, OPTS)


def solve(solver):
    sol = solver(x0=[-1.2, 1.0], p=1.5, lbg=-np.inf, ubg=0.0)
    return np.asarray(sol["x"]).ravel(), float(sol["f"]), solver.stats()["iter_count"]


needs_cc = pytest.mark.skipif(compiled.c_compiler() is None, reason="no C compiler on the PATH")


@needs_cc
def test_a_compiled_nlp_gives_the_same_iterates_to_the_bit_and_is_served_from_the_cache(tmp_path):
    symbolic = rosenbrock()
    x0, f0, it0 = solve(symbolic)
    first, info = compiled_nlpsol(symbolic, "demo", OPTS, "O1", directory=tmp_path)
    assert info["compiled"] and info["cache"] == "compiled"
    x1, f1, it1 = solve(first)
    assert x1.tobytes() == x0.tobytes() and f1 == f0 and it1 == it0 and it0 > 10
    again, info2 = compiled_nlpsol(rosenbrock(), "demo", OPTS, "O1", directory=tmp_path)
    assert info2["cache"] == "hit" and info2["key"] == info["key"]
    assert solve(again)[0].tobytes() == x0.tobytes()
    # another problem is another entry
    _, other = compiled_nlpsol(rosenbrock(50.0), "demo", OPTS, "O1", directory=tmp_path)
    assert other["key"] != info["key"] and other["cache"] == "compiled"
    assert len(list(tmp_path.glob("*.so"))) == 2


@needs_cc
@pytest.mark.parametrize("damage", ["library", "record-garbage", "record-other-key", "record-missing"])
def test_a_damaged_entry_is_compiled_again_never_loaded(tmp_path, damage):
    symbolic = rosenbrock()
    _, info = compiled_nlpsol(symbolic, "demo", OPTS, "O0", directory=tmp_path)
    so, record = tmp_path / f"{info['key']}.so", tmp_path / f"{info['key']}.json"
    def replace(path, data: bytes) -> None:  # a new file in its place: this process keeps the library it loaded
        tmp = path.with_suffix(".tmp")
        tmp.write_bytes(data)
        tmp.replace(path)

    if damage == "library":
        data = bytearray(so.read_bytes())
        data[len(data) // 2] ^= 0xFF
        replace(so, bytes(data))
    elif damage == "record-garbage":
        replace(record, b"\x00{not json")
    elif damage == "record-other-key":
        meta = json.loads(record.read_text())
        meta["key"] = "0" * 32
        replace(record, json.dumps(meta).encode())
    else:
        record.unlink()
    solver, again = compiled_nlpsol(rosenbrock(), "demo", OPTS, "O0", directory=tmp_path)
    assert again["cache"] == "compiled"  # a miss: compiled anew, not served
    assert solve(solver)[0].tobytes() == solve(symbolic)[0].tobytes()
    assert compiled._load_entry(tmp_path, info["key"]) == so  # the entry is whole again


def test_without_a_compiler_auto_solves_uncompiled_and_an_explicit_level_is_refused(monkeypatch, tmp_path):
    monkeypatch.setattr(compiled, "c_compiler", lambda: None)
    symbolic = rosenbrock()
    solver, info = compiled_nlpsol(symbolic, "demo", OPTS, "auto", directory=tmp_path)
    assert solver is symbolic and not info["compiled"] and info["cache"] == "no C compiler"
    with pytest.raises(OcnetInputError, match="compile.*needs a C compiler"):
        compiled_nlpsol(symbolic, "demo", OPTS, "O1", directory=tmp_path)
    with pytest.raises(OcnetInputError, match="'O3' is not allowed"):
        compiled.check_level("O3")
    assert not list(tmp_path.iterdir())


@needs_cc
def test_the_case_studys_nlp_compiled_gives_the_uncompiled_answer_to_the_bit():
    """Case 1 on the reduced model, compiled (the default) and on CasADi's virtual machine: every start's
    fuel, the answer and the iteration count agree exactly."""
    from ocnet.problems.cases import case_study
    from ocnet.solvers.ipopt import IpoptOptions, ReducedProblem

    fast = ReducedProblem(case_study(1), IpoptOptions())
    assert fast.compile_info["compiled"]
    plain = ReducedProblem(case_study(1), IpoptOptions(compile="off"))
    assert not plain.compile_info["compiled"]
    a, b = fast.solve(), plain.solve()
    assert a.success and a.x == b.x and a.iterations == b.iterations
    assert [s["fuel_per_mu_kg"] for s in a.starts] == [s["fuel_per_mu_kg"] for s in b.starts]
    assert IpoptOptions(compile="O0").settings() == IpoptOptions().settings()  # speed only: not a run setting
