"""Compiled NLP functions: the CasADi graph of one NLP structure generated as C, compiled once
with the system C compiler and cached on disk under a hash of the formulation, so that later
solves (in this process or any later one) run machine code instead of CasADi's virtual machine.

``TSLIP_OPT_COMPILE`` chooses: ``auto`` (default: use a cached library; if there is none, compile
one in a detached background process and solve uncompiled meanwhile), ``always`` (compile now
and wait), ``never``. ``TSLIP_OPT_CACHE`` is the cache directory (default
``$XDG_CACHE_HOME/tslip-opt`` or ``~/.cache/tslip-opt``), ``CC`` the compiler (default ``cc``)
and ``TSLIP_OPT_CFLAGS`` its optimisation flags (default ``-O1 -march=native``: this CPU's
instruction set, 12 % faster solves than plain -O1; the hash includes the CPU's identity, so a
cache shared between different machines keeps one library per CPU). Without a compiler
everything works, only slower.

The cache holds code that runs (the libraries are loaded from it), so a cache directory that is
not the user's own or is writable by group or others is refused; the compile job is handed to
the background process as JSON (``<hash>.key``, kept beside the library to describe it).
"""
from __future__ import annotations

import hashlib
import json
import os
import platform
import shlex
import shutil
import subprocess
import sys
import time
from dataclasses import asdict
from functools import lru_cache
from pathlib import Path
from typing import TYPE_CHECKING

from .errors import SpecError, UsageError

if TYPE_CHECKING:
    from .transcription import Key
# CasADi and the transcription are imported where needed: ``mode`` is checked by every CLI call

MODES = ("auto", "always", "never")
DEFAULT_CFLAGS = "-O1 -march=native"
STALE_LOCK_S = 600.0  # a compile lock older than this is from a compile that died
DEFAULT_COMPILE_S = 120.0  # a compile's duration before the cache has recorded any
UNUSED_LIBRARY_S = 30 * 86400.0  # libraries unused this long are removed by the next compile


def mode() -> str:
    """The compile mode from ``TSLIP_OPT_COMPILE``."""
    value = os.environ.get("TSLIP_OPT_COMPILE", "auto")
    if value not in MODES:
        raise SpecError(f"environment variable TSLIP_OPT_COMPILE = {value!r}: allowed are {', '.join(MODES)}")
    return value


