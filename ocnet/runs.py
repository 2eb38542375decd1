"""Run directories: the one place that creates, refuses and resumes them.

A run directory holds ``manifest.json`` — which command made it, the settings that define the run,
the seed, the package versions, the git commit and the platform — next to the run's own files
(append-only JSON-lines logs, results, figures). Every command opens its directory through
:meth:`RunDir.open`, which enforces one set of rules:

* **new run** (no ``resume``): the folder must be absent or empty. A folder holding anything — another
  run, or files that are not a run at all — is refused, so nothing existing is ever overwritten or
  deleted.
* **resume**: the folder must hold a manifest written by the *same* command with the *same* settings;
  a different command or any differing setting is refused, naming both. ``details`` (a bigger budget,
  another number of workers) may change between resumes; each resume is recorded in the manifest.
  Everything in the folder must be this run's own well-formed output: the manifest of its schema
  (:data:`~ocnet.records.MANIFEST_SCHEMA`), every log a regular file of JSON records (each checked
  against its reader's schema by :meth:`RunDir.records`), every result file a regular file, nothing
  a link. The resume entry is written last — when the resumed run first writes — so a refused
  resume has changed nothing.

Refusals are :class:`~ocnet.errors.OcnetInputError` (one line, exit code 2 at the CLI), raised before
anything is written: a new folder that cannot be made (under a file, a dangling link, a name too
long, a read-only parent) is refused too, and the folders made on the way are removed.

Examples
--------
>>> from ocnet.runs import RunDir
>>> run = RunDir.open("runs/demo", "evaluate", {"samples": 50}, seed=0)  # doctest: +SKIP
>>> run.append("evaluations.jsonl", {"index": 0})  # doctest: +SKIP
>>> RunDir.open("runs/demo", "train", {}, resume=True)  # doctest: +SKIP
Traceback (most recent call last):
OcnetInputError: --resume: runs/demo was made by `ocnet evaluate`, not `ocnet train` ...
"""

from __future__ import annotations

import errno
import json
import os
import platform
import subprocess
import sys
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path
from typing import Any, Iterable

from .errors import OcnetInputError
from .files import (append_jsonl, parse_json, parse_toml, read_input_bytes, read_input_text, write_json,
                    write_text_atomic)
from .records import MANIFEST_SCHEMA, Schema, check

MANIFEST = "manifest.json"
MAX_LOG_BYTES = 2**30
"""The largest log a resume reads (1 GiB: a million missions' records)."""
FILE_SUFFIXES = (".json", ".jsonl", ".toml", ".npz", ".npy", ".zip", ".png", ".gif", ".csv", ".txt")
"""Names that ocnet writes as regular files: a folder or a device under such a name is not a run's."""
TRACKED_PACKAGES = ("ocnet", "numpy", "scipy", "numba", "matplotlib", "casadi", "scikit-optimize",
                    "stable-baselines3", "torch", "gymnasium", "control", "dask")


def package_versions(names: Iterable[str] = TRACKED_PACKAGES) -> dict[str, str | None]:
    """Installed versions of the packages that decide a result (``None`` if absent)."""
    out: dict[str, str | None] = {"python": platform.python_version()}
    for n in names:
        try:
            out[n] = metadata.version(n)
        except metadata.PackageNotFoundError:
            out[n] = None
    return out


REBUILT_ENV = "OCNET_REBUILT_FILES"
"""Set by ``benchmarks/rebuild.py`` for its steps: the shipped files (paths from the repository root,
``os.pathsep``-separated) that a rebuild writes, so a later step's tree that differs from the commit in
those files alone is ``+rebuilt`` (the commit and the artefacts the same rebuild made before), not
``+dirty``."""


def git_commit(start: Path | None = None) -> str | None:
    """The git commit of the ocnet source tree: ``+dirty`` if it has uncommitted changes, ``+rebuilt``
    if the only ones are shipped files a running rebuild wrote (:data:`REBUILT_ENV`)."""
    here = Path(start or Path(__file__).resolve().parent)
    try:
        sha = subprocess.run(["git", "rev-parse", "HEAD"], cwd=here, capture_output=True, text=True, timeout=5)
        if sha.returncode != 0:
            return None
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=here,
                               capture_output=True, text=True, timeout=5)
        changed = [line[3:] for line in dirty.stdout.splitlines() if line.strip()]
        if not changed:
            return sha.stdout.strip()
        rebuilt = {p for p in os.environ.get(REBUILT_ENV, "").split(os.pathsep) if p}
        return sha.stdout.strip() + ("+rebuilt" if rebuilt and set(changed) <= rebuilt else "+dirty")
    except (OSError, subprocess.SubprocessError):
        return None


def _now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


