"""Compiled NLP functions, in two tiers of C libraries cached on disk, so that later solves (in
this process or any later one) run machine code instead of CasADi's virtual machine:

- the interval library (``tslip_iv_<hash>``, ``library_name``): the shooting-interval function
  of a structure and its derivatives (``interval_code``), about 20 s of CPU to compile (its
  translation units in parallel), shared by every structure with that interval (all take-off
  strategies of a model); the NLP around it stays a CasADi graph;
- the whole-NLP library (``tslip_<hash>``, ``digest``): IPOPT's functions of one structure's
  NLP as the interval tier poses it (``nlpsol.generate_dependencies``: the rest of the NLP and
  its derivatives in C, calling the interval library, which it links to; about 1.2 MB of C,
  ready 7-20 s after its batch starts: a batch compiles as many as there are cores at once),
  so that a solve builds no graph and no derivatives (about 0.1 s a structure and process)
  and evaluates them 1.3x faster than the interval tier. It is compiled after the
  structure's interval library exists, in a detached background process at lower priority
  (nice 10), and serves the solves from the moment it exists (the check is one ``stat`` a
  solve).

``TSLIP_OPT_COMPILE`` chooses: ``auto`` (default: use the best cached library; compile the
missing ones in the background, interval library first, and solve with what there is
meanwhile), ``always`` (compile the interval library now and wait; the whole-NLP one still in the
background), ``never``. ``TSLIP_OPT_CACHE`` is the cache directory (default
``$XDG_CACHE_HOME/tslip-opt`` or ``~/.cache/tslip-opt``), ``CC`` the compiler (default ``cc``)
and ``TSLIP_OPT_CFLAGS`` its optimisation flags (default ``-O1 -march=native``: this CPU's
instruction set, 12 % faster solves than plain -O1; the hash includes the CPU's identity, so a
cache shared between different machines keeps one library per CPU). Without a compiler
everything works, only slower.

The cache holds code that runs (the libraries are loaded from it), so a cache directory that is
not the user's own or is writable by group or others is refused; the compile job is handed to
the background process as JSON (``<name>.key``, kept beside the library to describe it).
``tslip-opt cache`` lists, builds (``file_keys``: what a problem or sweep needs) and clears it.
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
STALE_LOCK_S = 1800.0  # a compile lock older than this is from a compile that died (a whole-NLP
# compile took 198 s at load 2 and may take several times that on a busy machine)
DEFAULT_COMPILE_S = {"interval": 30.0, "whole-NLP": 10.0}  # before the cache records one
INTERVAL_PREFIX = "tslip_iv_"  # the interval libraries' names; the whole-NLP ones are tslip_<hash>
TIERS = (("interval", INTERVAL_PREFIX), ("whole-NLP", "tslip_"))  # (kind, name prefix)
POLL_S = 1.0  # how often ``build`` looks whether the compile under way has ended
UNUSED_LIBRARY_S = 30 * 86400.0  # libraries unused this long are removed by the next compile
BACKGROUND_NICENESS = 10  # the whole-NLP tier's compiles yield the cores to the solves they
# speed up (a run started meanwhile is on the interval tier and should not wait for gcc)


def mode() -> str:
    """The compile mode from ``TSLIP_OPT_COMPILE``."""
    value = os.environ.get("TSLIP_OPT_COMPILE", "auto")
    if value not in MODES:
        raise SpecError(
            f"environment variable TSLIP_OPT_COMPILE = {value!r}: allowed are {', '.join(MODES)}"
        )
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
        raise UsageError(
            f"cache directory {directory} belongs to another user (uid "
            f"{info.st_uid}), and tslip-opt runs the code in it: set TSLIP_OPT_CACHE "
            f"to a directory of yours"
        )
    if info.st_mode & 0o022:
        raise UsageError(
            f"cache directory {directory} is writable by group or others (mode "
            f"{info.st_mode & 0o777:o}), and tslip-opt runs the code in it: "
            f"`chmod go-w {directory}` or set TSLIP_OPT_CACHE to a private directory"
        )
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
    flags = os.environ.get("TSLIP_OPT_CFLAGS", DEFAULT_CFLAGS)
    return shlex.split(os.environ.get("CC", "cc")) + shlex.split(flags)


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


#: the layout of what ``compile_structures`` and ``compile_structure`` write (raise it when that
#: changes: every library is rebuilt)
GENERATED_FORMAT = 2
#: what a whole-NLP library holds (raise it when that changes: those libraries are rebuilt): 2,
#: IPOPT's functions of the interval tier's NLP, calling its interval library; 1 was the
#: expanded graph of the whole NLP (6 MB of C, 112 s to compile, against 1.2 MB and ~7 s)
WHOLE_FORMAT = 2


@lru_cache(maxsize=256)
def digest(key: Key) -> str:
    """Hash of the NLP's own CasADi graph (its objective and constraints, serialised: the same
    graph whatever the source that built it looks like), with CasADi's version, the compiler
    command and the CPU: the name of the structure's whole-NLP library, and the regression check
    of a refactored builder (tests/transcription_cases.py)."""
    import casadi as ca

    from .interval_code import REST_DIRECTIONS
    from .transcription import build_nlp

    problem = build_nlp(key).problem
    graph = ca.Function("nlp", [problem["x"], problem["p"]], [problem["f"], problem["g"]])
    h = hashlib.sha256(graph.serialize().encode())
    h.update(f"{ca.__version__} {GENERATED_FORMAT} {WHOLE_FORMAT} {REST_DIRECTIONS}".encode())
    h.update(library_name(key).encode())  # the library its code calls
    h.update(" ".join(_compiler()).encode())
    h.update(_cpu_identity().encode())
    return "tslip_" + h.hexdigest()[:24]  # a C identifier: the generated code is named after it


@lru_cache(maxsize=256)
def library_name(key: Key) -> str:
    """Name of the compiled library that serves ``key``: a hash of its shooting-interval
    function's CasADi graph (the structures sharing it share the library), CasADi's version,
    the generator's format and batch size, the compiler command and the CPU."""
    import casadi as ca

    from .interval_code import MAX_DIRECTIONS
    from .transcription import interval_of

    h = hashlib.sha256(interval_of(key).serialize().encode())
    h.update(f"{ca.__version__} {GENERATED_FORMAT} intervals {MAX_DIRECTIONS}".encode())
    h.update(" ".join(_compiler()).encode())
    h.update(_cpu_identity().encode())
    return INTERVAL_PREFIX + h.hexdigest()[:24]  # a C identifier: the code is named after it


