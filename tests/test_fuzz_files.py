"""Hostile files, generated (hypothesis): run folders given to ``--resume``, sensing files, output
folders and deployment-cache entries. A run folder or an input file that is not what ocnet wrote must
end in one line naming the file and field, exit code 2, and a file system exactly as it was (every
path's kind, bytes, mode and modification time); a cache entry that is not whole is a miss — the
mission flies its deployment and comes out as if there had been no cache. A run folder that is only
*killed* (its log cut anywhere) must resume to the same figures as the uninterrupted run.

CI runs a small budget; ``OCNET_FUZZ_EXAMPLES=500 python -m pytest tests/test_fuzz_files.py`` a large one.
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from conftest import rewrite_entry, run_cli, tree
from ocnet import Scenario, simulate
from ocnet.problems import known_good_actions
from ocnet.sim.cache import DeploymentCache, deployment_keys
from ocnet.solvers.portable import VOLATILE

EXAMPLES = int(os.environ.get("OCNET_FUZZ_EXAMPLES", "40"))
FUZZ = settings(max_examples=EXAMPLES, deadline=None, derandomize=True,
                suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])

# every kind of campaign log: a fixed action's (solvers.robustness), a controller's and both studies'
# (solvers.closed_loop: plain, with a spin and with a noise cell per mission)
RUNS = {
    "fixed": ["evaluate", "--theta", "45", "--samples", "3", "--seed", "4"],
    "open-loop": ["evaluate", "--controller", "open-loop", "--samples", "2", "--seed", "4"],
    "tumbling": ["study", "tumbling", "--axes", "x", "--rates", "0", "2", "--samples", "1", "--controller", "open-loop"],
    "sensing": ["study", "sensing", "--scales", "0", "1", "--samples", "1", "--controller", "open-loop"],
}
COMMON = ["--workers", "1", "--no-progress", "--no-plot", "--json"]
LOG = "evaluations.jsonl"


def _mission(line: str) -> str:
    """One log record as two flights of the same mission share it (no timings)."""
    rec = json.loads(line)
    if isinstance(rec.get("outcome"), dict):
        rec["outcome"] = {k: v for k, v in rec["outcome"].items() if k not in VOLATILE}
    return json.dumps(rec, sort_keys=True)


def missions(folder: Path, data: bytes | None = None) -> list:
    """A campaign log's records (``data``, else the folder's log) as :func:`_mission` gives them, sorted."""
    data = (folder / LOG).read_bytes() if data is None else data
    return sorted(_mission(line) for line in data.decode("utf-8").split("\n") if line)


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    """One finished run of each kind, with its printed result."""
    base = tmp_path_factory.mktemp("finished")
    runs = {}
    for kind, argv in RUNS.items():
        code, out, err = run_cli([*argv, *COMMON, "--out", str(base / kind)])
        assert code == 0, err
        runs[kind] = (base / kind, missions(base / kind))
    return runs


JSON = st.recursive(st.none() | st.booleans() | st.integers(-10**6, 10**6) | st.floats(allow_nan=False)
                    | st.text(max_size=8), lambda inner: st.lists(inner, max_size=3)
                    | st.dictionaries(st.text(max_size=6), inner, max_size=3), max_leaves=6)


def _lines(path: Path) -> list[str]:
    return path.read_text(encoding="utf-8").splitlines()


def _write_lines(path: Path, lines: list[str]) -> None:
    path.write_text("".join(line + "\n" for line in lines), encoding="utf-8")


OTHER_VALUES = [None, True, False, 7, -3, 2.5, 1e300, "x", "", [1], [], {"a": 1}, {}]


def _json_kind(v) -> str:
    return "number" if isinstance(v, (int, float)) and not isinstance(v, bool) else type(v).__name__


def _other_type(rnd, value):
    """A JSON value of another type than ``value`` (an integer and a float are one type: a number)."""
    return rnd.choice([v for v in OTHER_VALUES if _json_kind(v) != _json_kind(value)])


@st.composite
def hostile_folder(draw):
    """(run kind, what to do to a copy of its folder, whether a resume must be refused)."""
    kind = draw(st.sampled_from(sorted(RUNS)))
    how = draw(st.sampled_from(["line", "drop-key", "retype", "retype-outcome", "bytes", "duplicate", "foreign",
                                "kind", "manifest", "truncate"]))
    return kind, how, draw(st.randoms(use_true_random=False)), draw(JSON)


def _mutate(folder: Path, how: str, rnd, value) -> bool | None:
    """Apply ``how`` to ``folder``; whether the resume must be refused (``None``: either answer, but
    one line and no traceback)."""
    log = folder / LOG
    lines = _lines(log)
    k = rnd.randrange(len(lines))
    rec = json.loads(lines[k])
    if how == "line":  # a line that is not a record of this run
        lines[k] = json.dumps(value)
        _write_lines(log, lines)
        return True
    if how == "drop-key":
        rec.pop(rnd.choice(sorted(rec)))
        lines[k] = json.dumps(rec)
        _write_lines(log, lines)
        return None  # an optional key (the reward) may go
    if how in ("retype", "retype-outcome"):
        target = rec["outcome"] if how == "retype-outcome" and "outcome" in rec else rec
        key = rnd.choice(sorted(target))
        target[key] = _other_type(rnd, target[key])
        lines[k] = json.dumps(rec)
        _write_lines(log, lines)
        return None  # a number may become null where the field is nullable
    if how == "bytes":
        data = log.read_bytes()
        at = rnd.randrange(len(data))
        log.write_bytes(data[:at] + bytes(rnd.randrange(256) for _ in range(rnd.randint(1, 4))) + data[at:])
        return None  # a space between two tokens keeps the record whole
    if how == "duplicate":
        lines.insert(rnd.randrange(len(lines) + 1), lines[k])
        _write_lines(log, lines)
        return True
    if how == "foreign":  # a record of a target this run does not fly
        if "controller" in rec:
            rec["key"] = "999"
        else:
            rec["index"] = 999
        lines[k] = json.dumps(rec)
        _write_lines(log, lines)
        return True
    if how == "kind":
        name = rnd.choice([LOG, "summary.json", "scenario.toml", "manifest.json"])
        f = folder / name
        f.unlink()
        what = rnd.choice(["folder", "fifo", "devzero", "dangling"])
        if what == "folder":
            f.mkdir()
        elif what == "fifo":
            os.mkfifo(f)
        elif what == "devzero":
            f.symlink_to("/dev/zero")
        else:
            f.symlink_to(folder / "nothing-here")
        return True
    if how == "manifest":
        m = json.loads((folder / "manifest.json").read_text())
        key = rnd.choice(["command", "settings", "seed", "details", "resumes", "argv"])
        m[key] = _other_type(rnd, m[key])
        if key == "seed" and m[key] is None:  # a run without a seed records null: still a manifest
            m[key] = "x"
        (folder / "manifest.json").write_text(json.dumps(m))
        return True
    # truncate: the log cut anywhere, as a kill leaves it
    data = log.read_bytes()
    log.write_bytes(data[:rnd.randrange(len(data) + 1)])
    return False


@pytest.mark.parametrize("kind", sorted(RUNS))
@pytest.mark.parametrize("cut", ["none", "mid-line", "whole-line"])
def test_every_kind_of_run_resumes_whole_or_killed_to_the_same_missions(kind, cut, finished, tmp_path):
    """The baseline the fuzz below departs from: a finished folder of each kind resumes (exit 0), as
    does one whose log a kill cut in a record or after one — to the very same missions."""
    original, result = finished[kind]
    folder = tmp_path / kind
    shutil.copytree(original, folder)
    data = (folder / LOG).read_bytes()
    if cut != "none":
        end = data.rstrip(b"\n").rfind(b"\n") + 1  # the start of the last record
        (folder / LOG).write_bytes(data[:end + 10] if cut == "mid-line" else data[:end])
    code, _, err = run_cli([*RUNS[kind], *COMMON, "--out", str(folder), "--resume"])
    assert code == 0, err
    assert missions(folder) == result


EITHER = ("drop-key", "retype", "retype-outcome", "bytes")
"""The mutations a resume may accept (an optional key gone, a null where a field allows one, a space
between two tokens); the test loses one other record as well, as a kill does, so an accepted resume flies."""


@FUZZ
@given(case=hostile_folder())
def test_a_hostile_run_folder_is_refused_on_resume_with_nothing_changed(case, finished, tmp_path_factory):
    """Refused in one line with the folder as it was; or, where either answer is allowed, accepted
    with every record kept as the folder gave it and the lost mission flown to the uninterrupted run's."""
    kind, how, rnd, value = case
    original, result = finished[kind]
    folder = tmp_path_factory.mktemp("hostile") / kind
    shutil.copytree(original, folder, symlinks=True)
    if how in EITHER:
        lines = _lines(folder / LOG)
        lost = lines.pop(rnd.randrange(len(lines)))
        _write_lines(folder / LOG, lines)
    must_refuse = _mutate(folder, how, rnd, value)
    assert (must_refuse is None) == (how in EITHER)
    before = tree(folder)
    given = (folder / LOG).read_bytes() if how in EITHER else b""
    code, out, err = run_cli([*RUNS[kind], *COMMON, "--out", str(folder), "--resume"])
    assert "Traceback" not in err, err
    if must_refuse is True:
        assert code == 2, (how, code, err)
    if code == 2:
        lines = err.strip().splitlines()
        assert len(lines) == 1 and ("--resume" in lines[0] or "--out" in lines[0]), (how, err)
        assert tree(folder) == before, f"{how}: a refused resume changed the folder"
        return
    assert code == 0, (how, code, err)
    if must_refuse is False:  # a killed run: nothing lost, nothing doubled, every mission as it was
        assert missions(folder) == result
    else:  # accepted: nothing re-flown or doubled, the lost mission flown as the uninterrupted run flew it
        assert missions(folder) == sorted([*missions(folder, given), _mission(lost)]), \
            f"{how}: the resumed missions are not the given ones and the uninterrupted run's lost one"
        assert len(set(missions(folder)) - set(result)) <= 1  # only the mutated record differs from that run's


