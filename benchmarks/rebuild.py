"""Rebuild every shipped artefact from a committed tree by its recorded command — or check one.

    python benchmarks/rebuild.py --list                       # the artefacts, their files and commands
    python benchmarks/rebuild.py                              # rebuild them all (resumable: run it again)
    python benchmarks/rebuild.py --only robust_case1 ppo_case1
    python benchmarks/rebuild.py --check robust_case1         # rebuild one, compare it with the shipped file

Each artefact is a list of steps — ocnet commands and the ``benchmarks/`` scripts that ship their
result, with their run folders under ``--runs`` (default ``runs/rebuild``) — and the files it ships
under ``problems/``. Every finished step is appended to ``--runs/rebuild.jsonl`` (its command, the
commit, the time); run the same command after a kill and finished steps are skipped, the step that
was running continues (``--resume`` where its command has one). A step of another commit is not
taken: a rebuild is from one committed tree, and the tree must be clean (``git status``). A step run
after an earlier artefact was written (the policies anchor on the robust plan) records its commit as
``SHA+rebuilt``: the commit plus shipped files this rebuild wrote, nothing else changed.

``--check NAME`` rebuilds the artefact with the shipped files set aside, compares what it wrote
with them (the decision, the weights or the fitted model — not the timings in a record), puts the
shipped files back and exits 0 when they agree, 1 when they do not.

Why a script and not make or snakemake: the steps are a handful of long, resumable commands whose
outputs are folders, not files with timestamps; what decides "stale" is the commit that made a step,
which make cannot see, and the comparison of ``--check`` is per artefact kind. Sixty lines of rules
and a JSON-lines log say it plainly and need nothing installed.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import time
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

ROOT = Path(__file__).resolve().parents[1]
PROBLEMS = ROOT / "problems"
OCNET = [sys.executable, "-m", "ocnet.cli"]
PY = [sys.executable]
RESUMABLE = ("solve", "train", "evaluate")  # ocnet commands whose --out folders continue with --resume


@dataclass(frozen=True)
class Artefact:
    """A shipped artefact: its files (relative to problems/), its steps, how to compare two builds."""

    name: str
    files: tuple[str, ...]
    steps: tuple[tuple[str, ...], ...]  # argv with {runs} for the run folder; "ocnet ..." or "python ..."
    compare: Callable[[Path, Path], list[str]]  # (shipped, rebuilt) -> differences (empty: the same)


def _toml_decision(shipped: Path, rebuilt: Path) -> list[str]:
    a, b = (tomllib.loads(p.read_text(encoding="utf-8")) for p in (shipped, rebuilt))
    a.pop("record", None)
    b.pop("record", None)
    return [] if a == b else [f"{shipped.name}: {a} != {b}"]


def _json_without_record(shipped: Path, rebuilt: Path) -> list[str]:
    a, b = (json.loads(p.read_text(encoding="utf-8")) for p in (shipped, rebuilt))
    if isinstance(a, dict) and "record" in a:  # the capture model: its heads and features, not its record
        a, b = ({k: v for k, v in d.items() if k != "record"} for d in (a, b))
        return [] if a == b else [f"{shipped.name}: the fitted model differs"]
    keep = ("command", "settings", "result")  # a policy's record: what made it and what its training found
    diffs = [k for k in keep if _strip_times(a.get(k)) != _strip_times(b.get(k))]
    return [f"{shipped.name}: {', '.join(diffs)} differ"] if diffs else []


def _strip_times(v):
    if isinstance(v, dict):
        return {k: _strip_times(x) for k, x in v.items() if not (k.endswith("_s") and "time" in k)}
    if isinstance(v, list):
        return [_strip_times(x) for x in v]
    return v


def _policy_weights(shipped: Path, rebuilt: Path) -> list[str]:
    from stable_baselines3 import PPO

    a, b = (PPO.load(p, device="cpu").policy.state_dict() for p in (shipped, rebuilt))
    same = a.keys() == b.keys() and all(bool((a[k] == b[k]).all()) for k in a)
    return [] if same else [f"{shipped.name}: the weights differ"]


def _compare_by_kind(shipped: Path, rebuilt: Path) -> list[str]:
    return {".toml": _toml_decision, ".json": _json_without_record, ".zip": _policy_weights}[shipped.suffix](
        shipped, rebuilt)


def _policy(name: str, train: tuple[str, ...], evaluate: tuple[str, ...]) -> Artefact:
    """A PPO policy: trained, evaluated on held-out seed 0, shipped with its record by ship_policy.py."""
    tr, ev = f"{{runs}}/{name}/train", f"{{runs}}/{name}/eval-seed0"
    return Artefact(name, (f"policies/{name}.zip", f"policies/{name}.json"), (
        ("ocnet", "train", *train, "--seed", "0", "--out", tr, "--json", "--no-progress"),
        ("ocnet", "evaluate", "--policy", f"{tr}/policy.zip", *evaluate, "--samples", "50", "--seed", "0",
         "--out", ev, "--json", "--no-progress"),
        ("python", "benchmarks/ship_policy.py", tr, ev, "--name", name),
    ), _compare_by_kind)


def _feedback_policy(name: str, train: tuple[str, ...]) -> Artefact:
    """A feedback policy: trained, flown beside the LQR on held-out seeds 0, 1, 2, shipped by ship_policy.py."""
    tr = f"{{runs}}/{name}/train"
    evals = [f"{{runs}}/{name}/eval-seed{s}" for s in (0, 1, 2)]
    return Artefact(name, (f"policies/{name}.zip", f"policies/{name}.json"), (
        ("ocnet", "train", "--feedback", *train, "--seed", "0", "--out", tr, "--json", "--no-progress"),
        *(("ocnet", "evaluate", "--controller", "lqr", f"policy:{tr}/policy.zip", *TABLE, "--samples", "50",
           "--seed", str(s), "--out", ev, "--json", "--no-progress", "--no-plot") for s, ev in enumerate(evals)),
        ("python", "benchmarks/ship_policy.py", tr, *evals, "--feedback", "--name", name),
    ), _compare_by_kind)


TABLE = ("--vary", "z,x,y,spin_x,spin_z")
ANCHORS = ("--expert-anchors", "robust,known_good", "--budget", "2000", "--expert-samples", "128")
ARTEFACTS: tuple[Artefact, ...] = (
    Artefact("robust_case1", ("scenarios/robust_case1.toml",), (
        ("ocnet", "solve", "--case", "1", "--robust", "--method", "bo", "--robust-flights", "21", "--seed", "0",
         "--workers", "2", "--out", "{runs}/robust_case1/solve", "--json", "--no-progress"),
        ("python", "benchmarks/rebuild.py", "--write-plan", "robust_case1", "{runs}/robust_case1/solve"),
    ), _compare_by_kind),
    Artefact("case1_optimum", ("scenarios/case1_optimum.toml",), (
        ("ocnet", "solve", "--case", "1", "--seed", "0", "--out", "{runs}/case1_optimum/solve", "--json",
         "--no-progress"),
        ("python", "benchmarks/rebuild.py", "--write-plan", "case1_optimum", "{runs}/case1_optimum/solve"),
    ), _compare_by_kind),
    Artefact("guidance_nominal", ("scenarios/guidance_nominal.toml",), (
        ("python", "benchmarks/ship_nominal.py", "--samples", "40", "--confirm", "100", "--write"),
    ), _compare_by_kind),
    Artefact("capture_model", ("models/capture_model.json",), (
        ("python", "benchmarks/ship_capture_model.py", "--samples", "3000", "--rounds", "3", "--seed", "0",
         "--data", "{runs}/capture_model/data", "--write"),
    ), _compare_by_kind),
    _policy("ppo_case1", ("--budget", "2000", "--expert-samples", "128"), ()),
    *(_policy(f"ppo_case{n}_table", ("--case", str(n), *TABLE, *ANCHORS), TABLE) for n in (1, 2, 3)),
    _feedback_policy("ppo_feedback", ("--budget", "384")),
)
HAND_WRITTEN = ("scenarios/default.toml", "scenarios/cold_gas.toml", "scenarios/known_good.toml",
                "scenarios/capture.toml", "scenarios/capture_cold_gas.toml")
"""Shipped inputs no command makes: the paper's scenario, it with cold-gas actuators, the hand-picked
known-good action, and the capture scenario (the closing chosen on held-out campaigns, RESULTS.md "The
closing phase") with and without cold-gas actuators."""
BY_NAME = {a.name: a for a in ARTEFACTS}


def refuse(message: str) -> None:
    print(f"rebuild: {message}", file=sys.stderr)
    raise SystemExit(2)


def clean_commit() -> str:
    sha = subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True, text=True)
    dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=ROOT, capture_output=True,
                           text=True)
    if sha.returncode != 0:
        refuse(f"{ROOT} is not a git checkout; a rebuild is made from a committed tree")
    if dirty.stdout.strip():
        refuse("the tree has uncommitted changes (git status); a rebuild is made from a committed tree")
    return sha.stdout.strip()


