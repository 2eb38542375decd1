"""The structure holds: imports point one way, problems/ and solvers/ import absolutely, each success
limit has one definition, and the IPOPT transcription reads the case study instead of copying it."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = {"ocnet": ROOT / "ocnet", "ocnet.problems": ROOT / "problems", "ocnet.solvers": ROOT / "solvers"}

# scenario/actions -> model -> sim -> metrics/outcome -> problems -> solvers -> cli/viz. metrics and
# outcome depend on nothing but the scenario, and the mission phases (sim) compute the outcome, so
# they sit beside the model, below sim. A module may import its own layer and the ones below.
LAYERS = [
    ("ocnet.errors", 0), ("ocnet.files", 0), ("ocnet.records", 0),
    ("ocnet.linalg", 0),  # CPU-independent matrix arithmetic on numpy, no ocnet import: sim and the controllers use it
    ("ocnet.runs", 1), ("ocnet.scenario", 1), ("ocnet.actions", 1), ("ocnet.sensing", 1), ("ocnet.controller", 1),
    ("ocnet.model.frames", 1),  # pure attitude arithmetic on numpy, no ocnet import: the sensors use it too
    ("ocnet.model", 2), ("ocnet.metrics", 2), ("ocnet.outcome", 2), ("ocnet.diagnosis", 2),
    ("ocnet.sim", 3),
    ("ocnet.problems", 4),
    ("ocnet.solvers", 5),
    ("ocnet.cli", 6), ("ocnet.viz", 6),
]


def rank(module: str) -> int | None:
    best = None
    for prefix, r in LAYERS:
        if module == prefix or module.startswith(prefix + "."):
            if best is None or len(prefix) > len(best[0]):
                best = (prefix, r)
    return None if best is None else best[1]


def modules():
    """(module name, path, is a package __init__) of every source file of the three packages."""
    for pkg, folder in PACKAGES.items():
        for path in sorted(folder.rglob("*.py")):
            rel = path.relative_to(folder).with_suffix("")
            parts = [p for p in rel.parts if p != "__init__"]
            yield ".".join([pkg, *parts]), path, path.name == "__init__.py"


def imports(module: str, path: Path, is_package: bool):
    """(line, imported module, is relative) of every import in the file, functions included."""
    package = module if is_package else module.rpartition(".")[0]
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            for a in node.names:
                yield node.lineno, a.name, False
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            names = [target] if node.module else [f"{target}.{a.name}" for a in node.names]
            for name in names:
                yield node.lineno, name, bool(node.level)


def test_every_module_has_a_layer():
    missing = [m for m, _, _ in modules() if m != "ocnet" and rank(m) is None]
    assert not missing, f"give these modules a layer in LAYERS: {missing}"


def test_no_import_runs_back_up_the_layers():
    backwards = []
    for module, path, is_package in modules():
        own = rank(module)
        if own is None:
            continue
        for line, target, _ in imports(module, path, is_package):
            r = rank(target)
            if target.startswith("ocnet") and r is not None and r > own:
                backwards.append(f"{path.relative_to(ROOT)}:{line}: {module} (layer {own}) imports {target} (layer {r})")
    assert not backwards, "\n".join(backwards)


def test_the_layer_check_catches_a_backward_import(tmp_path):
    bad = tmp_path / "system.py"
    bad.write_text("from ..sim import kernels\n\ndef f():\n    from ocnet.viz.figures import snapshots\n")
    found = [(t, rank(t)) for _, t, _ in imports("ocnet.model.system", bad, False)]
    assert found == [("ocnet.sim", 3), ("ocnet.viz.figures", 6)]


def test_problems_and_solvers_import_absolutely():
    relative = [f"{p.relative_to(ROOT)}:{line}" for m, p, pkg in modules() if m.split(".")[1:2] in (["problems"], ["solvers"])
                for line, _, rel in imports(m, p, pkg) if rel]
    assert not relative, f"use `from ocnet.… import …` here: {relative}"


def _definitions(tree: ast.AST, names: set[str]):
    """Places that give one of ``names`` a value: assignments, annotated fields, keyword arguments,
    and parameter defaults."""
    for node in ast.walk(tree):
        if isinstance(node, (ast.Assign, ast.AnnAssign)):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            for t in targets:
                if isinstance(t, (ast.Name, ast.Attribute)) and getattr(t, "id", getattr(t, "attr", None)) in names:
                    yield node.lineno
        elif isinstance(node, ast.keyword) and node.arg in names and isinstance(node.value, ast.Constant):
            yield node.value.lineno
        elif isinstance(node, ast.arguments):
            args = node.posonlyargs + node.args + node.kwonlyargs
            defaults = [None] * (len(node.posonlyargs + node.args) - len(node.defaults)) + node.defaults + node.kw_defaults
            for a, d in zip(args, defaults):
                if a.arg in names and d is not None:
                    yield d.lineno


def test_each_success_limit_is_defined_once():
    limits = {"max_settled_cqi", "min_locked_pairs", "dry_mass_kg"}
    where = {}
    for _, path, _ in modules():
        for line in _definitions(ast.parse(path.read_text(encoding="utf-8")), limits):
            where.setdefault(str(path.relative_to(ROOT)), []).append(line)
    assert list(where) == ["ocnet/scenario.py"] and len(where["ocnet/scenario.py"]) == 3, where


def test_the_ipopt_transcription_copies_no_part_of_the_case():
    """No bounds, fixed values, limits or propellant law of its own: it reads them from the case."""
    tree = ast.parse((ROOT / "solvers" / "ipopt.py").read_text(encoding="utf-8"))
    copied = {"lower", "upper", "fixed_m0_kg", "fixed_thrust_n", "dry_mass_kg", "max_settled_cqi",
              "min_locked_pairs", "reference_propellant_rate_kg_s", "names"}
    used = sorted({n.attr for n in ast.walk(tree) if isinstance(n, ast.Attribute) and n.attr in copied})
    assert not used, f"solvers/ipopt.py rewrites what the case study declares: {used}"


@pytest.mark.parametrize("dry", [2.0, 2.1])
def test_ipopt_follows_the_case_studys_dry_mass(dry):
    """Case 2's optimum sits on the dry-mass constraint, so moving the scenario's dry mass moves m₀ by
    as much: the transcription reads the case's constraint, not a copy."""
    from ocnet.problems.cases import case_study
    from ocnet.scenario import Scenario
    from ocnet.solvers.ipopt import IpoptOptions, ReducedProblem

    case = case_study(2, scenario=Scenario().with_changes(mu={"dry_mass_kg": dry}))
    res = ReducedProblem(case, IpoptOptions(capture_constraints="stand-ins")).solve()
    assert res.success
    rate = case.scenario.thrusters.propellant_rate_kg_s(8.9)
    held = rate * case.scenario.time_step_s  # one full-model step of propellant in hand
    assert res.x["m0_kg"] == pytest.approx(dry + res.fuel_per_mu_kg + held, abs=2e-6)