def as_json(value: Any) -> Any:
    """``value`` as JSON would give it back (tuples become lists), for comparing settings."""
    return json.loads(json.dumps(value))


def first_difference(old: Any, new: Any, prefix: str = "") -> tuple[str, Any, Any] | None:
    """The first ``(dotted key, old, new)`` at which two JSON-like values differ, or ``None``."""
    if isinstance(old, dict) and isinstance(new, dict):
        for key in sorted(set(old) | set(new)):
            sub = f"{prefix}.{key}" if prefix else str(key)
            if key not in old or key not in new:
                return sub, old.get(key), new.get(key)
            d = first_difference(old[key], new[key], sub)
            if d is not None:
                return d
        return None
    return None if old == new else (prefix or "settings", old, new)


def _short(v: Any) -> str:
    text = json.dumps(v)
    return text if len(text) <= 60 else text[:57] + "..."


class RunDir:
    """A folder holding one run (see the module docstring); open it with :meth:`open`."""

    def __init__(self, path: Path, manifest: dict[str, Any], resumed: bool):
        self.path = path
        self.manifest = manifest
        self.resumed = resumed
        self._pending: dict[str, Any] | None = None  # the resume entry, written with the run's first write
        self._tails: dict[str, tuple[int, bool]] = {}  # log -> (end of its last whole line, tail is a record)

    # ---------------------------------------------------------------- opening
    @classmethod
    def open(cls, path: str | Path, command: str, settings: dict[str, Any], *, resume: bool = False,
             seed: int | None = None, details: dict[str, Any] | None = None,
             scenario=None, resumable: bool = True) -> "RunDir":
        """Create the run directory of ``command`` or, with ``resume``, reopen it (refusals above).

        ``settings`` define the run and must match on resume; ``details`` are recorded but may change;
        ``scenario`` (a :class:`~ocnet.Scenario`) is saved as ``scenario.toml`` in a new run;
        ``resumable=False`` (a command without ``--resume``) only changes the wording of a refusal."""
        path = Path(path)
        settings = as_json(settings)
        details = as_json(details or {})
        _probe(path, "--out", "a run directory")
        if resume:
            old = cls._read_manifest(path)
            if old.get("command") != command:
                raise OcnetInputError("--resume", f"{path} was made by `ocnet {old.get('command')}`, not "
                                                  f"`ocnet {command}`; resume it with that command")
            diff = first_difference(old.get("settings"), settings)
            if diff is not None:
                key, was, now = diff
                raise OcnetInputError(f"--resume ({key})", f"the run in {path} has {_short(was)}, this one "
                                                           f"{_short(now)}; resume with the same settings")
            run = cls(path, old, resumed=True)
            run._check_folder()
            run._pending = {"utc": _now(), "argv": sys.argv, "details": details, "git_commit": git_commit()}
            return run
        if path.exists() and any(path.iterdir()):
            what = "files that are not an ocnet run"
            if (path / MANIFEST).exists():
                try:
                    what = f"a run of `ocnet {cls._read_manifest(path)['command']}`"
                except OcnetInputError:
                    pass
            raise OcnetInputError("--out", f"{path} already holds {what}; choose another folder"
                                           + (" or pass --resume to continue that run" if resumable else ""))
        manifest = {
            "command": command,
            "settings": settings,
            "seed": seed,
            "details": details,
            "argv": sys.argv,
            "created_utc": _now(),
            "git_commit": git_commit(),
            "versions": package_versions(),
            "platform": platform.platform(),
            "resumes": [],
        }
        made = _make_folder(path)
        try:
            write_json(path / MANIFEST, manifest)
            if scenario is not None:
                scenario.save(path / "scenario.toml")
        except OSError as exc:
            for p in [path / MANIFEST, path / "scenario.toml"]:
                p.unlink(missing_ok=True)
            for folder in reversed(made):
                folder.rmdir()
            raise OcnetInputError("--out", f"cannot write into {path}: {exc.strerror or exc}") from None
        return cls(path, manifest, resumed=False)

    @classmethod
    def read(cls, path: str | Path, command: str | None = None, *, field: str = "run") -> "RunDir":
        """A finished or running run directory, opened to read (nothing is written): refused, naming
        ``field``, when it holds no readable manifest or, with ``command``, is a run of another command."""
        path = Path(path)
        manifest = cls._read_manifest(path, field)
        if command is not None and manifest["command"] != command:
            raise OcnetInputError(field, f"{path} was made by `ocnet {manifest['command']}`, not `ocnet {command}`")
        return cls(path, manifest, resumed=False)

    @staticmethod
    def _read_manifest(path: Path, field: str = "--resume") -> dict[str, Any]:
        f = path / MANIFEST
        if not f.exists():
            why = " to resume" if field == "--resume" else ""
            raise OcnetInputError(field, f"{path} holds no ocnet run{why} (no {MANIFEST})")
        try:  # a regular file of bounded size (a FIFO or a link to /dev/zero would block or fill memory)
            data = parse_json(read_input_text(f, field), field, str(f))
        except OcnetInputError:
            raise OcnetInputError(field, f"{f} is not a readable ocnet manifest") from None
        if not isinstance(data, dict) or "command" not in data or "settings" not in data:
            raise OcnetInputError(field, f"{f} is not an ocnet manifest (no command and settings)")
        check(data, MANIFEST_SCHEMA, str(f), field)
        return data

    # ---------------------------------------------------------------- a resume's checks
    def _check_folder(self) -> None:
        """Refuse a resume of a folder holding anything that is not this run's own output (see the
        module docstring), before anything is written."""
        if not os.access(self.path, os.W_OK | os.X_OK) or _read_only_mount(self.path):
            raise OcnetInputError("--resume", f"{self.path} is read-only; a resume appends to it")
        for entry in sorted(self.path.iterdir()):
            if entry.name.startswith("."):  # a temporary file an atomic write left when it was killed
                continue
            if entry.is_symlink():
                raise OcnetInputError("--resume", f"{entry} is a link; a run folder holds none")
            if entry.name.endswith(FILE_SUFFIXES) and not entry.is_file():
                raise OcnetInputError("--resume", f"{entry} is not a regular file; the run cannot be resumed")
            if entry.is_file() and not os.access(entry, os.W_OK):
                raise OcnetInputError("--resume", f"{entry} is read-only; a resume rewrites it")
            if entry.name.endswith(".jsonl"):
                self.records(entry.name)
            elif entry.name.endswith(".json") and entry.name != MANIFEST:
                self.read_json(entry.name)
            elif entry.name.endswith(".toml"):
                parse_toml(read_input_text(entry, "--resume"), "--resume", str(entry))

    def _commit(self) -> None:
        """Before a resumed run's first write: end each log's torn last line (drop it, or end it with a
        newline where it is a whole record), then record the resume in the manifest — last."""
        if self._pending is None:
            return
        for log, (end, whole) in self._tails.items():
            f = self.path / log
            if whole:
                with open(f, "a", encoding="utf-8") as fh:
                    fh.write("\n")
            else:
                os.truncate(f, end)
        self._tails.clear()
        self.manifest.setdefault("resumes", []).append(self._pending)
        self._pending = None
        write_json(self.path / MANIFEST, self.manifest)

    def child(self, name: str, command: str, settings: dict[str, Any], **kwargs: Any) -> "RunDir":
        """A run nested in this one (e.g. a pipeline's BO stage), resumed with its parent."""
        self._commit()
        resume = self.resumed and (self.path / name / MANIFEST).exists()
        return RunDir.open(self.path / name, command, settings, resume=resume, **kwargs)

    # ---------------------------------------------------------------- files
    def file(self, name: str) -> Path:
        """The path of this run's file ``name``, to write (a resumed run records its resume first)."""
        self._commit()
        return self.path / name

    def exists(self, name: str) -> bool:
        return (self.path / name).exists()

    def append(self, log: str, record: dict[str, Any]) -> None:
        """Append one record to the log ``log`` (JSON lines, fsynced)."""
        self._commit()
        append_jsonl(self.path / log, record)

    def records(self, log: str, schema: Schema | None = None) -> list[dict[str, Any]]:
        """Every record of the log ``log``, each a JSON object of ``schema``'s shape; a torn last line (a
        kill mid-write) is left out. Anything else — a line that is not a record, invalid UTF-8, a folder
        in the log's place — is refused naming the file and the line (``--resume``)."""
        f = self.path / log
        if not f.exists() and not f.is_symlink():
            return []
        data = read_input_bytes(f, "--resume", MAX_LOG_BYTES)
        lines = data.split(b"\n")
        tail = lines.pop()  # b"" when the log ends with a newline
        out: list[dict[str, Any]] = []
        for n, raw in enumerate(lines, start=1):
            out.append(self._record(raw, f"{f} line {n}", schema))
        if tail:
            end = len(data) - len(tail)
            try:
                out.append(self._record(tail, f"{f} line {len(lines) + 1}", schema))
                self._tails[log] = (end, True)
            except OcnetInputError:
                self._tails[log] = (end, False)  # a torn line: a kill mid-write; dropped on the next write
        return out

    @staticmethod
    def _record(raw: bytes, where: str, schema: Schema | None) -> dict[str, Any]:
        try:
            rec = parse_json(raw.decode("utf-8"), "--resume", where)
        except UnicodeDecodeError:
            raise OcnetInputError("--resume", f"{where} is not UTF-8 text; the log is not ocnet's") from None
        except OcnetInputError:
            raise OcnetInputError("--resume", f"{where} is not a JSON record; the log is not ocnet's") from None
        if not isinstance(rec, dict):
            raise OcnetInputError("--resume", f"{where} is not a record (a JSON object)")
        if schema is not None:
            check(rec, schema, where, "--resume")
        return rec

    def rewrite(self, log: str, records: list[dict[str, Any]]) -> None:
        """Replace the log ``log`` by ``records`` atomically (a resume dropping what a checkpoint undid)."""
        self._commit()
        self._tails.pop(log, None)
        write_text_atomic(self.path / log, "".join(json.dumps(r) + "\n" for r in records))

    def write_json(self, name: str, data: Any) -> Path:
        self._commit()
        write_json(self.path / name, data)
        return self.path / name

    def read_json(self, name: str, schema: Schema | None = None) -> Any:
        """A JSON file of this run, of ``schema``'s shape; a broken one is refused naming the file."""
        f = self.path / name
        try:
            data = parse_json(read_input_text(f, "--resume"), "--resume", str(f))
        except OcnetInputError:
            raise OcnetInputError("--resume", f"{f} is not readable JSON; the run cannot be resumed") from None
        if schema is not None:
            check(data, schema, str(f), "--resume")
        return data


