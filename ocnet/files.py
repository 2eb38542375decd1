"""Files that survive a kill: atomic writes (temporary file + rename) and append-only JSON lines.

A killed run never leaves a half-written result behind: :func:`write_text_atomic` renames a complete
temporary file into place, and :func:`append_jsonl` fsyncs each record before returning, so
:func:`read_jsonl` sees every finished record and ignores at most one torn last line.
"""

from __future__ import annotations

import json
import os
import stat
import tempfile
from pathlib import Path
from typing import Any

from .errors import OcnetInputError

MAX_INPUT_BYTES = 4 * 2**20
"""The largest input file ocnet reads whole (a scenario, a sensing file, a manifest): 4 MiB, a
thousand times a real one; a link to ``/dev/zero`` or a runaway file is refused, not read into memory."""


def read_input_text(path: str | Path, field: str, max_bytes: int = MAX_INPUT_BYTES) -> str:
    """The text of an input file: a regular file (a link is followed; a FIFO, a device or a folder is
    refused instead of blocking or reading forever), at most ``max_bytes``, UTF-8. Every refusal is an
    :class:`~ocnet.errors.OcnetInputError` naming ``field``."""
    data = read_input_bytes(path, field, max_bytes)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        raise OcnetInputError(field, f"{path} is not a text (UTF-8) file") from None


def read_input_bytes(path: str | Path, field: str, max_bytes: int = MAX_INPUT_BYTES) -> bytes:
    """The bytes of an input file, with :func:`read_input_text`'s bounds (a regular file of at most
    ``max_bytes``), for a reader that decodes line by line."""
    p = Path(path)
    try:
        st = os.stat(p)
        if not stat.S_ISREG(st.st_mode):
            raise OcnetInputError(field, f"{p} is not a regular file")
        if st.st_size > max_bytes:
            raise OcnetInputError(field, f"{p} is {st.st_size} bytes; at most {max_bytes} are read")
        with open(p, "rb") as f:
            data = f.read(max_bytes + 1)
    except OSError as exc:
        raise OcnetInputError(field, f"cannot read {p}: {exc.strerror or exc}") from None
    if len(data) > max_bytes:  # it grew while being read
        raise OcnetInputError(field, f"{p} is over {max_bytes} bytes; at most {max_bytes} are read")
    return data



def _parse(loads, errors, text: str, field: str, source: str, kind: str) -> Any:
    try:
        return loads(text)
    except errors as exc:
        raise OcnetInputError(field, f"{source} is not valid {kind}: {exc}") from None
    except RecursionError:  # nesting beyond Python's recursion limit: no real input file does that
        raise OcnetInputError(field, f"{source} is nested too deeply") from None


def parse_toml(text: str, field: str, source: str) -> dict[str, Any]:
    """TOML text as a dict; invalid or absurdly nested TOML refused naming ``field``."""
    import tomllib

    return _parse(tomllib.loads, tomllib.TOMLDecodeError, text, field, source, "TOML")


def parse_json(text: str, field: str, source: str) -> Any:
    """JSON text; invalid or absurdly nested JSON refused naming ``field``."""
    return _parse(json.loads, json.JSONDecodeError, text, field, source, "JSON")


def write_text_atomic(path: str | Path, text: str) -> None:
    """Write ``text`` to ``path`` via a temporary file in the same folder, then rename."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def write_json(path: str | Path, data: Any) -> None:
    """``data`` as indented JSON, atomically."""
    write_text_atomic(path, json.dumps(data, indent=2, sort_keys=False) + "\n")


def append_jsonl(path: str | Path, record: dict[str, Any]) -> None:
    """Append one record as a JSON line and fsync, so it survives a kill right after."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "a", encoding="utf-8") as f:
        f.write(json.dumps(record) + "\n")
        f.flush()
        os.fsync(f.fileno())


def read_jsonl(path: str | Path) -> list[dict[str, Any]]:
    """Records of a JSON-lines log; a torn line (killed mid-write) is ignored."""
    path = Path(path)
    if not path.exists():
        return []
    out = []
    for line in path.read_text(encoding="utf-8").splitlines():
        try:
            rec = json.loads(line)
        except json.JSONDecodeError:
            continue
        if isinstance(rec, dict):
            out.append(rec)
    return out


def file_sha256(path: str | Path) -> str:
    """The SHA-256 of a file's bytes, hex: what a run records to tell one policy file from another."""
    import hashlib

    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()
