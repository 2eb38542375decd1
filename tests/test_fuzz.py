"""Hostile input, generated (hypothesis): random flags with NaN, ±inf, huge, negative and wrong-typed
values for every command, and random edits of a scenario file. Every run must end in one line naming
what it refused, exit code 2 — never a traceback — and write nothing: neither a new run directory nor
a byte into an existing one.

CI runs a small budget; ``OCNET_FUZZ_EXAMPLES=2000 python -m pytest tests/test_fuzz.py`` a large one.
"""

from __future__ import annotations

import os
import re
import tomllib

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from conftest import run_cli as conftest_run_cli
from conftest import tree
from ocnet.problems import DEFAULT_SCENARIO_PATH
from ocnet.runs import RunDir

EXAMPLES = int(os.environ.get("OCNET_FUZZ_EXAMPLES", "60"))
FUZZ = settings(max_examples=EXAMPLES, deadline=None, derandomize=True,
                suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])

# values no float flag of ocnet accepts (every range is finite), and none no integer flag accepts
BAD_FLOATS = ["nan", "NaN", "inf", "-inf", "1e999", "1e308", "-1e308", "abc", "", "1,5", "0x1p3"]
BAD_INTS = ["nan", "1.5", "-5", "99999999999999999999", "abc", "", "1e3"]
FLOAT, INT = "float", "int"
# command -> (its arguments before the fuzzed flags, {flag: (kind, how many values)})
COMMANDS = {
    "simulate": (["simulate"], {"--psi": (FLOAT, 4), "--theta": (FLOAT, 1), "--m0": (FLOAT, 1), "--thrust": (FLOAT, 1),
                      "--z-offset": (FLOAT, 1), "--record-interval": (FLOAT, 1)}),
    "evaluate (fixed action)": (["evaluate", "--theta", "45"], {"--psi": (FLOAT, 4), "--m0": (FLOAT, 1), "--thrust": (FLOAT, 1),
                                     "--samples": (INT, 1), "--seed": (INT, 1), "--workers": (INT, 1),
                                     "--z-range": (FLOAT, 2)}),
    "evaluate (policy)": (["evaluate"], {"--samples": (INT, 1), "--seed": (INT, 1), "--workers": (INT, 1)}),
    "train": (["train"], {"--budget": (INT, 1), "--case": (INT, 1), "--expert-samples": (INT, 1),
                   "--learning-rate": (FLOAT, 1), "--n-steps": (INT, 1), "--seed": (INT, 1), "--workers": (INT, 1)}),
    "solve": (["solve", "--case", "1"], {"--budget": (INT, 1), "--init-points": (INT, 1), "--seed-points": (INT, 1),
                                "--seed": (INT, 1), "--workers": (INT, 1), "--z-offset": (FLOAT, 1),
                                "--budget-after-capture": (INT, 1)}),
    "solve --robust": (["solve", "--case", "1", "--robust"], {"--z-range": (FLOAT, 2), "--robust-targets": (INT, 1),
                                                           "--robust-flights": (INT, 1), "--samples": (INT, 1),
                                                           "--seed": (INT, 1), "--workers": (INT, 1)}),
    "solve --method bo": (["solve", "--method", "bo", "--case", "1"], {"--budget": (INT, 1), "--init-points": (INT, 1), "--seed": (INT, 1),
                                            "--workers": (INT, 1), "--z-offset": (FLOAT, 1)}),
    "solve --case": (["solve"], {"--case": (INT, 1)}),
    "solve --case 4": (["solve", "--case", "4"], {"--budget": (INT, 1), "--init-points": (INT, 1), "--targets": (INT, 1),
                                                 "--samples": (INT, 1), "--seed": (INT, 1), "--workers": (INT, 1),
                                                 "--z-offset": (FLOAT, 1)}),
}
# what a refusal of each flag may call it (argparse names the flag; the domain names the field)
NAMES = {"--psi": ["--psi", "psi_deg"], "--theta": ["--theta", "theta_deg"], "--m0": ["--m0", "m0_kg"],
         "--thrust": ["--thrust", "thrust_n"], "--z-offset": ["--z-offset", "z_offset_m"],
         "--record-interval": ["--record-interval"], "--samples": ["--samples"], "--seed": ["--seed"],
         "--workers": ["--workers"], "--z-range": ["--z-range", "z_position_m range"], "--budget": ["--budget"],
         "--expert-samples": ["--expert-samples", "--budget"], "--learning-rate": ["--learning-rate"],
         "--n-steps": ["--n-steps"], "--init-points": ["--init-points", "--init_points"],
         "--seed-points": ["--seed-points"], "--case": ["--case"], "--budget-after-capture": ["--budget-after-capture"],
         "--robust-targets": ["--robust-targets"], "--robust-flights": ["--robust-flights"], "--targets": ["--targets"]}


def run_cli(argv: list[str]) -> tuple[int, str]:
    code, _, err = conftest_run_cli(argv)
    return code, err


@pytest.fixture(scope="module")
def existing(tmp_path_factory):
    """A finished-looking run of another command, to be left untouched."""
    run = RunDir.open(tmp_path_factory.mktemp("fuzz") / "existing", "simulate", {"actions": "known-good"})
    run.write_json("outcome.json", {"success": True})
    return run.path