def kind(name: str) -> str:
    """The tier of a library, "interval" or "whole-NLP", from its name (or path)."""
    return "interval" if Path(name).name.startswith(INTERVAL_PREFIX) else "whole-NLP"


def library_file(key: Key) -> Path:
    """Where the interval library of ``key`` is (or will be) cached."""
    return cache_dir() / f"{library_name(key)}.so"


def whole_file(key: Key) -> Path:
    """Where the whole-NLP library of ``key`` is (or will be) cached."""
    return cache_dir() / f"{digest(key)}.so"


def library(key: Key) -> str | None:
    """Path of the fastest compiled library of ``key`` that is ready: its whole-NLP library, else
    its interval library (compiled first in ``always`` mode unless another compile holds its
    lock, started in the background in ``auto`` mode), else None. While only the interval
    library exists, the whole-NLP one is asked for once per structure and process
    (``_start_whole``: started, or queued behind the compile under way); each later solve
    only looks whether it exists (one ``stat``)."""
    current = mode()
    if current == "never":
        return None
    try:
        private_cache_dir()
        whole, path = whole_file(key), library_file(key)
        if not path.exists():
            _compile(key, library_name(key), wait=current == "always")
        if whole.exists() and path.exists():  # the whole-NLP library calls the interval one
            _mark_used(str(path))
            _mark_used(str(whole))
            return str(whole)
        if path.exists() and whole not in _whole_asked:
            _whole_asked.add(whole)
            _start_whole(key)
    except OSError as exc:  # a read-only or full cache: solve on the graph, say why once
        _warn_once(f"tslip-opt: no compiled library ({exc}); solving on CasADi's graph")
        return None
    if not path.exists():
        return None
    _mark_used(str(path))
    return str(path)


_whole_asked: set = set()  # the whole-NLP libraries (paths) this process has asked for


def _start_whole(key: Key) -> None:
    """Start the compile of ``key``'s whole-NLP library in the background (after its interval
    library: that one serves meanwhile), unless another whole-NLP compile is under way."""
    _compile(key, digest(key), wait=False)