# ---------------------------------------------------------------- sensing files
SENSING_FIELDS = {"target_position_sigma_m": 10.0, "target_velocity_sigma_m_s": 10.0, "target_attitude_sigma_deg": 180.0,
                  "target_rate_sigma_deg_s": 100.0, "mu_position_sigma_m": 10.0, "mu_velocity_sigma_m_s": 10.0,
                  "latency_s": 5.0, "rate_hz": 1e4, "noise_scale": 100.0}
"""Every field of a sensing file with the top of its range (SensingParams)."""
SENSING_BAD = ["nan", "inf", "-inf", "-1.0", '"0.1"', "[0.1]", "true", "{}", "1e999"]


@st.composite
def broken_sensing(draw):
    """A sensing file no command may accept, and the fields its refusal may name."""
    fields = {f: str(top / 2) for f, top in SENSING_FIELDS.items()}
    kind = draw(st.sampled_from(["value", "above", "unknown", "no-table", "nested", "bytes"]))
    name = draw(st.sampled_from(sorted(SENSING_FIELDS)))
    if kind == "value":
        fields[name] = draw(st.sampled_from(SENSING_BAD))
    elif kind == "above":
        fields[name] = repr(SENSING_FIELDS[name] * draw(st.floats(1.001, 1e6)))
    elif kind == "unknown":
        name = name + "_typo"
        fields[name] = "1.0"
    body = "".join(f"{k} = {v}\n" for k, v in fields.items())
    if kind == "no-table":
        return body.encode(), ["--sensing"]
    if kind == "nested":
        depth = draw(st.integers(200, 5000))
        return f"[sensing]\nrate_hz = {'[' * depth}{']' * depth}\n".encode(), ["--sensing", "sensing.rate_hz"]
    if kind == "bytes":
        return b"[sensing]\n" + draw(st.binary(min_size=1, max_size=100)) + b" = 1\n", ["--sensing", "sensing"]
    return f"[sensing]\n{body}".encode(), [f"sensing.{name}", "--sensing"]


