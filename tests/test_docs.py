"""The documentation site builds with warnings as errors, executing every tutorial once (their fast
modes) — so a tutorial that raises, a broken cross-reference or a missing figure fails here — and
holds what it promises: each tutorial's output and figures, every public name in the reference,
every command and flag in its how-to page."""

from __future__ import annotations

import argparse
import importlib
import inspect
import math
import os
import re
import shutil
import subprocess
import sys
from html.parser import HTMLParser
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

# what each tutorial must print (its page shows the output) and the files it must write
TUTORIALS = {
    "01_simulate_capture": (["success                  yes"], ["snapshots.png", "cqi.png", "mu_tracks.png"]),
    "02_bayesian_optimisation": (["verified: success True"], ["fast/convergence.png"]),
    "03_reduced_order_ipopt": (["IPOPT: Solve_Succeeded"], ["approach_case3.png"]),
    "04_case3_pipeline": (["verified: success True", "F = 5.0"], ["fast/bo/convergence.png"]),
    "05_distill_ppo": (["cloned", "policy inference"], ["fast/train/policy.zip", "fast/evaluate/result.json"]),
    # the LQR's single mission is not asserted: the capture is chaotic, and a change of the closed loop's
    # arithmetic (the controllers' portable linear algebra of ocnet.linalg, say) re-rolls it
    "06_closed_loop": (["LQR       success", "open loop success False", "captures, mean fuel"], ["lqr_mu_tracks.png"]),
    "07_capture_aware_planning": (["Case 1, learned  ", "robust Case 1 plan (2 targets)", "on 4 held-out targets",
                                   "robust BO (3 targets per evaluation): 6 evaluations"],
                                  ["robust-bo-fast/bo/evaluations.jsonl", "reliability.png"]),
    # captures are not asserted (see 06)
    "08_feedback_policy": (["DAgger round 1 flown by the student", "learnt gains within", "this run's policy ",
                            "captures, mean fuel"], ["gains.png", "train-fast/policy.zip", "train-fast/cloned.zip"]),
    # captures are not asserted (see 06)
    "09_trajectory_optimisation": (["IPOPT: Solve_Succeeded", "reduced model: closes at", "guidance nominal mpc"],
                                   ["plan.png", "campaign-case4-2/evaluations.jsonl"]),
    # the three flights' verdicts are not asserted (see 06); tests/test_diagnosis.py asserts this mission's
    "10_closing_phase": (["the paper's closing:", "the winch braked at 5 N:", "the brake paid out",
                          "capture.toml and the wrap manoeuvre"], ["closing.png"]),
}


SOURCES = ("docs", "examples", "BENCHMARKS.md", "RESULTS.md")
"""The site's sources: docs/ and what it takes in by relative path (the tutorials, two included pages)."""
OUTPUTS = {"docs": {"_build", "generated", "gallery", "sg_execution_times.rst"}, "examples": {"output"}}
"""What earlier builds or tutorial runs may have left in the sources: not copied."""


def _files(paths) -> dict[str, tuple[int, int]]:
    """Every file under ``paths`` (relative to the checkout), with its size and modification time."""
    out = {}
    for name in paths:
        root = ROOT / name
        for f in [root] if root.is_file() else sorted(root.rglob("*")):
            if f.is_file() or f.is_symlink():
                st = f.lstat()
                out[str(f.relative_to(ROOT))] = (st.st_size, st.st_mtime_ns)
    return out


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    """The site built from a copy of its sources in a temporary folder: the build (generated pages, the
    gallery, its execution times, the tutorials' outputs) writes nothing into the checkout."""
    out = tmp_path_factory.mktemp("site")
    src = out / "src"
    for name in SOURCES:
        if (ROOT / name).is_dir():
            skip = OUTPUTS.get(name, set())
            shutil.copytree(ROOT / name, src / name, ignore=lambda d, names, top=str(ROOT / name), skip=skip:
                            [n for n in names if n == "__pycache__" or (d == top and n in skip)])
        else:
            shutil.copy2(ROOT / name, src / name)
    before = _files(SOURCES)
    env = {**os.environ, "OCNET_DOCS_TUTORIAL_OUT": str(out / "tutorials")}
    r = subprocess.run([sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b", "html", "docs",
                        str(out / "html")], cwd=src, env=env, capture_output=True, text=True, timeout=1500)
    assert r.returncode == 0, (r.stdout + r.stderr)[-4000:]
    after = _files(SOURCES)
    changed = sorted(k for k in before.keys() | after.keys() if before.get(k) != after.get(k))
    assert not changed, f"the build wrote into the checkout: {changed[:10]}"
    return out