def _compile(key: Key, name: str, wait: bool) -> None:
    """Start the compile of ``key``'s library ``name`` (either tier; ``wait``: and wait for it),
    unless an earlier one failed, there is no compiler or another compile holds its tier's
    lock (a whole-NLP library is then queued for that compile: ``_pending``)."""
    if (cache_dir() / f"{name}.failed").exists() or shutil.which(_compiler()[0]) is None:
        return
    if kind(name) == "whole-NLP" and not (cache_dir() / f"{name}.key").exists():
        _write_record(cache_dir() / f"{name}.key", key)  # before the lock: its holder sees it
    started = _claim(name)
    _announce(key, name, started or _live_job(name) == name, wait and started)
    if started:
        _spawn(key, name, wait)


def _pending(directory: Path) -> list[tuple[str, Key]]:
    """The requests (``_requests``) whose interval library exists (the others wait for it):
    what the whole-NLP compile under way compiles after its own (``_compile_whole_tier``)."""
    return [(name, key) for name, key in _requests(directory) if library_file(key).exists()]


def _requests(directory: Path) -> list[tuple[str, Key]]:
    """The whole-NLP libraries asked for (a ``.key`` record) and neither compiled nor failed,
    oldest request first, whose record is one of this version's (its key's ``digest`` is its
    name)."""
    out = []
    for name, record in _records(directory).items():
        done = any((directory / f"{name}{end}").exists() for end in (".so", ".failed"))
        if kind(name) != "whole-NLP" or done:
            continue
        try:
            key = key_from_data(record["key"])
        except (KeyError, TypeError, ValueError):
            continue
        if digest(key) == name:
            out.append(((directory / f"{name}.key").stat().st_mtime, name, key))
    return [(name, key) for _, name, key in sorted(out, key=lambda item: item[:2])]


def describe(key: Key) -> str:
    """A short description of an NLP structure, for messages and ``tslip-opt cache``."""
    s = key.structure
    return (
        f"{s.frame}-frame {key.vp_mode} VP, {s.damper} damper, take-off {key.takeoff}, "
        f"{key.nc}+{key.nd} nodes, objective {'+'.join(key.objectives) or 'none'}, "
        f"free design {'+'.join(key.free_design) or 'none'}"
    )


def _records(directory: Path) -> dict[str, dict]:
    """The readable ``.key`` files of a cache by library name (a foreign one is skipped)."""
    out = {}
    for path in directory.glob("tslip_*.key"):
        try:
            record = json.loads(path.read_text())
        except (OSError, ValueError):
            continue
        if isinstance(record, dict):
            out[path.stem] = record
    return out


def expected_compile_s(directory: Path, tier: str = "interval") -> float:
    """How long a compile of a ``tier`` library takes here: the mean of those the cache
    recorded, else a default."""
    records = _records(directory).items()
    times = [r["compile_s"] for name, r in records if "compile_s" in r and kind(name) == tier]
    return sum(times) / len(times) if times else DEFAULT_COMPILE_S[tier]


_announced: set[str] = set()  # the structures whose compile this process has mentioned


def _announce(key: Key, name: str, compiling: bool, wait: bool) -> None:
    """Say once per library and process that it is being (or waits to be) compiled and what
    this run solves with meanwhile."""
    if name in _announced:
        return
    _announced.add(name)
    tier = kind(name)
    what = f"the {'whole ' if tier == 'whole-NLP' else ''}NLP for {describe(key)}"
    about = f"about {expected_compile_s(cache_dir(), tier):.0f} s"
    if not compiling and tier == "whole-NLP":
        line = f"{what} is queued after the whole-NLP compile in the background"
    elif not compiling:
        line = f"{what} waits for another compile in the background"
    elif wait:
        line = f"compiling {what} ({about}) before solving"
    else:
        line = f"compiling {what} in the background ({about})"
    meanwhile = "its interval library" if tier == "whole-NLP" else "CasADi's virtual machine"
    vm = "" if compiling and wait else f"; this run uses {meanwhile}"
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


def _lock(name: str) -> Path:
    """The compile lock of library ``name``'s tier: one compile of each tier at a time on this
    machine (an interval compile uses every core, a whole-NLP batch one compiler a core at
    background priority), so that a whole-NLP compile in the background never delays an
    interval library."""
    return cache_dir() / ("compile.lock" if kind(name) == "interval" else "compile-nlp.lock")