@FUZZ
@given(case=broken_sensing(), single=st.booleans())
def test_a_broken_sensing_file_is_refused_in_one_line_with_nothing_written(case, single, tmp_path_factory):
    data, names = case
    folder = tmp_path_factory.mktemp("sensing")
    (folder / "input.toml").write_bytes(data)
    before = tree(folder)
    argv = (["simulate", "--controller", "open-loop"] if single else

            ["evaluate", "--controller", "open-loop", "--samples", "1"])
    code, _, err = run_cli([*argv, "--sensing", str(folder / "input.toml"), "--out", str(folder / "run")])
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and "Traceback" not in err, (data[:120], err)
    named = lines[0].split("error: ", 1)[-1].split(":", 1)[0].strip()
    assert any(named == n or named.startswith(n) for n in names), (data[:120], lines[0])
    assert tree(folder) == before


# ---------------------------------------------------------------- output folders
HOSTILE_PARTS = ["a-file", "dangling", "fifo", "devzero", "x" * 300]


@st.composite
def hostile_out(draw):
    """A path under which no run folder can be made: a hostile entry of the folder (a file, a dangling
    link, a FIFO, a link to a device) or a name longer than any file system allows, then plain names
    (the long name may come after some)."""
    plain = st.sampled_from(["run", "sub", "deeper"])
    first = draw(st.sampled_from(HOSTILE_PARTS))
    if first == HOSTILE_PARTS[-1]:
        return [*draw(st.lists(plain, max_size=2)), first, *draw(st.lists(plain, max_size=2))]
    return [first, *draw(st.lists(plain, max_size=3))]



