"""NLPs compiled once and kept on disk: an IPOPT problem's functions generated as C by CasADi, compiled
by the system's C compiler into a shared library, and loaded by every later solver of the same problem.

CasADi evaluates a problem's functions (the objective, the constraints and their derivatives) on its
virtual machine unless they are compiled; compiled, the reduced-order Case 3 NLP solves about 4.5x
faster, with the same iterates to the bit (the generated C performs the same IEEE operations in the same
order: it is compiled with ``-ffp-contract=off``, so no FMA is formed). Compiling takes seconds, so the
library is kept in ``$OCNET_CACHE_DIR/nlp`` (default ``~/.cache/ocnet/nlp``) and a process, or a
worker of a campaign, that builds the same problem again loads it in milliseconds.

The entry's key is the SHA-256 of the generated source itself (with the compiler, its flags and
CasADi's version): a problem whose model, options, target layout or code changed generates other
source, so a stale entry cannot be served. Each entry is ``<key>.so`` beside ``<key>.json``, which
records the library's own SHA-256: a library damaged after it was written is a miss and is compiled
again, never loaded. Where no C compiler is found, or the cache folder cannot be written, the problem
is solved uncompiled (``level="auto"``) or refused in one line (an explicit level).

Examples
--------
>>> import casadi as ca
>>> from ocnet.solvers.compiled import compiled_nlpsol
>>> x = ca.MX.sym("x")
>>> plain = ca.nlpsol("demo", "ipopt", {"x": x, "f": (x - 2) ** 2}, {"ipopt.print_level": 0, "print_time": False})
>>> solver, info = compiled_nlpsol(plain, "demo", {"ipopt.print_level": 0, "print_time": False}, "auto")  # doctest: +SKIP
>>> float(solver(x0=0)["x"])  # doctest: +SKIP
2.0
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
import shutil
import subprocess
import tempfile
import time
from pathlib import Path
from typing import Any

from ocnet.errors import OcnetInputError
from ocnet.files import file_sha256, write_text_atomic

LEVELS = ("auto", "off", "O0", "O1")
"""``off``: CasADi's virtual machine; ``O0``/``O1``: compiled at that optimisation level; ``auto``: ``O1``
where a C compiler is found, else ``off``."""
FLAGS = ("-fPIC", "-shared", "-ffp-contract=off")
"""Compiler flags besides the level: a position-independent shared library, no FMA contraction."""
FORMAT = 1
"""Bumped when the entry's layout changes."""


def c_compiler() -> str | None:
    """The C compiler on the PATH (``cc``, else ``gcc``), or ``None``."""
    return shutil.which("cc") or shutil.which("gcc")


def nlp_cache_dir() -> Path:
    """``$OCNET_CACHE_DIR/nlp``, default ``~/.cache/ocnet/nlp`` (:func:`ocnet.sim.cache.cache_root`)."""
    from ocnet.sim.cache import cache_root

    return cache_root() / "nlp"


def check_level(level: str, field: str = "compile") -> None:
    """Refuse a level that is not one of :data:`LEVELS`, or an explicit one without a C compiler."""
    if level not in LEVELS:
        raise OcnetInputError(field, f"{level!r} is not allowed; allowed {', '.join(LEVELS)}")
    if level in ("O0", "O1") and c_compiler() is None:
        raise OcnetInputError(field, f"{level!r} needs a C compiler (cc or gcc) on the PATH; none was found")


def _source(solver) -> str:
    """The C source of ``solver``'s problem: its oracle and every derivative function it built."""
    import casadi as ca

    names = [n for n in ("nlp_f", "nlp_g", "nlp_grad_f", "nlp_jac_g", "nlp_grad", "nlp_hess_l")
             if solver.has_function(n)]
    cg = ca.CodeGenerator("nlp.c")
    cg.add(solver.oracle())
    for n in names:
        cg.add(solver.get_function(n))
    with tempfile.TemporaryDirectory() as tmp:
        return Path(cg.generate(tmp + os.sep)).read_text(encoding="utf-8")