def _claim(name: str) -> bool:
    """Take the compile lock of library ``name``'s tier (its name written in it); a library
    asked for meanwhile is started by a later solve (a whole-NLP one is queued: ``_pending``)."""
    lock = _lock(name)
    try:
        if lock.exists() and time.time() - lock.stat().st_mtime > STALE_LOCK_S:
            lock.unlink(missing_ok=True)
        fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o600)
    except FileExistsError:
        return False
    os.write(fd, name.encode())
    os.close(fd)
    return True


def _live_job(name: str) -> str | None:
    """The library the compile under way in library ``name``'s tier is building (None: no
    compile, or a dead one's lock)."""
    lock = _lock(name)
    try:
        if time.time() - lock.stat().st_mtime > STALE_LOCK_S:
            return None
        return lock.read_text().strip() or None
    except OSError:
        return None


def _spawn(key: Key, name: str, wait: bool) -> None:
    """Compile library ``name`` in a child process (detached and outliving this one unless
    ``wait``; its output goes to ``name.log``), so that this process never changes directory or
    blocks on gcc. The job is ``name.key``, the key as JSON (its name says the tier); a detached
    interval compile goes on to the whole-NLP tier (``--then-whole``)."""
    directory = cache_dir()
    job = directory / f"{name}.key"
    _write_record(job, key)
    then = ["--then-whole"] if not wait and kind(name) == "interval" else []
    with open(directory / f"{name}.log", "wb") as log:
        child = subprocess.Popen(
            [sys.executable, "-m", "tslip_opt.codegen", *then, str(job)],
            stdout=log,
            stderr=log,
            stdin=subprocess.DEVNULL,
            start_new_session=not wait,
        )
    if wait:
        child.wait()


def _write_record(path: Path, key: Key, **facts) -> None:
    """Write a ``.key`` file: the key as JSON and ``facts`` about its compile."""
    path.write_text(json.dumps({"key": key_data(key), **facts}, indent=1))


def _solved_problems(problem) -> list:
    """The problems a solve of ``problem`` solves (``api.solve``): itself, and a design search's
    scan problem or a free torque's exact-VP twin."""
    from . import design_search as ds

    problems = [problem]
    if problem.vp.mode == "free":  # design_search.free_torque starts from this twin's gait
        problems.append(ds.exact_twin(problem))
    elif names := ds.scanned_parameters(problem):  # every scan point has the first's structure
        problems.append(ds.fixed_design(problem, ds.scan_values(problem, names)[0]))
    return problems


def problem_keys(problem) -> list[Key]:
    """The NLP structures a solve of ``problem`` may build (``api.solve``): those of its take-off
    strategies, and of a design search's scan problems or a free torque's exact-VP twin."""
    problems = _solved_problems(problem)
    return list(dict.fromkeys(key for p in problems for key in _strategy_keys(p)))


def prepare_sweep(path: str | Path) -> None:
    """Before a sweep of ``path``: compile every library its cases need that is missing, in one
    job whose translation units all compile in parallel (``_prepare``), and wait in mode
    ``always`` (in ``auto`` it runs in the background). It runs in a child process, so that
    this one does not load CasADi (the sweep forks its workers from it); the cache keeps the
    names of a sweep file's libraries (``tslip_sweep_<hash>.libs``), so that a sweep whose
    libraries are all there starts nothing."""
    current = mode()
    if current == "never" or shutil.which(_compiler()[0]) is None:
        return
    directory = private_cache_dir()
    index = directory / f"tslip_sweep_{_sweep_hash(Path(path))}.libs"
    try:
        names = index.read_text().split()
    except OSError:
        names = []
    if names and all((directory / f"{name}.so").exists() for name in names):
        return
    child = subprocess.Popen(
        [sys.executable, "-m", "tslip_opt.codegen", "--prepare", str(path), str(index)],
        stdin=subprocess.DEVNULL,
        start_new_session=current != "always",
    )
    if current == "always":
        child.wait()