@FUZZ
@given(parts=hostile_out(), command=st.sampled_from([["simulate"], ["evaluate", "--theta", "45", "--samples", "1"],
                                                     ["study", "tumbling", "--samples", "1", "--rates", "0"]]))
def test_an_out_folder_that_cannot_be_made_is_refused_with_nothing_left_behind(parts, command, tmp_path_factory):
    folder = tmp_path_factory.mktemp("out")
    (folder / "a-file").write_text("mine")
    (folder / "dangling").symlink_to(folder / "nothing-here")
    os.mkfifo(folder / "fifo")
    (folder / "devzero").symlink_to("/dev/zero")
    before = tree(folder)
    code, _, err = run_cli([*command, "--no-progress", "--out", str(folder.joinpath(*parts))])
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and "Traceback" not in err, (parts, err)
    assert "--out" in lines[0], lines[0]
    assert tree(folder) == before


# ---------------------------------------------------------------- deployment-cache entries
@pytest.fixture(scope="module")
def entry(tmp_path_factory):
    """A whole cache entry of the default deployment: (scenario, m0, the entry's bytes, the state)."""
    from ocnet.sim.mission import ignition_state

    folder = tmp_path_factory.mktemp("cache")
    scenario, m0 = Scenario(), known_good_actions().m0_kg
    cache = DeploymentCache(folder)
    model, state = ignition_state(scenario, m0, cache)
    path = folder / f"{deployment_keys(scenario, m0)[0]}.npz"
    return scenario, m0, path.read_bytes(), state, model.initial


@st.composite
def hostile_entry(draw):
    how = draw(st.sampled_from(["truncate", "flip", "shape", "dtype", "nan", "inf", "key", "folder", "fifo", "devzero",
                                "bytes"]))
    return how, draw(st.randoms(use_true_random=False))


SIGNED = {"shape": "always", "dtype": "model", "nan": "always", "inf": "always"}
"""The damage signed anew, so the digest passes it, and the check behind it that must refuse: the model's
dtypes (only a lookup given the model's state compares them), or always — the values, and the shapes
(an array one element longer is no state's, whatever model it is for)."""


