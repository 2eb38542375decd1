"""Cache of the state at ignition: the deployment (0 → ignition) does not depend on the thrust angles
or the thrust magnitude, so optimisation and learning pay for it once per (scenario, m₀).

A deployment during which nothing touched the target does not depend on where the target is either
(its position only enters through contact, and a target with no linear velocity stays put), so such an
entry is keyed *without* the target's X–Y position and Z offset and serves every offset of a campaign —
and without the contact law (stiffness, damping, friction: they act only on a penetrating node; the
nodes' contact radius, which decides whether one penetrates, stays in the key). The closing mechanism
acts only after the burn and is in neither key.
The Z of ``target.position_m`` stays in the key: it sets the tether's nominal length and so the mass
lumped on the chaser, which is part of the state.
The target's attitude at ignition (a spinning target turns during deployment) is part of the state,
and its spin is part of the key. A deployment that did touch the target is keyed on the whole scenario.
Either way a cached mission is bit-for-bit the mission flown from t = 0 (a test checks it). Both keys
hold a digest of the kernels' sources, so a state flown by other arithmetic is never served.

Entries live in memory (per process) and, when a directory is given, on disk as ``.npz`` files, so
the workers of a process pool share them. An entry on disk holds its key and a SHA-256 of its key and
state: a torn, truncated, foreign or altered file is a miss, recomputed, never served and never a
crash. The directory is kept under a size budget

(``$OCNET_CACHE_MAX_MB``, default 512 MB, about 15 000 deployments of the default net): once a process's
count of it passes the budget, the least recently used files go until three quarters of it is left.
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import json
import os
import re
import sys
import zipfile
from collections import OrderedDict
from pathlib import Path

import numpy as np

from ..errors import OcnetInputError
from ..model import layout as K
from ..model.system import SystemState
from ..scenario import Scenario

DEFAULT_MAX_DISK_MB = 512.0
MIN_DISK_MB = 1.0  # the smallest budget taken: about 30 deployments of the default net (34 kB each)
RESCAN_EVERY = 32  # stores between two counts of the directory (other processes write to it too)
CACHE_FORMAT = 8  # 2: per-MU burn times in the scalars; 3: the burn's closest approach too; 4: payout rate;
#  5: the target-free key keeps the target's nominal Z (the chaser's tether mass); 6: neither key holds the
#  closing mechanism, the target-free key not the contact law; 7: the kernels' source digest in both keys,
#  each entry holding the key it was written under; 8: the brake's work in the scalars (the winch's
#  section never enters a key: the winch locks only after the burn)


def kernel_digest() -> str:
    """SHA-256 of the kernels' sources (the shared physics and both integrators): a deployment flown
    by other kernels is another deployment, so an entry written before a change of the arithmetic is
    never served after it (numba's own cache does not notice a changed inlined helper either)."""
    global _KERNEL_DIGEST
    if _KERNEL_DIGEST is None:
        here = Path(__file__).parent
        h = hashlib.sha256()
        for name in ("physics.py", "xpbd.py", "reference.py"):
            h.update((here / name).read_bytes())
        _KERNEL_DIGEST = h.hexdigest()[:16]
    return _KERNEL_DIGEST


_KERNEL_DIGEST: str | None = None


def cache_root() -> Path:
    """ocnet's cache folder: ``$OCNET_CACHE_DIR``, else ``~/.cache/ocnet``."""
    return Path(os.environ.get("OCNET_CACHE_DIR") or os.path.join(os.path.expanduser("~"), ".cache", "ocnet"))


def default_cache_dir() -> Path:
    """The deployments' folder: :func:`cache_root` plus ``deployments/``."""
    return cache_root() / "deployments"


def disk_budget_bytes() -> int:
    """The disk cache's size budget: ``$OCNET_CACHE_MAX_MB`` megabytes (default
    :data:`DEFAULT_MAX_DISK_MB`); a value that is not a positive finite number is refused."""
    text = os.environ.get("OCNET_CACHE_MAX_MB")
    if text is None:
        return int(DEFAULT_MAX_DISK_MB * 1e6)
    try:
        mb = float(text)
    except ValueError:
        mb = float("nan")
    if not (MIN_DISK_MB <= mb < 1e9):  # below a megabyte a budget holds next to no deployment
        raise OcnetInputError("OCNET_CACHE_MAX_MB", f"{text!r} is not allowed; megabytes in [{MIN_DISK_MB:g}, 1e9)")
    return int(mb * 1e6)


def deployment_keys(scenario: Scenario, m0_kg: float) -> tuple[str, str]:
    """(target-free key, full key) of the deployment of ``scenario`` with MUs of mass ``m0_kg``."""
    d = scenario.to_dict()
    d.pop("capture_quality")  # these never enter the dynamics
    d.pop("sensing")
    d.pop("actuators")  # the thrusters fire only after ignition
    d.pop("closing")  # the closing mechanism acts only after the burn
    d.pop("winch")  # and so does the locked winch
    full = {"format": CACHE_FORMAT, "kernels": kernel_digest(), "scenario": d, "m0_kg": float(m0_kg)}
    if scenario.mission.integrator == "mujoco":  # the twin: its own source and MuJoCo's version
        from . import mujoco as twin

        full["twin"] = twin.digest()
    free = json.loads(json.dumps(full))
    free["scenario"].pop("contact")  # contact forces act only on a net touching the target
    target = free["scenario"]["target"]
    target["position_m"] = target["position_m"][2]  # the tether's nominal length: the chaser's mass
    target.pop("z_offset_m")

    def h(obj) -> str:
        return hashlib.sha256(json.dumps(obj, sort_keys=True).encode()).hexdigest()[:24]

    return "free-" + h(free), "full-" + h(full)


class DeploymentCache:
    """States at ignition, in memory and optionally on disk.

    Parameters
    ----------
    directory
        Where entries are also written as ``.npz`` (``None``: memory only).
    max_entries
        Entries kept in memory (least recently used dropped first).
    max_disk_bytes
        Size budget of the directory (``None``: :func:`disk_budget_bytes`, read only when there is a
        directory); the least recently used files are removed once it is passed.
    """

    def __init__(self, directory: str | Path | None = None, max_entries: int = 64,
                 max_disk_bytes: int | None = None):
        self.directory = Path(directory) if directory is not None else None
        self.max_entries = max_entries
        self.max_disk_bytes = int(max_disk_bytes) if max_disk_bytes is not None else \
            disk_budget_bytes() if directory is not None else 0  # 0: no directory to keep
        self._disk_bytes: int | None = None  # this process's count of the directory, None: count it
        self._stores_since_count = 0
        self._mem: OrderedDict[str, SystemState] = OrderedDict()
        self.hits = 0
        self.misses = 0

    def lookup(self, scenario: Scenario, m0_kg: float, like: SystemState | None = None) -> SystemState | None:
        """The state at ignition for this scenario, placed at its target, or ``None``.

        An entry read from disk is served only when it is whole: every array of a state, each of the
        dtype and (with ``like``, the model's initial state) the shape of the model's, no NaN (and no
        infinity but among the scalars, where the burn's closest approach starts at +inf), and
        written under this very key — anything else (a torn or truncated file, another model's state,
        a file copied under another name, NaN) is a miss, and the mission flies its deployment."""
        free, full = deployment_keys(scenario, m0_kg)
        for key in (free, full):
            state = self._get(key, like)
            if state is not None:
                self.hits += 1
                state = state.copy()
                if key == free:
                    state.target_pos[:] = scenario.target.centre_m
                return state
        self.misses += 1
        return None

    def store(self, scenario: Scenario, m0_kg: float, state: SystemState) -> None:
        """Remember the state at ignition (target-free when nothing touched the target)."""
        free, full = deployment_keys(scenario, m0_kg)
        key = free if state.scalars[K.S_MAX_PEN] == 0.0 else full
        self._put(key, state.copy())

    # ---------------------------------------------------------------- storage
    def _get(self, key: str, like: SystemState | None = None) -> SystemState | None:
        if key in self._mem:
            self._mem.move_to_end(key)
            return self._mem[key]
        if self.directory is not None:
            path = self.directory / f"{key}.npz"
            if path.is_file():
                state = _read_entry(path, key, like)
                if state is None:
                    return None  # a torn, foreign or just-pruned file: recompute (the store replaces it)
                try:
                    os.utime(path)  # recently used: the last to be pruned
                except OSError:  # pruned meanwhile, or a read-only cache: the state is still good
                    pass
                self._remember(key, state)
                return state
        return None

    def _put(self, key: str, state: SystemState) -> None:
        self._remember(key, state)
        if self.directory is None:
            return
        tmp = self.directory / f".{key}.{os.getpid()}.tmp.npz"
        try:
            self.directory.mkdir(parents=True, exist_ok=True)
            np.savez(tmp, **{KEY_FIELD: np.array(key), DIGEST_FIELD: np.array(_digest(key, state.__dict__))},
                     **state.__dict__)
            size = tmp.stat().st_size
            os.replace(tmp, self.directory / f"{key}.npz")
            self._after_store(self.directory / f"{key}.npz", size)
        except OSError as exc:  # a file in its place, read-only, full: a cache, not a requirement
            with contextlib.suppress(OSError):
                tmp.unlink(missing_ok=True)
            self._give_up_disk(exc)

    def _give_up_disk(self, exc: OSError) -> None:
        """The directory cannot be written: go on in memory, said once per directory and process."""
        where = str(self.directory)
        if where not in _WARNED:
            _WARNED.add(where)
            print(f"ocnet: warning: the deployment cache {where} cannot be written ({exc.strerror or exc}); "
                  "deployments are kept in memory only", file=sys.stderr)
        self.directory = None

    def _after_store(self, written: Path, size: int) -> None:
        """Count the directory now and then (and whenever this process's count passes the budget) and,
        over the budget, remove the least recently used files but ``written`` down to 3/4 of it."""
        self._stores_since_count += 1
        if self._disk_bytes is not None:
            self._disk_bytes += size
        if self._disk_bytes is not None and self._disk_bytes <= self.max_disk_bytes \
                and self._stores_since_count < RESCAN_EVERY:
            return
        files = []
        with os.scandir(self.directory) as it:
            for entry in it:
                if ENTRY_NAME.match(entry.name) and entry.is_file(follow_symlinks=False):
                    try:
                        st = entry.stat()
                    except FileNotFoundError:  # pruned by another process meanwhile
                        continue
                    files.append((st.st_mtime_ns, st.st_size, entry.path))
        total = sum(f[1] for f in files)
        if total > self.max_disk_bytes:
            for _, nbytes, path in sorted(files):
                if total <= 0.75 * self.max_disk_bytes:
                    break
                if path != str(written) and _is_entry(Path(path)):
                    Path(path).unlink(missing_ok=True)
                    total -= nbytes
        self._disk_bytes, self._stores_since_count = total, 0

    def _remember(self, key: str, state: SystemState) -> None:
        self._mem[key] = state
        self._mem.move_to_end(key)
        while len(self._mem) > self.max_entries:
            self._mem.popitem(last=False)


ENTRY_NAME = re.compile(r"^(free|full)-[0-9a-f]{24}\.npz$")
"""The name of an entry this cache wrote; nothing else in its directory is ever read as one or pruned."""
KEY_FIELD = "_key"
"""The array of an entry that holds the key it was written under."""
DIGEST_FIELD = "_sha256"
"""The array of an entry that holds the SHA-256 of its key and its state's bytes: a flipped bit is a miss."""
_STATE_FIELDS = tuple(f.name for f in dataclasses.fields(SystemState))
_WARNED: set[str] = set()


def _digest(key: str, arrays: dict[str, np.ndarray]) -> str:
    h = hashlib.sha256(key.encode())
    for name in _STATE_FIELDS:
        a = np.ascontiguousarray(arrays[name])
        h.update(f"{name}:{a.dtype.str}:{a.shape}".encode())
        h.update(a.tobytes())
    return h.hexdigest()


def _read_entry(path: Path, key: str, like: SystemState | None) -> SystemState | None:
    """The state of entry ``path`` if it is whole (see :meth:`DeploymentCache.lookup`), else None."""
    try:
        with np.load(path, allow_pickle=False) as data:
            if sorted(data.files) != sorted((KEY_FIELD, DIGEST_FIELD, *_STATE_FIELDS)) \
                    or str(data[KEY_FIELD]) != key:
                return None
            arrays = {k: data[k].copy() for k in _STATE_FIELDS}
            digest = str(data[DIGEST_FIELD])
    except (OSError, ValueError, KeyError, TypeError, EOFError, zipfile.BadZipFile):
        return None
    if digest != _digest(key, arrays):  # a bit changed since it was written
        return None

    if not _consistent(arrays):  # a state's own shapes, whatever model it is for
        return None
    for name, a in arrays.items():
        ref = getattr(like, name) if like is not None else None
        if ref is not None and (a.shape != ref.shape or a.dtype != ref.dtype):
            return None
        if a.dtype.kind not in "fiu":
            return None
        # no NaN anywhere; infinity only among the scalars (the burn's closest approach starts at +inf)
        if a.dtype.kind == "f" and (np.isnan(a).any() or (name != "scalars" and np.isinf(a).any())):
            return None
    return SystemState(**arrays)


def _consistent(arrays: dict[str, np.ndarray]) -> bool:
    """Whether the arrays have the shapes of one state: ``n`` bodies' positions, velocities and masses,
    the target's 3-vectors and quaternion, the scalars, and the 12 closing pairs' arrays."""
    pos = arrays["pos"]
    if pos.ndim != 2 or pos.shape[1] != 3:
        return False
    n = pos.shape[0]
    shapes = {"pos": (n, 3), "vel": (n, 3), "mass": (n,), "target_pos": (3,), "target_vel": (3,),
              "target_quat": (4,), "target_omega": (3,), "scalars": (K.S_SIZE,)}
    return all(a.shape == shapes.get(name, (12,)) for name, a in arrays.items())


def _is_entry(path: Path) -> bool:
    """Whether ``path`` is an entry this cache wrote: its name, and an npz holding the key array."""
    try:
        with zipfile.ZipFile(path) as z:
            return f"{KEY_FIELD}.npy" in z.namelist()
    except (OSError, zipfile.BadZipFile):
        return False


_PROCESS_CACHES: dict[str | None, DeploymentCache] = {}


def process_cache(directory: str | Path | None = None) -> DeploymentCache:
    """This process's one :class:`DeploymentCache` for ``directory`` (``None``: memory only), shared by
    everything the process flies (batch workers, the reduced model, the learning environment)."""
    key = None if directory is None else str(directory)
    if key not in _PROCESS_CACHES:
        _PROCESS_CACHES[key] = DeploymentCache(directory)
    return _PROCESS_CACHES[key]