def _sweep_hash(path: Path) -> str:
    """Hash of a sweep file and of what its libraries' names depend on but its text does not."""
    from importlib.metadata import version

    h = hashlib.sha256(path.read_bytes())
    h.update(f"{version('casadi')} {version('tslip-opt')} {GENERATED_FORMAT}".encode())
    h.update(" ".join(_compiler()).encode())
    h.update(_cpu_identity().encode())
    return h.hexdigest()[:24]


def _prepare(path: str, index: Path) -> None:
    """The child of ``prepare_sweep``: the libraries the sweep's cases need (one structure per
    case and solved problem: the take-off strategy does not change the library), the missing
    ones compiled together (``compile_structures``), their names written to ``index``; in mode
    ``auto`` (detached) the whole-NLP tier of those structures next (``_compile_whole_tier``)."""
    from .posed import structure_key
    from .sweep_spec import load_sweep

    wanted: dict = {}
    for case in load_sweep(path).cases:
        for solved in _solved_problems(case.problem):
            key = structure_key(solved, "leg_length")
            wanted.setdefault(library_name(key), key)
    directory = cache_dir()
    missing = [
        key
        for name, key in wanted.items()
        if not any((directory / f"{name}{end}").exists() for end in (".so", ".failed"))
    ]
    if missing and _claim(library_name(missing[0])):
        for key in missing:
            _write_record(directory / f"{library_name(key)}.key", key)
            _announce(key, library_name(key), True, mode() == "always")
        compile_structures(missing)
    if all((directory / f"{name}.so").exists() for name in wanted):
        index.write_text("\n".join(wanted) + "\n")
        if mode() == "auto":  # in the background: the whole-NLP tier next
            _compile_whole_tier(list(wanted.values()))


def _strategy_keys(problem) -> list[Key]:
    """One structure per take-off strategy ``api.solve_start`` may try: the candidate ones, and
    with the MPCC every guard its polish may hold."""
    from . import solver as sv
    from . import strategy
    from .posed import structure_key

    strategies = strategy.candidate_strategies(problem, sv.default_iterate(problem))
    strategies += strategy.mpcc_guards(strategies)
    return [structure_key(problem, s) for s in strategies]


def file_keys(path: str | Path) -> list[tuple[Key, str]]:
    """The libraries a solve of a problem file, or a sweep of a sweep file (each case's), may
    use, as (structure, library name): the interval libraries first (one per shooting
    interval), then a whole-NLP library for each structure."""
    from .spec import SWEEP_KEYS, load_problem, read_yaml
    from .sweep_spec import load_sweep

    data = read_yaml(path)
    sweep = isinstance(data, dict) and "gait" not in data and any(k in data for k in SWEEP_KEYS)
    problems = [case.problem for case in load_sweep(path).cases] if sweep else [load_problem(path)]
    keys = list(dict.fromkeys(key for p in problems for key in problem_keys(p)))
    intervals = {library_name(key): key for key in reversed(keys)}  # each one's first structure
    return [(key, name) for name, key in reversed(intervals.items())] + [
        (key, digest(key)) for key in keys
    ]


def build(libraries: list, log=print) -> int:
    """``tslip-opt cache build``: compile every missing library of ``libraries`` ((structure,
    name) pairs, ``file_keys``) now, one after the other (after a compile under way), saying
    how each went; how many failed."""
    compiler = _compiler()[0]
    if shutil.which(compiler) is None:
        raise UsageError(f"no C compiler: `{compiler}` is not on PATH (set CC)")
    private_cache_dir()
    count = len(libraries)
    return sum(
        not _build_one(key, name, f"[{i}/{count}]", log)
        for i, (key, name) in enumerate(libraries, 1)
    )


def _build_one(key: Key, name: str, label: str, log) -> bool:
    """Compile one library and wait (an earlier failure is retried: it was asked for)."""
    path, what = cache_dir() / f"{name}.so", f"{kind(name)} library: {describe(key)}"
    if path.exists():
        log(f"{label} cached {what}")
        return True
    if not _claim(name):
        log(f"{label} waiting for the compile under way ({_live_job(name) or 'a lock'}) ...")
        while not _claim(name):
            time.sleep(POLL_S)
    if path.exists():  # the compile under way was this one
        _lock(name).unlink(missing_ok=True)
        log(f"{label} compiled meanwhile: {what}")
        return True
    failed = cache_dir() / f"{name}.failed"
    failed.unlink(missing_ok=True)
    about = expected_compile_s(cache_dir(), kind(name))
    log(f"{label} compiling {what} (about {about:.0f} s) ...")
    t0 = time.time()
    _spawn(key, name, wait=True)
    if path.exists():
        log(f"{label} done in {time.time() - t0:.0f} s: {path.name}")
        return True
    log(f"{label} FAILED: {_first_line(failed)} (log: {failed.with_suffix('.log')})")
    return False