@st.composite
def hostile_argv(draw):
    name = draw(st.sampled_from(sorted(COMMANDS)))
    fixed, flags = COMMANDS[name]
    chosen = draw(st.lists(st.sampled_from(sorted(flags)), min_size=1, max_size=3, unique=True))
    bad = draw(st.sampled_from(chosen))
    argv = list(fixed)
    for flag in chosen:
        kind, n = flags[flag]
        if flag == bad:
            pool = BAD_FLOATS if kind == FLOAT else BAD_INTS
            values = [draw(st.sampled_from(pool)) for _ in range(n)]
        else:  # a value the flag accepts, or another hostile one
            good = {"--psi": "30", "--theta": "40", "--m0": "2.4", "--thrust": "8", "--z-offset": "1",
                    "--record-interval": "0.5", "--z-range": "-2"}.get(flag, "2")
            values = [draw(st.sampled_from([good, *(BAD_FLOATS if kind == FLOAT else BAD_INTS)[:3]])) for _ in range(n)]
        if flag == "--z-range" and flag == bad:
            values = [values[0], "1"]
        argv += [f"{flag}={values[0]}"] if n == 1 else [flag, *values]
    if name == "evaluate (fixed action)" and "--psi" not in chosen:
        argv += ["--psi", "60", "80", "-80", "-60"]
    return argv, chosen


@FUZZ
@given(case=hostile_argv(), where=st.sampled_from(["new", "existing"]), resume=st.booleans())
def test_hostile_flags_are_refused_in_one_line(case, where, resume, existing, tmp_path_factory):
    argv, chosen = case
    out = (tmp_path_factory.mktemp("new") / "run") if where == "new" else existing
    before = tree(existing)
    code, err = run_cli([*argv, "--out", str(out), *(["--resume"] if resume and argv[0] != "simulate" else [])])
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1, (argv, code, err)
    # the refusal names a flag the draw made hostile — never --out or --resume, which were fine: every
    # value is checked before the run folder is looked at
    names = [n for flag in chosen for n in NAMES[flag]]
    assert any(n in refused_field(lines[0]) for n in names), (argv, lines[0])
    assert "Traceback" not in err
    assert tree(existing) == before
    if where == "new":
        assert not out.exists(), f"{argv} wrote {out} although it was refused"


DEFAULT_TOML = DEFAULT_SCENARIO_PATH.read_text(encoding="utf-8")
TOML_BAD_VALUES = ["nan", "inf", "-inf", "1e308", "-1e308", '"text"', "[1.0, 2.0]", "true", "{}", "[]",
                   '"fast "', "[nan, 0.0, 0.0]"]


def _field_lines() -> list[tuple[int, str, str]]:
    """(line number, section, field) of every ``field = value`` line of the default scenario file."""
    out, section = [], None
    for k, line in enumerate(DEFAULT_TOML.splitlines()):
        m = re.match(r"^\[(\w+)\]", line)
        if m:
            section = m.group(1)
        m = re.match(r"^(\w+) = ", line)
        if m:
            out.append((k, section, m.group(1)))
    return out


LINES = _field_lines()


SECTIONS = sorted({s for _, s, _ in LINES})
# what a refusal of a file that is not a whole scenario may name as its field: the file itself
# ("scenario"), a missing section, or a missing or bad field
ANY_PART = ["scenario", *SECTIONS, *(f"{s}.{f}" for _, s, f in LINES)]


@st.composite
def broken_scenario(draw):
    """A scenario file no command may accept, and the fields a refusal of it may name."""
    kind = draw(st.sampled_from(["value", "delete", "extra", "no-section", "truncate", "bytes"]))
    lines = DEFAULT_TOML.splitlines()
    if kind == "bytes":
        return draw(st.binary(min_size=1, max_size=200)), ANY_PART
    if kind == "truncate":
        cut = draw(st.integers(0, len(DEFAULT_TOML) - 40))
        return DEFAULT_TOML[:cut].encode(), ANY_PART
    if kind == "no-section":
        section = draw(st.sampled_from(SECTIONS))
        keep, skip = [], False
        for line in lines:
            if line.startswith("["):
                skip = line.strip() == f"[{section}]"
            if not skip:
                keep.append(line)
        return "\n".join(keep).encode(), [section]
    k, section, field = draw(st.sampled_from(LINES))
    if kind == "value":
        lines[k] = f"{field} = {draw(st.sampled_from(TOML_BAD_VALUES))}"
    elif kind == "delete":
        del lines[k]
    else:
        lines.insert(k, f"{field}_typo = 1.0")
        field = f"{field}_typo"
    text = "\n".join(lines)
    try:
        tomllib.loads(text)
    except tomllib.TOMLDecodeError:  # e.g. one line of a multi-line array deleted: the file is not TOML
        return text.encode(), ["scenario"]
    return text.encode(), [f"{section}.{field}"]


def refused_field(line: str) -> str:
    """The field a one-line refusal names: ``ocnet CMD: error: FIELD: why`` (argparse's own
    refusals: ``argument FLAG: why``)."""
    text = line.split("error: ", 1)[-1]
    if text.startswith("argument "):
        text = text[len("argument "):]
    return text.split(":", 1)[0].split("/")[0].strip()


@FUZZ
@given(scn=broken_scenario(), command=st.sampled_from([["simulate"], ["evaluate", "--theta", "45", "--samples", "1"],
                                                       ["solve", "--case", "1", "--budget", "0"]]))
def test_broken_scenario_files_are_refused_in_one_line(scn, command, tmp_path_factory):
    data, names = scn
    folder = tmp_path_factory.mktemp("input")
    path = folder / "input.toml"  # a name no field shares, so the refusal must name the field itself
    path.write_bytes(data)
    out = folder / "run"
    code, err = run_cli([*command, "--scenario", str(path), "--out", str(out)])
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1, (data[:200], code, err)
    assert refused_field(lines[0]) in names, (data[:200], lines[0])
    assert not out.exists()