def _text(html: Path) -> str:
    import html as html_lib

    return html_lib.unescape(re.sub(r"<[^>]+>", "", html.read_text(encoding="utf-8")))


def test_every_tutorial_ran_and_its_page_shows_its_output_and_figures(site):
    assert sorted(TUTORIALS) == sorted(p.stem for p in (ROOT / "examples").glob("[0-9][0-9]_*.py"))
    for name, (printed, files) in TUTORIALS.items():
        page = site / "html" / "gallery" / f"{name}.html"
        text = _text(page)
        for line in printed:
            assert line in text, f"{name}: its page does not show {line!r}"
        for f in files:
            assert (site / "tutorials" / name / f).stat().st_size > 0, f"{name} did not write {f}"
        pngs = [f for f in files if f.endswith(".png")]
        images = re.findall(r'<img[^>]+src="([^"]+\.png)"', page.read_text(encoding="utf-8"))
        assert len(images) >= len(pngs), f"{name}: {len(images)} figures on its page, {len(pngs)} expected"
        for src in images:
            assert (page.parent / src).stat().st_size > 10_000, f"{name}: {src} is missing or empty"
        assert (site / "html" / "_downloads").exists()  # the script and notebook downloads


def _public(module) -> list[str]:
    names = getattr(module, "__all__", None)
    if names is None:
        names = [n for n, v in vars(module).items() if not n.startswith("_")
                 and (inspect.isclass(v) or inspect.isfunction(v)) and getattr(v, "__module__", None) == module.__name__]
    return [n for n in names if not n.startswith("__")]


def _modules(package: str) -> list[str]:
    import pkgutil

    pkg = importlib.import_module(package)
    return [package] + [m.name for m in pkgutil.walk_packages(pkg.__path__, package + ".")
                        if not m.name.split(".")[-1].startswith("_")]


def test_every_public_name_of_ocnet_solvers_and_problems_is_in_the_reference(site):
    api = site / "html" / "generated" / "api"
    anchors = set()
    for page in api.glob("*.html"):
        anchors |= set(re.findall(r'id="([\w.]+)"', page.read_text(encoding="utf-8")))
    missing = []
    import ocnet

    for name in _public(ocnet):  # the lazy top-level names: documented where they live
        obj = getattr(ocnet, name)
        if f"{obj.__module__}.{obj.__qualname__}" not in anchors:
            missing.append(f"ocnet.{name}")
    for package in ("ocnet.solvers", "ocnet.problems"):
        for mod_name in _modules(package):
            module = importlib.import_module(mod_name)
            missing += [f"{mod_name}.{n}" for n in _public(module) if f"{mod_name}.{n}" not in anchors]
    assert not missing, f"not in the API reference: {missing[:20]} ({len(missing)} in all)"


def test_every_command_and_flag_is_on_its_how_to_page(site):
    from ocnet.cli import build_parser

    pages = site / "html" / "generated" / "cli"

    def walk(parser: argparse.ArgumentParser, full: str) -> None:
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                for name, sub in action.choices.items():
                    slug = f"{full} {name}".replace(" ", "-")
                    text = _text(pages / f"{slug}.html")
                    for a in sub._actions:
                        if isinstance(a, argparse._HelpAction):
                            continue  # -h/--help is every command's
                        for flag in a.option_strings:

                            assert flag in text, f"{slug}: {flag} is not on its page"
                    walk(sub, f"{full} {name}")

    walk(build_parser(), "ocnet")
    assert "--reuse-deployment" in _text(pages / "ocnet-simulate.html")