def _first_line(path: Path) -> str:
    """The first non-empty line of a text file (a compiler's message)."""
    try:
        return next((line for line in path.read_text().splitlines() if line.strip()), "no message")
    except OSError:
        return "no message"


def _ago(t: float, now: float) -> str:
    """How long ago ``t`` was, in the largest whole unit."""
    seconds = max(now - t, 0.0)
    for unit, length in (("d", 86400), ("h", 3600), ("min", 60)):
        if seconds >= length:
            return f"{seconds // length:.0f} {unit} ago"
    return f"{seconds:.0f} s ago"


def size_text(size: int) -> str:
    """A file size for people: bytes, kB or MB."""
    for unit, length in (("MB", 1e6), ("kB", 1e3)):
        if size >= length:
            return f"{size / length:.1f} {unit}"
    return f"{size} B"


def _structure(record: dict | None) -> str:
    """The structure a ``.key`` record describes, if it is one of this version's."""
    try:
        return describe(key_from_data(record["key"]))
    except (KeyError, TypeError, ValueError):
        return "structure unknown"


def listing() -> list[str]:
    """``tslip-opt cache list``: the libraries (tier, size, age, last use, structure), the
    compiles under way or a dead one's lock, the whole-NLP compiles queued after it
    (``_pending``), and the failed compiles with their message's first line."""
    directory, now = private_cache_dir(), time.time()
    records = _records(directory)
    lines = [f"cache {directory}"]
    for so in sorted(directory.glob("tslip_*.so")):
        record, info = records.get(so.stem), so.stat()
        built = _ago(record["compiled_at"], now) if "compiled_at" in (record or {}) else "?"
        lines.append(
            f"  {so.name}  {kind(so.stem)}  {size_text(info.st_size)}  built {built}  used "
            f"{_ago(info.st_mtime, now)}  {_structure(record)}"
        )
    if len(lines) == 1:
        lines.append("  no compiled libraries")
    running = set()
    for tier, prefix in TIERS:
        lock = _lock(prefix)
        if lock.exists():
            name = _live_job(prefix)
            running.add(name)
            lines.append(
                f"{tier} compile under way: {name}, started {_ago(lock.stat().st_mtime, now)}: "
                f"{_structure(records.get(name))}"
                if name
                else f"a dead {tier} compile's lock (removed by the next compile)"
            )
    for name, key in _requests(directory):
        if name not in running:
            when = (
                "compiled after the one under way, or started by another process's next solve "
                "of its structure"
                if library_file(key).exists()
                else "waits for its interval library"
            )
            lines.append(f"queued: {name} (whole-NLP, {when}): {_structure(records.get(name))}")
    for failed in sorted(directory.glob("tslip_*.failed")):
        lines.append(
            f"failed: {failed.stem}: {_first_line(failed)} ({_structure(records.get(failed.stem))})"
        )
    return lines


def clear() -> tuple[list[tuple[Path, int]], str | None]:
    """``tslip-opt cache clear``: remove the libraries of both tiers and the compile leftovers,
    except those of a compile under way; the removed files with their sizes, and the libraries
    of the compiles under way (None if there are none)."""
    directory = private_cache_dir()
    live = {_lock(prefix): _live_job(prefix) for _, prefix in TIERS}
    kept_names = [name for name in live.values() if name]
    removed = []
    for path in sorted(directory.glob("tslip_*")) + list(live):
        kept = any(path.name.startswith(name) for name in kept_names) or live.get(path)
        if kept or not path.is_file():
            continue
        size = path.stat().st_size
        path.unlink()
        removed.append((path, size))
    return removed, ", ".join(kept_names) or None


