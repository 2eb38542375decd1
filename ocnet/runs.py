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

Refusals are :class:`~ocnet.errors.OcnetInputError` (one line, exit code 2 at the CLI), raised before
anything is written.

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

import json
import platform
import subprocess
import sys
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path
from typing import Any, Iterable

from .errors import OcnetInputError
from .files import append_jsonl, parse_json, read_input_text, read_jsonl, write_json, write_text_atomic

MANIFEST = "manifest.json"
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


def git_commit(start: Path | None = None) -> str | None:
    """The git commit of the ocnet source tree (with ``+dirty`` if it has uncommitted changes)."""
    here = Path(start or Path(__file__).resolve().parent)
    try:
        sha = subprocess.run(["git", "rev-parse", "HEAD"], cwd=here, capture_output=True, text=True, timeout=5)
        if sha.returncode != 0:
            return None
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=here,
                               capture_output=True, text=True, timeout=5)
        return sha.stdout.strip() + ("+dirty" if dirty.stdout.strip() else "")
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
        if path.exists() and not path.is_dir():
            raise OcnetInputError("--out", f"{path} is a file, not a run directory")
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
            old.setdefault("resumes", []).append({"utc": _now(), "argv": sys.argv, "details": details,
                                                  "git_commit": git_commit()})
            write_json(path / MANIFEST, old)
            return cls(path, old, resumed=True)
        if path.exists() and any(path.iterdir()):
            what = "files that are not an ocnet run"
            if (path / MANIFEST).exists():
                try:
                    what = f"a run of `ocnet {cls._read_manifest(path)['command']}`"
                except OcnetInputError:
                    pass
            raise OcnetInputError("--out", f"{path} already holds {what}; choose another folder"
                                           + (" or pass --resume to continue that run" if resumable else ""))
        path.mkdir(parents=True, exist_ok=True)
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
        write_json(path / MANIFEST, manifest)
        if scenario is not None:
            scenario.save(path / "scenario.toml")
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
        return data

    def child(self, name: str, command: str, settings: dict[str, Any], **kwargs: Any) -> "RunDir":
        """A run nested in this one (e.g. a pipeline's BO stage), resumed with its parent."""
        resume = self.resumed and (self.path / name / MANIFEST).exists()
        return RunDir.open(self.path / name, command, settings, resume=resume, **kwargs)

    # ---------------------------------------------------------------- files
    def file(self, name: str) -> Path:
        return self.path / name

    def exists(self, name: str) -> bool:
        return (self.path / name).exists()

    def append(self, log: str, record: dict[str, Any]) -> None:
        """Append one record to the log ``log`` (JSON lines, fsynced)."""
        append_jsonl(self.path / log, record)

    def records(self, log: str) -> list[dict[str, Any]]:
        """Every complete record of the log ``log`` (a torn last line is ignored)."""
        return read_jsonl(self.path / log)

    def rewrite(self, log: str, records: list[dict[str, Any]]) -> None:
        """Replace the log ``log`` by ``records`` atomically (a resume dropping what a checkpoint undid)."""
        write_text_atomic(self.path / log, "".join(json.dumps(r) + "\n" for r in records))

    def write_json(self, name: str, data: Any) -> Path:
        write_json(self.path / name, data)
        return self.path / name

    def read_json(self, name: str) -> Any:
        """A JSON file of this run; a broken one is refused naming the file."""
        f = self.path / name
        try:
            return parse_json(read_input_text(f, "--resume"), "--resume", str(f))
        except OcnetInputError:
            raise OcnetInputError("--resume", f"{f} is not readable JSON; the run cannot be resumed") from None