@functools.lru_cache(maxsize=None)
def _compiler_identity(cc: str) -> str:
    """The compiler's first ``--version`` line (asked once per process: it is part of every key)."""
    r = subprocess.run([cc, "--version"], capture_output=True, text=True)
    return r.stdout.splitlines()[0] if r.returncode == 0 and r.stdout else cc


def _load_entry(directory: Path, key: str) -> Path | None:
    """The entry's library if its record is whole and the library's bytes are the recorded ones."""
    so, record = directory / f"{key}.so", directory / f"{key}.json"
    try:
        meta = json.loads(record.read_text(encoding="utf-8"))
        if not isinstance(meta, dict) or meta.get("format") != FORMAT or meta.get("key") != key:
            return None
        return so if file_sha256(so) == meta.get("so_sha256") else None
    except (OSError, ValueError):
        return None


def _compile(source: str, key: str, directory: Path, cc: str, level: str, identity: str) -> Path:
    """Compile ``source`` into ``directory/<key>.so`` (written under a temporary name, then moved in)."""
    directory.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=directory, prefix=".build-") as tmp:
        src, lib = Path(tmp) / "nlp.c", Path(tmp) / "nlp.so"
        src.write_text(source, encoding="utf-8")
        r = subprocess.run([cc, f"-{level}", *FLAGS, str(src), "-o", str(lib), "-lm"], capture_output=True, text=True)
        if r.returncode != 0:
            raise RuntimeError(f"{cc} failed: {r.stderr.strip()[-500:]}")
        so = directory / f"{key}.so"
        os.replace(lib, so)
    write_text_atomic(directory / f"{key}.json", json.dumps({
        "format": FORMAT, "key": key, "so_sha256": file_sha256(so), "compiler": identity, "level": level,
        "flags": list(FLAGS), "source_bytes": len(source)}, indent=1))
    return so


def compiled_nlpsol(solver, name: str, options: dict[str, Any], level: str = "auto",
                    directory: Path | None = None, plugin: str = "ipopt"):
    """``(solver, info)``: ``solver`` (a CasADi ``nlpsol`` built from a symbolic problem) replaced by the
    same problem loaded from its compiled library, compiled first if the cache has none.

    ``options`` are the solver's options (a library-backed solver is built anew with them). ``info``
    says what happened: ``compiled`` (false: the uncompiled solver is returned), ``cache`` (``hit``,
    ``compiled`` or why not), ``key``, and the seconds taken to generate, compile and load."""
    import casadi as ca

    check_level(level)
    info: dict[str, Any] = {"level": level, "compiled": False, "cache": "off", "key": None}
    cc = c_compiler()
    if level == "off" or cc is None:
        info["cache"] = "off" if level == "off" else "no C compiler"
        return solver, info
    opt = "O1" if level == "auto" else level
    t0 = time.perf_counter()
    source = _source(solver)
    identity = _compiler_identity(cc)
    key = hashlib.sha256(json.dumps([FORMAT, ca.__version__, identity, opt, list(FLAGS)]).encode()
                         + source.encode()).hexdigest()[:32]
    info.update(key=key, generate_s=time.perf_counter() - t0)
    directory = directory or nlp_cache_dir()
    so = _load_entry(directory, key)
    info["cache"] = "hit"
    if so is None:
        t1 = time.perf_counter()
        try:
            so = _compile(source, key, directory, cc, opt, identity)
        except (OSError, RuntimeError) as exc:
            if level != "auto":
                raise OcnetInputError("compile", f"the NLP could not be compiled: {exc}") from None
            info["cache"] = f"not compiled: {str(exc)[:200]}"
            return solver, info
        info.update(cache="compiled", compile_s=time.perf_counter() - t1)
    t2 = time.perf_counter()
    loaded = ca.nlpsol(name, plugin, str(so), options)
    info.update(compiled=True, load_s=time.perf_counter() - t2, level=opt)
    return loaded, info