def _module_graph(sources) -> dict[str, set[str]]:
    """Module -> the ocnet modules it imports (at the top or inside a function), from ``sources``:
    (module name, path, is a package __init__)."""
    sources = list(sources)
    names = {m for m, _, _ in sources}
    graph: dict[str, set[str]] = {}
    for module, path, is_package in sources:
        package = module if is_package else module.rpartition(".")[0]
        edges = graph.setdefault(module, set())
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = package.split(".")[: len(package.split(".")) - (node.level - 1)] if node.level else []
                target = ".".join(base + ([node.module] if node.module else []))
                targets = [f"{target}.{a.name}" if f"{target}.{a.name}" in names else target for a in node.names]
            else:
                continue
            edges.update(t for t in targets if t in names and t != module)
    return graph


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """One import circle through each module that is on one (depth-first search)."""
    found, done = [], set()

    def visit(m: str, path: list[str]) -> None:
        if m in path:
            found.append(path[path.index(m):] + [m])
            return
        if m in done:
            return
        for n in sorted(graph.get(m, ())):
            visit(n, path + [m])
        done.add(m)

    for m in sorted(graph):
        visit(m, [])
    return found


def test_no_module_imports_itself_round_a_circle():
    """A circle — even through an import inside a function — means neither module can be understood,
    tested or moved without the other (the deployment cache, the MuJoCo twin and the mission once
    formed one)."""
    circles = _cycles(_module_graph(modules()))
    assert not circles, "\n".join(" -> ".join(c) for c in circles)


def test_the_circle_check_finds_a_circle_through_a_function_level_import(tmp_path):
    (tmp_path / "a.py").write_text("from .b import x\n")
    (tmp_path / "b.py").write_text("def f():\n    from . import c\n")
    (tmp_path / "c.py").write_text("import ocnet.sim.a\n")
    sources = [(f"ocnet.sim.{n}", tmp_path / f"{n}.py", False) for n in "abc"]
    assert _cycles(_module_graph(sources)) == [["ocnet.sim.a", "ocnet.sim.b", "ocnet.sim.c", "ocnet.sim.a"]]