def compile_structures(keys: list) -> None:
    """Generate the C code of the interval library of each of ``keys`` (``interval_code``),
    compile all their translation units in parallel (one compiler per core) and link each
    library into the cache (under a temporary name, then renamed: readers never see a partial
    library); its ``.key`` file records how long that took, a failure its ``.failed`` file.
    Runs in the child process of ``_spawn`` or ``_prepare``, which holds the interval lock."""
    from . import interval_code

    directory = private_cache_dir()
    t0, sources = time.time(), {}
    try:
        for key in keys:
            sources[key] = interval_code.generate(key, library_name(key), directory)
        errors = _compile_units([f for files in sources.values() for f in files])
        for key, files in sources.items():
            errors_of = [errors[f] for f in files if errors[f]]
            _link(key, library_name(key), files, errors_of, t0, len(keys))
        _prune(directory)
    except Exception as exc:  # noqa: BLE001 - recorded, so that it is not retried on every solve
        for key in keys:
            (directory / f"{library_name(key)}.failed").write_text(f"{type(exc).__name__}: {exc}")
    finally:
        leftovers = [_lock(INTERVAL_PREFIX)]
        leftovers += [
            f for files in sources.values() for s in files for f in (s, s.with_suffix(".o"))
        ]
        for leftover in leftovers:
            leftover.unlink(missing_ok=True)


def _link(key: Key, name: str, sources: list[Path], errors: list[str], t0: float, share: int):
    """Link the compiled ``sources`` of ``key``'s library ``name`` (either tier; ``errors``: of
    their compiles; a whole-NLP one against its interval library); its compile time is recorded
    as that of the job since ``t0`` over the ``share`` libraries it compiled together."""
    directory = cache_dir()
    partial = directory / f"{name}.so.partial"
    objects = [str(s.with_suffix(".o")) for s in sources]
    flags = _link_interval(key) if kind(name) == "whole-NLP" else []
    command = _compiler() + ["-shared", *objects, "-o", str(partial)] + flags
    failure = errors[0] if errors else _run(command)
    if failure:
        (directory / f"{name}.failed").write_text(failure[-5000:])
        partial.unlink(missing_ok=True)
        return
    os.replace(partial, directory / f"{name}.so")
    record = dict(compile_s=round((time.time() - t0) / share, 1), compiled_at=time.time())
    _write_record(directory / f"{name}.key", key, **record)


def _run(command: list[str]) -> str:
    """Run a compiler command: its error message, or "" if it succeeded."""
    run = subprocess.run(command, capture_output=True, text=True)
    return "" if run.returncode == 0 else run.stderr or f"exit status {run.returncode}"


def _compile_units(sources: list[Path]) -> dict:
    """Compile C files to object files beside them, as many at once as there are cores (the
    largest first); each file's error message ("" if it compiled)."""
    from concurrent.futures import ThreadPoolExecutor

    commands = [
        _compiler() + ["-fPIC", "-c", str(s), "-o", str(s.with_suffix(".o"))] for s in sources
    ]
    order = sorted(range(len(sources)), key=lambda i: -sources[i].stat().st_size)
    with ThreadPoolExecutor(max_workers=os.cpu_count() or 1) as pool:
        errors = dict(zip(order, pool.map(_run, [commands[i] for i in order])))
    return {source: errors[i] for i, source in enumerate(sources)}


def compile_structure(key: Key) -> None:
    """Compile ``key``'s whole-NLP library (``compile_wholes``). Runs in the child process of
    ``_spawn``, which holds the whole-NLP lock."""
    compile_wholes([key])


def compile_wholes(keys: list) -> None:
    """Generate the C code of IPOPT's functions of each of ``keys``'s NLP as the interval tier
    poses it (``interval_code.problem``: its shooting intervals call the interval library, the
    rest is expanded), compile them in parallel (one compiler per core) and link each into the
    cache against its interval library (found beside it: ``$ORIGIN``), under a temporary name,
    then renamed (readers never see a partial library); its ``.key`` file records how long that
    took, a failure its ``.failed`` file. The caller holds the whole-NLP lock (released here);
    detached, at background priority (``_yield_cores``)."""
    _yield_cores()
    directory = private_cache_dir()
    t0, sources = time.time(), {}
    try:
        for key in keys:
            source = directory / f"{digest(key)}.c"
            if _generated(key, source):
                sources[key] = source
        errors = _compile_units(list(sources.values()))
        for key, source in sources.items():
            failures = [errors[source]] if errors[source] else []
            _link(key, digest(key), [source], failures, t0, 1)
        _prune(directory)
    except Exception as exc:  # noqa: BLE001 - recorded, so that it is not retried on every solve
        for key in keys:
            if not whole_file(key).exists():
                (directory / f"{digest(key)}.failed").write_text(f"{type(exc).__name__}: {exc}")
    finally:
        leftovers = [f for s in sources.values() for f in (s, s.with_suffix(".o"))]
        for leftover in (*leftovers, _lock(TIERS[1][1])):
            leftover.unlink(missing_ok=True)