@FUZZ
@given(case=hostile_entry())
def test_a_cache_entry_that_is_not_whole_is_a_miss_never_a_crash(case, entry, tmp_path_factory):
    from ocnet.sim import cache as cache_module

    scenario, m0, good, state, like = entry
    how, rnd = case
    folder = tmp_path_factory.mktemp("entry")
    path = folder / f"{deployment_keys(scenario, m0)[0]}.npz"
    path.write_bytes(good)
    with np.load(path) as data:
        arrays = {k: data[k].copy() for k in data.files}
    name = rnd.choice(sorted(k for k in arrays if not k.startswith("_")))
    floats = sorted(k for k in cache_module._STATE_FIELDS if arrays[k].dtype.kind == "f" and k != "scalars")
    if how in SIGNED:  # the test's signing is the cache's: the whole entry signed anew is served
        rewrite_entry(path, sign=True)
        assert DeploymentCache(folder).lookup(scenario, m0, like=like) is not None
    if how == "truncate":
        path.write_bytes(good[:rnd.randrange(len(good))])
    elif how == "flip":  # one bit of the file: the zip's CRC or the entry's own digest sees it
        at = rnd.randrange(len(good))
        path.write_bytes(good[:at] + bytes([good[at] ^ (1 << rnd.randrange(8))]) + good[at + 1:])
    elif how == "shape":
        rewrite_entry(path, sign=True, **{name: np.zeros(arrays[name].size + 1, arrays[name].dtype)})
    elif how == "dtype":
        rewrite_entry(path, sign=True, **{name: arrays[name].astype(np.float32 if arrays[name].dtype != np.float32
                                                                    else np.float64)})
    elif how in ("nan", "inf"):  # a value no state holds, of the model's shape and dtype
        name = rnd.choice(floats)
        a = arrays[name].copy()
        a.flat[rnd.randrange(a.size)] = np.nan if how == "nan" else rnd.choice([np.inf, -np.inf])
        rewrite_entry(path, sign=True, **{name: a})
    elif how == "key":  # another entry's state copied under this name
        rewrite_entry(path, _key=np.array("free-" + "0" * 24))
    elif how == "folder":
        path.unlink()
        path.mkdir()
    elif how == "fifo":
        path.unlink()
        os.mkfifo(path)
    elif how == "devzero":
        path.unlink()
        path.symlink_to("/dev/zero")
    else:
        path.write_bytes(bytes(rnd.randrange(256) for _ in range(rnd.randint(0, 400))))
    got = DeploymentCache(folder).lookup(scenario, m0, like=like)  # never raises
    if how in SIGNED:  # refused by the check it names, not the digest
        assert got is None, f"a signed {how} entry ({name}) was served"
        unlike = DeploymentCache(folder).lookup(scenario, m0)
        if SIGNED[how] == "model":
            assert unlike is not None, f"a signed {how} entry ({name}) is refused even without the model's state"
        else:
            assert unlike is None, f"a signed {how} entry ({name}) was served without the model's state"
    if got is None:  # a miss: the mission flies its deployment
        return
    # served: only a bit flipped where neither the state nor its key lies (the zip's own metadata),
    # and then exactly the state that was written
    assert how == "flip", f"a {how} entry was served"
    for f in cache_module._STATE_FIELDS:
        np.testing.assert_array_equal(getattr(got, f), getattr(state, f))


def test_a_broken_cache_entry_is_flown_again_as_if_there_were_no_cache(entry, tmp_path):
    """The mission over a torn entry is the mission without a cache, bit for bit, and the entry is
    replaced by a whole one."""
    scenario, m0, good, _, _ = entry
    path = tmp_path / f"{deployment_keys(scenario, m0)[0]}.npz"
    path.write_bytes(good[: len(good) // 2])
    actions = known_good_actions()
    cached = simulate(scenario, actions, deployment_cache=DeploymentCache(tmp_path))
    plain = simulate(scenario, actions)
    assert not cached.deployment_cached and cached.mission_dict() == plain.mission_dict()
    assert path.read_bytes() != good[: len(good) // 2]
    assert DeploymentCache(tmp_path).lookup(scenario, m0) is not None