def argv_of(step: tuple[str, ...], runs: Path) -> list[str]:
    head, *rest = (a.replace("{runs}", str(runs)) for a in step)
    return (OCNET if head == "ocnet" else PY) + rest


def step_env() -> dict[str, str]:
    """The environment of a step: every shipped file named as one a rebuild writes, so a step run after
    another artefact was written records its commit as ``+rebuilt``, not ``+dirty`` (ocnet.runs)."""
    from ocnet.runs import REBUILT_ENV

    files = [f"problems/{f}" for a in ARTEFACTS for f in a.files]
    return {**os.environ, REBUILT_ENV: os.pathsep.join(files)}


def run_steps(art: Artefact, runs: Path, commit: str, log: Path) -> None:
    """The artefact's steps in order, each skipped when the log holds it finished on this commit."""
    from ocnet.files import append_jsonl, read_jsonl

    done = {(r.get("artefact"), r.get("step")) for r in read_jsonl(log) if r.get("commit") == commit}
    for i, step in enumerate(art.steps):
        if (art.name, i) in done:
            continue
        argv = argv_of(step, runs)
        out = argv[argv.index("--out") + 1] if "--out" in argv else None
        if step[0] == "ocnet" and step[1] in RESUMABLE and out and (Path(out) / "manifest.json").exists():
            argv.append("--resume")
        print(f"rebuild: {art.name} step {i + 1}/{len(art.steps)}: {' '.join(step)}", file=sys.stderr, flush=True)
        t0 = time.time()
        r = subprocess.run(argv, cwd=ROOT, stdout=subprocess.DEVNULL, env=step_env())
        if r.returncode != 0:
            print(f"rebuild: {art.name} step {i + 1} exited {r.returncode}: {' '.join(argv)}", file=sys.stderr)
            raise SystemExit(1)
        append_jsonl(log, {"artefact": art.name, "step": i, "command": " ".join(step), "commit": commit,
                           "wall_s": round(time.time() - t0, 1),
                           "finished_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())})


def write_plan(name: str, solve_run: Path) -> None:
    """Write a solve's verified answer as ``problems/scenarios/NAME.toml`` with its record."""
    import tomli_w

    from ocnet.runs import RunDir

    run = RunDir.read(solve_run, field="solve_run")
    res = run.read_json("result.json")
    if res.get("answer") != "verified" or not res.get("actions"):
        refuse(f"{solve_run}: the solve ended without a verified answer ({res.get('answer')!r}); nothing to ship")
    a, m = res["actions"], run.manifest
    decision = {"psi_deg": [float(x) for x in a["psi"]], "theta_deg": float(a["theta"]), "m0_kg": float(a["m0"]),
                "thrust_n": float(a["thrust"])}
    verified = res.get("verified") or {}
    record = {"command": "ocnet " + " ".join(m.get("argv", [])[1:]), "commit": m.get("git_commit"),
              "made_utc": m.get("created_utc"), "fuel_per_mu_kg": res.get("fuel_per_mu_kg"),
              "verified": {k: verified.get(k) for k in ("samples", "successes", "seed", "mean_fuel_per_mu_kg")
                           if k in verified}, "made_by": f"python benchmarks/rebuild.py --only {name}"}
    head = (f"# {name}: made by `python benchmarks/rebuild.py --only {name}` (its record below: the command, the\n"
            "# commit and the verification of the solve that found it).\n")
    path = PROBLEMS / "scenarios" / f"{name}.toml"
    path.write_text(head + tomli_w.dumps({"actions": decision, "record": record}), encoding="utf-8")


def check(art: Artefact, runs: Path, commit: str) -> int:
    """Rebuild ``art`` with its shipped files set aside; compare; put them back. A killed check
    continues where it stopped; a finished one clears its steps, so the next check rebuilds anew."""
    aside = runs / "shipped" / art.name
    aside.mkdir(parents=True, exist_ok=True)
    for f in art.files:
        if not (aside / Path(f).name).exists():  # a killed check's copy is the shipped file: keep it
            shutil.copy2(PROBLEMS / f, aside / Path(f).name)
    log = runs / f"{art.name}.jsonl"
    try:
        run_steps(art, runs, commit, log)
        diffs = [d for f in art.files for d in art.compare(aside / Path(f).name, PROBLEMS / f)]
        for f in art.files:
            shutil.copy2(PROBLEMS / f, aside / (Path(f).name + ".rebuilt"))
    finally:
        for f in art.files:
            shutil.copy2(aside / Path(f).name, PROBLEMS / f)
    log.unlink()
    shutil.rmtree(runs / art.name, ignore_errors=True)
    for f in art.files:
        (aside / Path(f).name).unlink()
    print(json.dumps({"artefact": art.name, "commit": commit, "same": not diffs, "differences": diffs,
                      "rebuilt_copies": str(aside)}))
    return 0 if not diffs else 1


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--list", action="store_true", help="list the artefacts, their files and steps")
    ap.add_argument("--only", nargs="+", metavar="NAME", help="rebuild these artefacts only (default all)")
    ap.add_argument("--check", metavar="NAME", help="rebuild one artefact and compare it with the shipped files")
    ap.add_argument("--runs", type=Path, default=ROOT / "runs" / "rebuild", help="where the steps' runs go")
    ap.add_argument("--write-plan", nargs=2, metavar=("NAME", "SOLVE_RUN"), help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.write_plan:
        name, run = args.write_plan
        if name not in ("robust_case1", "case1_optimum"):
            refuse(f"--write-plan {name!r}: not a plan artefact")
        write_plan(name, Path(run))
        return 0
    if args.list:
        for a in ARTEFACTS:
            print(json.dumps({"name": a.name, "files": [f"problems/{f}" for f in a.files],
                              "steps": [" ".join(s) for s in a.steps]}))
        return 0
    names = [args.check] if args.check else (args.only or list(BY_NAME))
    unknown = [n for n in names if n not in BY_NAME]
    if unknown:
        refuse(f"{'--check' if args.check else '--only'} {' '.join(unknown)}: unknown; allowed {', '.join(BY_NAME)}")
    commit = clean_commit()
    args.runs.mkdir(parents=True, exist_ok=True)
    if args.check:
        return check(BY_NAME[args.check], args.runs / "check", commit)
    for n in names:
        run_steps(BY_NAME[n], args.runs, commit, args.runs / "rebuild.jsonl")
    print(json.dumps({"rebuilt": names, "commit": commit, "runs": str(args.runs)}))
    return 0


if __name__ == "__main__":
    from ocnet.errors import refusals

    with refusals("rebuild"):
        raise SystemExit(main())