def _generated(key: Key, source: Path) -> bool:
    """Was the C code of ``key``'s whole-NLP library written to ``source``? Not when its
    interval library is gone (the request waits for it: ``_pending``) or the generation failed
    (recorded in its ``.failed`` file: that structure only, the batch's others go on)."""
    if not library_file(key).exists():
        return False
    try:
        _generate_whole(key, source)
    except Exception as exc:  # noqa: BLE001 - recorded, so that it is not retried on every solve
        source.with_suffix(".failed").write_text(f"{type(exc).__name__}: {exc}")
        return False
    return True


def _generate_whole(key: Key, source: Path) -> None:
    """Write the C code of IPOPT's functions of ``key``'s interval-tier NLP (which calls its
    interval library) to ``source``."""
    import casadi as ca

    from . import interval_code

    interval = library_file(key)
    problem = interval_code.problem(key, str(interval))
    solver = ca.nlpsol("tslip", "ipopt", problem, {"print_time": False})
    cwd = os.getcwd()
    os.chdir(source.parent)  # generate_dependencies writes into the working directory
    try:
        solver.generate_dependencies(source.name)
    finally:
        os.chdir(cwd)


def _link_interval(key: Key) -> list[str]:
    """The linker flags that make a whole-NLP library load ``key``'s interval library from its
    own directory, wherever the cache is."""
    return [f"-L{cache_dir()}", f"-l:{library_name(key)}.so", "-Wl,-rpath,$ORIGIN"]


def _yield_cores() -> None:
    """In a detached compile (its own session: nobody waits for it), lower this process's
    priority (and its compilers') to ``BACKGROUND_NICENESS``: a whole-NLP library only makes
    later solves 1.3x faster, so it runs on what they leave."""
    if os.getsid(0) != os.getpid():
        return
    current = os.getpriority(os.PRIO_PROCESS, 0)
    os.setpriority(os.PRIO_PROCESS, 0, max(current, BACKGROUND_NICENESS))


def _compile_whole_tier(keys: list) -> None:
    """After a detached compile: queue the missing whole-NLP libraries of ``keys`` and compile
    the queue (``_pending``), as many at a time as there are cores, while this process can take
    the whole-NLP lock."""
    directory = cache_dir()
    for key in keys:
        name = digest(key)
        if not any((directory / f"{name}{end}").exists() for end in (".so", ".failed", ".key")):
            _write_record(directory / f"{name}.key", key)
    while (asked := _pending(directory)) and _claim(asked[0][0]):
        queued = _pending(directory)  # read again under the lock: the last holder's are done
        compile_wholes([key for _, key in queued[: os.cpu_count() or 1]])  # releases the lock


def _compile_job(job: Path, then_whole: bool = False) -> None:
    """The child of ``_spawn``: compile the library of the job file ``job`` (``<name>.key``,
    the name says the tier), a whole-NLP one followed by those queued meanwhile, an interval one
    (``then_whole``: compiled in the background) followed by its whole-NLP one and the queue;
    its log is kept only when something went wrong."""
    key, name = key_from_data(json.loads(job.read_text())["key"]), job.stem
    done = cache_dir() / f"{name}.so"
    if kind(name) == "interval":
        compile_structures([key])
    else:
        compile_structure(key)
    if kind(name) == "whole-NLP" or (then_whole and done.exists()):
        _compile_whole_tier([key])
    if done.exists():
        (cache_dir() / f"{name}.log").unlink(missing_ok=True)


if __name__ == "__main__":  # the compile: python -m tslip_opt.codegen KEYFILE | --prepare SWEEP
    private_cache_dir()  # refused before the job is read
    if sys.argv[1] == "--prepare":
        _prepare(sys.argv[2], Path(sys.argv[3]))
    else:
        _compile_job(Path(sys.argv[-1]), then_whole="--then-whole" in sys.argv)