def _read_only_mount(path: Path) -> bool:
    try:
        return bool(os.statvfs(path).f_flag & os.ST_RDONLY)
    except (OSError, AttributeError):
        return False


def _probe(path: Path, field: str, what: str = "a folder") -> None:
    """Refuse ``path`` where it cannot be a folder at all: a name too long to look up, a dangling link,
    a file."""
    try:
        path.lstat()
    except (FileNotFoundError, NotADirectoryError):  # to be made (a parent that is a file: refused then)
        pass
    except OSError as exc:  # a name too long, a loop of links, no permission to look
        raise OcnetInputError(field, f"{str(path)[:80]}: {exc.strerror or exc}") from None
    if path.is_symlink() and not path.exists():
        raise OcnetInputError(field, f"{path} is a link to nothing; give a folder")
    if path.exists() and not path.is_dir():
        raise OcnetInputError(field, f"{path} is a file, not {what}")


def _missing_folders(path: Path, field: str) -> list[Path]:
    """The folders to make for ``path``, outermost last — refused (naming ``field``) before anything is
    made when a parent is a file or a dangling link, a name is longer than the file system allows, or
    the parent cannot be written (a made-then-removed folder would still change its parent's time)."""
    missing = []
    p = path
    while not p.exists():
        if p.is_symlink():
            raise OcnetInputError(field, f"{p} is a link to nothing; give a folder")
        missing.append(p)
        if p.parent == p:
            break
        p = p.parent
    if not p.is_dir():
        raise OcnetInputError(field, f"{p} is a file, so {path} cannot be made under it")
    try:
        name_max = os.pathconf(p, "PC_NAME_MAX")
    except (OSError, ValueError):
        name_max = 255
    long = next((m.name for m in missing if len(os.fsencode(m.name)) > name_max), None)
    if long is not None:
        raise OcnetInputError(field, f"the name {long[:40]}... is longer than the file system allows "
                                     f"({name_max} bytes)")
    if missing and not os.access(p, os.W_OK | os.X_OK):
        raise OcnetInputError(field, f"{p} is read-only, so {path} cannot be made in it")
    return missing