class _Rows(HTMLParser):
    """A generated page's table rows (their cells' text) by the ``[section]`` of the heading above them."""

    def __init__(self) -> None:
        super().__init__()
        self.rows: dict[str | None, list[list[str]]] = {}
        self.section: str | None = None
        self.heading: str | None = None
        self.row: list[str] | None = None
        self.cell: str | None = None

    def handle_starttag(self, tag, attrs):
        if tag == "h2":
            self.heading = ""
        elif tag == "tr":
            self.row = []
        elif tag == "td" and self.row is not None:
            self.cell = ""

    def handle_endtag(self, tag):
        if tag == "h2" and self.heading is not None:
            m = re.match(r"\s*\[(\w+)\]", self.heading)
            self.section, self.heading = (m.group(1) if m else None), None
            assert self.section not in self.rows, f"[{self.section}] twice on the page"
            self.rows[self.section] = []
        elif tag == "td" and self.cell is not None:
            self.row.append(self.cell.strip())
            self.cell = None
        elif tag == "tr" and self.row is not None:
            if self.row:  # not the header row (th cells)
                self.rows[self.section].append(self.row)
            self.row = None

    def handle_data(self, data):
        if self.heading is not None:
            self.heading += data
        if self.cell is not None:
            self.cell += data


def _interval(text: str) -> tuple[float, float, bool, bool]:
    """``(0, 50]`` as (low, high, low open, high open), unbounded ends as ∓inf."""
    m = re.fullmatch(r"([\[(])(.+), (.+)([\])])", text)
    assert m, f"{text!r} is not an interval"
    lo = -math.inf if m.group(2) == "−∞" else float(m.group(2))
    hi = math.inf if m.group(3) == "∞" else float(m.group(3))
    return lo, hi, m.group(1) == "(", m.group(4) == ")"


def test_the_model_page_lists_every_scenario_parameter_with_its_range(site):
    """Each section's table has one row per field of that section, and each row's allowed values are
    the field's definition (its range, to the page's six digits, with its open ends, or its choices)."""
    import dataclasses

    from ocnet.scenario import _SECTIONS

    parser = _Rows()
    parser.feed((site / "html" / "generated" / "parameters.html").read_text(encoding="utf-8"))
    assert [s for s in parser.rows if s is not None] == list(_SECTIONS)
    for section, cls in _SECTIONS.items():
        rows = {row[0]: row for row in parser.rows[section]}
        fields = dataclasses.fields(cls)
        assert len(rows) == len(parser.rows[section]), f"[{section}]: a field has two rows"
        assert sorted(rows) == sorted(f.name for f in fields), f"[{section}]: rows are not its fields"
        for f in fields:
            allowed = rows[f.name][2]
            if "choices" in f.metadata:
                assert allowed == "one of " + ", ".join(map(str, f.metadata["choices"])), f"{section}.{f.name}"
                continue
            lo, hi, lo_open, hi_open = f.metadata["range"]
            want = (-math.inf if lo is None else lo, math.inf if hi is None else hi, lo_open, hi_open)
            got = _interval(allowed)
            assert got[2:] == want[2:] and all(math.isclose(g, w, rel_tol=1e-5) or g == w
                                               for g, w in zip(got[:2], want[:2])), f"{section}.{f.name}: {allowed}"
    assert {r[0]: r[2] for r in parser.rows["target"]}["diameter_m"] == "(0, 50]"  # its range, not its default 3.9


# a flag or a quoted argument after the typographic conversion a command must never meet: an en or em
# dash before a flag's letters, a curly quote around an argument
_CONVERTED = re.compile(r"(?:^|[\s(`])[\u2013\u2014][a-z]|[\u201c\u201d\u2018\u2019][.\[\w-]*\[[\w,]+\][\u201c\u201d\u2018\u2019]")


def _command_damage(text: str) -> list[str]:
    return [text[max(0, m.start() - 30): m.end() + 30] for m in _CONVERTED.finditer(text)]


def test_no_command_on_the_site_has_a_converted_dash_or_quote(site):
    """Every page's text and every code block: ``--flag`` stays two hyphens and ``".[extra]"`` straight
    quotes, so a command copied from the site runs."""
    damaged = {}
    for page in (site / "html").rglob("*.html"):
        if "_static" in page.parts:
            continue
        found = _command_damage(_text(page))
        if found:
            damaged[str(page.relative_to(site / "html"))] = found[:3]
    assert not damaged, damaged


def test_the_command_check_sees_a_converted_flag_and_quote():
    assert _command_damage("run ocnet solve \u2013case 3 then") and _command_damage("pip install -e \u201c.[mujoco]\u201d")
    assert not _command_damage("ocnet solve --case 3; pip install -e \".[mujoco]\"; 2\u20133 min")