def cache_dir() -> Path:
    """Where compiled libraries are kept."""
    if os.environ.get("TSLIP_OPT_CACHE"):
        return Path(os.environ["TSLIP_OPT_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "tslip-opt"


def private_cache_dir() -> Path:
    """The cache directory, created with mode 0o700 if missing; a ``UsageError`` unless it is
    this user's and writable by nobody else (it holds code that tslip-opt loads and runs)."""
    directory = cache_dir()
    if not directory.exists():
        directory.mkdir(parents=True, mode=0o700, exist_ok=True)
    info = directory.stat()
    if info.st_uid != os.getuid():
        raise UsageError(f"cache directory {directory} belongs to another user (uid {info.st_uid}), "
                         f"and tslip-opt runs the code in it: set TSLIP_OPT_CACHE to a directory "
                         f"of yours")
    if info.st_mode & 0o022:
        raise UsageError(f"cache directory {directory} is writable by group or others (mode "
                         f"{info.st_mode & 0o777:o}), and tslip-opt runs the code in it: "
                         f"`chmod go-w {directory}` or set TSLIP_OPT_CACHE to a private directory")
    return directory


def key_data(key: Key) -> dict:
    """``key`` as JSON-ready data (the compile job handed to the background process)."""
    return asdict(key)


def key_from_data(data: dict) -> Key:
    """The ``Key`` of ``key_data`` (JSON lists back to tuples); TypeError or KeyError if
    ``data`` is not one of this version."""
    from .model import Structure
    from .transcription import Key
    fields = {name: tuple(v) if isinstance(v, list) else v for name, v in data.items()}
    return Key(**{**fields, "structure": Structure(**data["structure"])})


def _compiler() -> list[str]:
    return shlex.split(os.environ.get("CC", "cc")) + shlex.split(os.environ.get("TSLIP_OPT_CFLAGS", DEFAULT_CFLAGS))


@lru_cache(maxsize=1)
def _cpu_identity() -> str:
    """The CPU's model and instruction-set flags (code built with -march=native runs only there)."""
    try:
        lines = Path("/proc/cpuinfo").read_text().splitlines()
    except OSError:
        lines = []
    wanted = ("model name", "flags", "Features", "CPU part")
    first = {}
    for line in lines:
        name = line.split(":", 1)[0].strip()
        if name in wanted and name not in first:
            first[name] = line
    return "\n".join(first.values()) or f"{platform.machine()} {platform.processor()}"


@lru_cache(maxsize=256)
def digest(key: Key) -> str:
    """Hash of everything the generated code depends on: the structure, the formulation's
    source and integrator coefficients, CasADi's version, the compiler command and the CPU."""
    import casadi as ca

    from .transcription import INTEGRATORS
    here = Path(__file__).parent
    h = hashlib.sha256(repr(key).encode())
    for name in ("conventions.py", "model.py", "transcription.py"):  # what build_nlp runs
        h.update((here / name).read_bytes())
    h.update(repr(INTEGRATORS[key.integrator]).encode())  # the rk8 coefficients come from scipy
    h.update(ca.__version__.encode())
    h.update(" ".join(_compiler()).encode())
    h.update(_cpu_identity().encode())
    return "tslip_" + h.hexdigest()[:24]  # a C identifier: the generated code is named after it


def library_file(key: Key) -> Path:
    """Where the compiled library of ``key`` is (or will be) cached."""
    return cache_dir() / f"{digest(key)}.so"


def library(key: Key) -> str | None:
    """Path of the compiled library of ``key`` if it is ready (after compiling it first in
    ``always`` mode, unless another compile holds the lock; in ``auto`` mode a missing one is
    started in the background)."""
    current = mode()
    if current == "never":
        return None
    try:
        private_cache_dir()
        path = library_file(key)
        if not path.exists():
            _compile(key, wait=current == "always")
    except OSError as exc:  # a read-only or full cache: solve on the graph, say why once
        _warn_once(f"tslip-opt: no compiled library ({exc}); solving on CasADi's graph")
        return None
    if not path.exists():
        return None
    _mark_used(str(path))
    return str(path)


def _compile(key: Key, wait: bool) -> None:
    """Start the compile of ``key``'s library (``wait``: and wait for it), unless an earlier
    one failed, there is no compiler or another compile holds the lock."""
    name = digest(key)
    if (cache_dir() / f"{name}.failed").exists() or shutil.which(_compiler()[0]) is None:
        return
    started = _claim(name)
    _announce(key, started or _live_job() == name, wait)
    if started:
        _spawn(key, name, wait)


def describe(key: Key) -> str:
    """A short description of an NLP structure, for messages and ``tslip-opt cache``."""
    s = key.structure
    return (f"{s.frame}-frame {key.vp_mode} VP, {s.damper} damper, take-off {key.takeoff}, "
            f"{key.nc}+{key.nd} nodes, objective {'+'.join(key.objectives) or 'none'}, "
            f"free design {'+'.join(key.free_design) or 'none'}")


def _records(directory: Path) -> dict[str, dict]:
    """The readable ``.key`` files of a cache by library name (a foreign one is skipped)."""
    out = {}
    for path in directory.glob("tslip_*.key"):
        try:
            out[path.stem] = json.loads(path.read_text())
        except (OSError, ValueError):
            continue
    return out


def expected_compile_s(directory: Path) -> float:
    """How long a compile takes here: the mean of those the cache recorded, else a default."""
    times = [r["compile_s"] for r in _records(directory).values() if "compile_s" in r]
    return sum(times) / len(times) if times else DEFAULT_COMPILE_S


_announced: set[str] = set()  # the structures whose compile this process has mentioned


def _announce(key: Key, compiling: bool, wait: bool) -> None:
    """Say once per structure and process that its library is being (or waits to be) compiled
    and that this run solves without it meanwhile."""
    name = digest(key)
    if name in _announced:
        return
    _announced.add(name)
    what, about = f"the NLP for {describe(key)}", f"about {expected_compile_s(cache_dir()):.0f} s"
    if not compiling:
        line = f"{what} waits for another compile in the background"
    elif wait:
        line = f"compiling {what} ({about}) before solving"
    else:
        line = f"compiling {what} in the background ({about})"
    vm = "" if compiling and wait else "; this run uses CasADi's virtual machine"
    print(f"tslip-opt: {line}{vm}", file=sys.stderr)


@lru_cache(maxsize=8)
def _warn_once(message: str) -> None:
    print(message, file=sys.stderr)


@lru_cache(maxsize=256)
def _mark_used(path: str) -> None:
    """Touch a library once per process, so that the cache keeps the ones in use."""
    try:
        os.utime(path)
    except OSError:  # a read-only cache still serves its libraries
        pass


def _prune(directory: Path) -> None:
    """Remove libraries no process has used for ``UNUSED_LIBRARY_S`` (older formulations)."""
    for old in directory.glob("tslip_*.so"):
        if time.time() - old.stat().st_mtime > UNUSED_LIBRARY_S:
            old.unlink(missing_ok=True)
            old.with_suffix(".key").unlink(missing_ok=True)


def _claim(name: str) -> bool:
    """Take the cache's compile lock for library ``name`` (written in it): one compile at a
    time on this machine (each takes one to two minutes of one core and ~1 GB), the next
    missing library is started by a later solve."""
    lock = cache_dir() / "compile.lock"
    try:
        if lock.exists() and time.time() - lock.stat().st_mtime > STALE_LOCK_S:
            lock.unlink(missing_ok=True)
        fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o600)
    except FileExistsError:
        return False
    os.write(fd, name.encode())
    os.close(fd)
    return True


def _live_job() -> str | None:
    """The library the compile under way is building (None: no compile, or a dead one's lock)."""
    lock = cache_dir() / "compile.lock"
    try:
        if time.time() - lock.stat().st_mtime > STALE_LOCK_S:
            return None
        return lock.read_text().strip() or None
    except OSError:
        return None


def _spawn(key: Key, name: str, wait: bool) -> None:
    """Compile in a child process (detached and outliving this one unless ``wait``; its output
    goes to ``name.log``), so that this process never changes directory or blocks on gcc. The
    job is ``name.key``, the key as JSON."""
    directory = cache_dir()
    job = directory / f"{name}.key"
    _write_record(job, key)
    with open(directory / f"{name}.log", "wb") as log:
        child = subprocess.Popen([sys.executable, "-m", "tslip_opt.codegen", str(job)], stdout=log,
                                 stderr=log, stdin=subprocess.DEVNULL, start_new_session=not wait)
    if wait:
        child.wait()


def _write_record(path: Path, key: Key, **facts) -> None:
    """Write a ``.key`` file: the key as JSON and ``facts`` about its compile."""
    path.write_text(json.dumps({"key": key_data(key), **facts}, indent=1))


def compile_structure(key: Key) -> None:
    """Generate the C code of the IPOPT functions of ``key`` and compile it into the cache
    (written under a temporary name and renamed: readers never see a partial library); its
    ``.key`` file records how long that took. Runs in the child process of ``_spawn``, which
    holds the compile lock."""
    import casadi as ca

    from .transcription import build_nlp
    name = digest(key)
    directory = private_cache_dir()
    source, partial = directory / f"{name}.c", directory / f"{name}.so.partial"
    t0 = time.time()
    try:
        nlp = build_nlp(key)
        solver = ca.nlpsol("tslip", "ipopt", nlp.problem, {"print_time": False})
        cwd = os.getcwd()
        os.chdir(directory)  # generate_dependencies writes into the working directory
        try:
            solver.generate_dependencies(source.name)
        finally:
            os.chdir(cwd)
        run = subprocess.run(_compiler() + ["-fPIC", "-shared", str(source), "-o", str(partial)],
                             capture_output=True, text=True)
        if run.returncode != 0:
            (directory / f"{name}.failed").write_text(run.stderr[-5000:])
            return
        os.replace(partial, directory / f"{name}.so")
        _write_record(directory / f"{name}.key", key, compile_s=round(time.time() - t0, 1),
                      compiled_at=time.time())
        _prune(directory)
    except Exception as exc:  # noqa: BLE001 - recorded, so that it is not retried on every solve
        (directory / f"{name}.failed").write_text(f"{type(exc).__name__}: {exc}")
    finally:
        for leftover in (source, partial, directory / "compile.lock"):
            leftover.unlink(missing_ok=True)


if __name__ == "__main__":  # the background compile: python -m tslip_opt.codegen KEYFILE
    private_cache_dir()  # refused before the job is read
    job_key = key_from_data(json.loads(Path(sys.argv[1]).read_text())["key"])
    compile_structure(job_key)
    if library_file(job_key).exists():  # the log is kept only when something went wrong
        (cache_dir() / f"{digest(job_key)}.log").unlink(missing_ok=True)