def check_output_folder(path: str | Path, field: str) -> Path:
    """Refuse an output folder (not a run directory: e.g. ``--vtk``) that cannot be made or already
    holds anything — nothing is ever overwritten — before anything is written; make it with
    :func:`make_output_folder` once the work is done."""
    path = Path(path)
    _probe(path, field)
    if path.exists() and any(path.iterdir()):
        raise OcnetInputError(field, f"{path} already holds files; choose a new or empty folder")
    _missing_folders(path, field)
    return path


def make_output_folder(path: str | Path, field: str) -> Path:
    """Make the folder :func:`check_output_folder` accepted (refused again if that changed meanwhile)."""
    path = check_output_folder(path, field)
    _make_folder(path, field)
    return path


def _make_folder(path: Path, field: str = "--out") -> list[Path]:
    """Make ``path`` and its missing parents (:func:`_missing_folders`); the folders made, outermost
    first. A failure that no check foresaw removes every folder it made and is refused."""
    missing = _missing_folders(path, field)
    made: list[Path] = []
    try:
        for folder in reversed(missing):
            folder.mkdir()
            made.append(folder)
    except OSError as exc:
        for folder in reversed(made):
            folder.rmdir()
        why = "a name in it is too long" if exc.errno == errno.ENAMETOOLONG else (exc.strerror or str(exc))
        raise OcnetInputError(field, f"cannot make {path}: {why}") from None
    return made
