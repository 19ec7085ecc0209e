"""CasADi functions compiled to C once, kept in the user's private cache, loaded with casadi.external: the
planners' full zone constraint (below) and the tracking batch's autopilot step (``workbench.tracking.batch``).

The full zone constraint of one (point, target) pair is about 2,400 SX instructions, most of them the
risk network, and IPOPT's Hessian needs its second derivatives at every slot; interpreted by CasADi's
virtual machine that dominates the solve. ``compiled(f, key)`` generates C for ``f`` and the three
derivative functions CasADi's external-function convention looks up in a library (``fwd1_<name>``,
``adj1_<name>``, ``fwd1_adj1_<name>``: forward, reverse, and forward-over-reverse for the Hessian; a
request for n directions is served by n calls of the 1-direction function, ``External::get_forward``),
compiles it with the system C compiler called with an argument list (``subprocess.run([...])``, no shell),
and returns ``casadi.external(name, library)``: exact Jacobian and Hessian, the same operations as the
interpreted function (tested to agree). The zone constraint does not depend on the grid, the
transcription or the target count (scenario data are parameters), so one library serves every NLP of
both planners: about 2-3 s of ``gcc -O1`` once per machine (and per change of the zone code, the risk
network's weights or CasADi). Measured alternatives (docs/decisions.md item 26): the whole NLP generated
and loaded with ``nlpsol(name, "ipopt", "lib.so")`` evaluates 2-3x faster but takes 15-20 s of compilation
per collocation structure and minutes per shooting structure. ``compiled_nlp(nlp, solver)`` is that alternative for
one NLP, for a caller that solves one structure many times: the CasADi planners' ``jit="nlp"``, which the closed
loop uses (docs/decisions.md item 50).

Cache entry. The key is the sha256 of the generated C source, the CasADi version, the compiler's path and
``--version`` line, ``FLAGS`` and ``FORMAT``. The library ``<key>.so`` is compiled in a private build
folder ``build-XXXX`` of the cache folder (the compiler's ``TMPDIR`` too) and renamed into place after its
manifest ``<key>.json`` (sha256 and size of the library) has been written atomically. An entry is loaded
only when the folders and the file pass ``workbench.cache``'s ownership and mode checks and the library's
sha256 matches its manifest; anything else (a build killed half-way, a truncated or altered file) is
rebuilt. Builds hold an exclusive lock on the folder, so two processes that need the same entry take turns
(the second loads what the first built); the first process that finds the lock free removes what killed
builds left (``build-*`` folders, ``.*.tmp`` files). At most ``MAX_ENTRIES`` libraries are kept (least
recently used removed first).

While a compilation runs, one INFO line on the ``workbench.ocp.jit`` logger says what is compiled, about
how long it takes (the last build's bytes per second in this cache, else ``DEFAULT_RATE_BPS``) and where it
goes; the CLI shows it on stderr. ``available()`` says whether a compiler is there (``cc``, ``gcc`` or
``clang`` on PATH); without one the planners interpret (``jit="auto"``) or refuse (``jit="on"``).
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import logging
import os
import shutil
import subprocess
import tempfile
import time
from pathlib import Path
from typing import Any

import casadi as ca

from workbench import cache
from workbench.errors import CacheError

LOG = logging.getLogger("workbench.ocp.jit")
FLAGS = ("-O1", "-ffp-contract=off", "-fPIC", "-shared")
"""Compiler flags: -O1 compiles the derivative functions about 3x faster than -O2 for a few % of run time
(measured again for this route: -O2 and -O3 evaluate no faster on Table 1, docs/decisions.md item 26); no fused
multiply-adds, so a compiled function computes what its numpy twin computes (the autopilot step)."""
CODEGEN_OPTIONS: dict[str, Any] = {"verbose": False}
"""CasADi code generator options (no comments in the generated C)."""
FORMAT = 1
"""Version of the cache entry's layout; part of the key."""
KIND = "casadi"
"""The cache sub-folder (``workbench.cache.cache_dir(KIND)``)."""
BUILD_PREFIX = "build-"
MAX_ENTRIES = 24
"""Most compiled libraries kept in the cache (least recently used removed first): the zone constraint's about
0.3 MB, a whole NLP's (``compiled_nlp``) 0.9-12.8 MB (the closed-loop suite's seven collocation structures at 40
intervals), so at most about 300 MB."""
COMPILE_TIMEOUT_S = 600.0
"""A compilation still running after this long is stopped (and the constraint interpreted or refused)."""
DEFAULT_RATE_BPS = 0.2e6
"""Bytes of generated C compiled per second, for the note of a cache's first build (measured: the zone
constraint's 0.49 MB in 2.0-2.6 s at -O1 on the 2-core development machine)."""
MODES = ("off", "auto", "on")

COMPILES = 0
"""Compilations in this process (tests check that a warm cache compiles nothing)."""
_LAST_COMPILE_S = 0.0
_FUNCTIONS: dict[tuple, tuple[ca.Function, dict[str, Any]]] = {}
"""Loaded external functions by (caller's key, cache folder): one code generation and load per process."""
_FAILED: dict[tuple, str] = {}
"""Keys whose compilation failed in this process (``compiled_or_interpreted`` with "auto" does not retry)."""
_SWEPT: set[Path] = set()
_WARNED: set[str] = set()
_COMPILER_IDS: dict[str, str] = {}


class JitError(RuntimeError):
    """A function could not be compiled or loaded (no compiler, the compiler failed, a library does not load)."""


def compiler() -> str | None:
    """The full path of the C compiler on PATH (``cc``, ``gcc`` or ``clang``), or None."""
    for name in ("cc", "gcc", "clang"):
        path = shutil.which(name)
        if path:
            return path
    return None


def available() -> bool:
    """Whether a C compiler is on PATH."""
    return compiler() is not None


def compiled(f: ca.Function, key: tuple, label: str = "zone constraints") -> tuple[ca.Function, dict[str, Any]]:
    """A compiled copy of the SX function ``f`` (same inputs, outputs and name) with its derivatives, from the
    cache, compiling it if it is missing or damaged; memoised in the process by ``key`` (the caller's
    identity of ``f``). Returns (function, record): route "compiled", library, compiled_now, compile_time_s
    (the compiler's wall time, 0 unless compiled now), time_s (all of this call: code generation, checks,
    compilation, loading; 0 when memoised). Raises ``JitError`` or ``workbench.errors.CacheError``."""
    folder = cache.cache_dir(KIND)  # checked on every call: a folder made unsafe since is refused
    hit = _FUNCTIONS.get((key, str(folder)))
    if hit is not None:
        return hit[0], dict(hit[1], compiled_now=False, compile_time_s=0.0, time_s=0.0)
    cc = compiler()
    if cc is None:
        raise JitError("no C compiler (cc, gcc or clang) on PATH")
    start = time.perf_counter()
    source = generate(f)
    lib, built = library(source, label)
    try:
        g = ca.external(f.name(), str(lib))
    except RuntimeError as exc:  # passed its checksum but does not load (another machine's file?): once more
        LOG.warning("the cached library %s does not load (%s); compiling it again", lib, _last_line(exc))
        _discard(lib)
        lib, built = library(source, label)
        try:
            g = ca.external(f.name(), str(lib))
        except RuntimeError as exc2:
            raise JitError(f"the compiled library {lib} does not load: {_last_line(exc2)}") from None
    record = {"route": "compiled", "library": str(lib), "compiled_now": built,
              "compile_time_s": _LAST_COMPILE_S if built else 0.0, "time_s": round(time.perf_counter() - start, 3)}
    _FUNCTIONS[(key, str(folder))] = (g, record)
    return g, dict(record)


def compiled_or_interpreted(f: ca.Function, mode: str, key: tuple, label: str = "zone constraints"
                            ) -> tuple[ca.Function, dict[str, Any]]:
    """``f`` compiled (``compiled``) for ``mode`` "on" (failures raise) or "auto" (a failure, or no compiler,
    gives ``f`` itself, interpreted, with one warning per reason); ``f`` itself for "off". Returns (function,
    record); an interpreted record has route "interpreted" and, after a failure, its one-line reason. A
    compilation that failed is not tried again for the same ``key`` in this process (an unusable cache folder
    is checked again on every call: fixing it takes effect)."""
    if mode not in MODES:
        raise ValueError(f"jit must be one of {MODES}, not {mode!r}")
    interpreted = {"route": "interpreted", "compiled_now": False, "compile_time_s": 0.0, "time_s": 0.0}
    if mode == "off" or (mode == "auto" and not available()):
        return f, interpreted
    reason = _FAILED.get(key) if mode == "auto" else None
    if reason is None:
        try:
            return compiled(f, key, label)
        except (JitError, CacheError, OSError, RuntimeError) as exc:
            if mode == "on":
                raise
            reason = _last_line(exc)
            if not isinstance(exc, CacheError):
                _FAILED[key] = reason
    if reason not in _WARNED:
        _WARNED.add(reason)
        LOG.warning("could not compile the %s (%s); interpreting them instead (slower)", label, reason)
    return f, dict(interpreted, fallback=reason)


NLP_FUNCTIONS = ("nlp_f", "nlp_g", "nlp_grad_f", "nlp_jac_g", "nlp_hess_l", "nlp_grad")
"""The functions of an IPOPT ``nlpsol`` that ``generate_nlp`` puts in the library beside ``nlp`` itself: objective,
constraints, objective gradient, constraint Jacobian, Lagrangian Hessian, and the gradient of the Lagrangian
(IPOPT's final multipliers)."""


def generate_nlp(nlp: dict, solver: ca.Function) -> str:
    """C source of the NLP ``nlp`` ({"x", "p", "f", "g"}) as ``casadi.nlpsol(name, "ipopt", library)`` loads it:
    the function ``nlp`` (x, p) -> (f, g) and ``solver``'s derivative functions (NLP_FUNCTIONS; ``solver`` an IPOPT
    nlpsol of ``nlp``, whose functions were built with it). The same NLP gives the same source (the cache key)."""
    cg = ca.CodeGenerator("nlp.c", CODEGEN_OPTIONS)
    cg.add(ca.Function("nlp", [nlp["x"], nlp["p"]], [nlp["f"], nlp["g"]], ["x", "p"], ["f", "g"]))
    for name in NLP_FUNCTIONS:
        if solver.has_function(name):
            cg.add(solver.get_function(name))
    return cg.dump()


def compiled_nlp(nlp: dict, solver: ca.Function, label: str = "NLP") -> tuple[str, dict[str, Any]]:
    """The compiled library of ``nlp`` (``generate_nlp``) from the cache, compiling it if it is missing or damaged,
    checked to load as an IPOPT nlpsol. Returns (library path, record: route "nlp", library, compiled_now,
    compile_time_s, time_s: generation, checks, compilation and the load check). Not memoised: a caller keeps
    what it builds (the planners' transcription cache). Raises ``JitError`` or ``workbench.errors.CacheError``."""
    if compiler() is None:
        raise JitError("no C compiler (cc, gcc or clang) on PATH")
    start = time.perf_counter()
    source = generate_nlp(nlp, solver)
    lib, built = library(source, label)
    try:
        ca.nlpsol("nlp_check", "ipopt", str(lib), {"print_time": False})
    except RuntimeError as exc:  # passed its checksum but does not load: once more
        LOG.warning("the cached library %s does not load (%s); compiling it again", lib, _last_line(exc))
        _discard(lib)
        lib, built = library(source, label)
        try:
            ca.nlpsol("nlp_check", "ipopt", str(lib), {"print_time": False})
        except RuntimeError as exc2:
            raise JitError(f"the compiled library {lib} does not load: {_last_line(exc2)}") from None
    return str(lib), {"route": "nlp", "library": str(lib), "compiled_now": built,
                      "compile_time_s": _LAST_COMPILE_S if built else 0.0,
                      "time_s": round(time.perf_counter() - start, 3)}


def generate(f: ca.Function) -> str:
    """C source of ``f`` and its derivative functions ``fwd1_``, ``adj1_``, ``fwd1_adj1_`` (module doc)."""
    rev = f.reverse(1)
    cg = ca.CodeGenerator(f"{f.name()}.c", CODEGEN_OPTIONS)
    for g in (f, f.forward(1), rev, rev.forward(1)):
        cg.add(g)
    return cg.dump()


def compiler_identity(cc: str) -> str:
    """``cc``'s real path and the first line of ``cc --version`` (part of the cache key)."""
    if cc not in _COMPILER_IDS:
        try:
            out = subprocess.run([cc, "--version"], capture_output=True, text=True, timeout=60, check=False)
            first = (out.stdout or out.stderr).strip().splitlines()[:1]
        except (OSError, subprocess.SubprocessError) as exc:
            raise JitError(f"cannot run the C compiler {cc}: {exc}") from None
        _COMPILER_IDS[cc] = f"{os.path.realpath(cc)} {first[0] if first else ''}"
    return _COMPILER_IDS[cc]


def source_key(source: str, cc: str) -> str:
    """The cache key (hex sha256) of C ``source`` compiled by ``cc`` (module doc)."""
    h = hashlib.sha256()
    for part in (FORMAT, getattr(ca, "__version__", ""), compiler_identity(cc), FLAGS):
        h.update(repr(part).encode() + b"\0")
    h.update(source.encode())
    return h.hexdigest()


def library(source: str, label: str = "zone constraints") -> tuple[Path, bool]:
    """The compiled library of C ``source`` from the cache, compiling it if it is missing or damaged.

    Returns (path, compiled now). Raises ``JitError`` (no compiler, the compiler failed) or
    ``workbench.errors.CacheError`` (the cache folder or the file is not private)."""
    cc = compiler()
    if cc is None:
        raise JitError("no C compiler (cc, gcc or clang) on PATH")
    folder = cache.cache_dir(KIND)
    key = source_key(source, cc)
    _sweep_once(folder)
    lib = folder / f"{key[:40]}.so"
    built = False
    if not _valid(lib, key, quiet=True):
        with _build_lock(folder):
            if not _valid(lib, key):  # another process may have built it while this one waited
                _build(source, lib, key, cc, label, folder)
                built = True
    with contextlib.suppress(OSError):
        os.utime(lib)  # least recently used goes first when the cache is full
    return lib, built


# ---------------------------------------------------------------------------------------------- internals
def _last_line(exc: BaseException) -> str:
    text = str(exc).strip()
    return text.splitlines()[-1][:300] if text else type(exc).__name__


def _manifest(lib: Path) -> Path:
    return lib.with_suffix(".json")


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _valid(lib: Path, key: str, quiet: bool = False) -> bool:
    """Whether ``lib`` is a whole, private entry for ``key`` (ownership, mode, size and sha256 of its manifest).
    A foreign or group-writable file raises ``CacheError`` (refused, not rebuilt over); a damaged entry is
    reported (unless ``quiet``: outside the lock a build may be half-way) and left for the rebuild."""
    if not lib.exists():
        return False
    cache.check_file(lib)
    try:
        cache.check_file(_manifest(lib))
        meta = json.loads(_manifest(lib).read_text(encoding="utf-8"))
        ok = (meta.get("format") == FORMAT and meta.get("key") == key and meta.get("bytes") == lib.stat().st_size
              and meta.get("sha256") == _sha256(lib))
    except (OSError, ValueError, CacheError, AttributeError):
        ok = False
    if not ok and not quiet:
        LOG.warning("the cached library %s is incomplete or damaged (no matching manifest); compiling it again", lib)
    return ok


@contextlib.contextmanager
def _build_lock(folder: Path):
    with cache.locked(folder, blocking=False) as got:
        if got:
            yield
            return
    LOG.info("waiting for another workbench process that is compiling into %s", folder)
    with cache.locked(folder):
        yield


def _sweep_once(folder: Path) -> None:
    """Once per process and folder: if no build runs (the lock is free), remove what killed builds left."""
    if folder in _SWEPT:
        return
    _SWEPT.add(folder)
    with cache.locked(folder, blocking=False) as got:
        if got:
            for path in cache.remove_stale(folder, (BUILD_PREFIX,)):
                LOG.debug("removed %s, left by an interrupted build", path)


def _expected_seconds(folder: Path, c_bytes: int) -> int:
    """The expected compile time (s, rounded up to 5 s) from the newest manifest's rate, else the default."""
    rate, newest = DEFAULT_RATE_BPS, 0.0
    for meta_path in folder.glob("*.json"):
        try:
            meta = json.loads(meta_path.read_text(encoding="utf-8"))
            mtime = meta_path.stat().st_mtime
            if mtime > newest and meta.get("compile_s", 0) > 0 and meta.get("c_bytes", 0) > 0:
                newest, rate = mtime, meta["c_bytes"] / meta["compile_s"]
        except (OSError, ValueError, AttributeError, TypeError):
            continue
    return 5 * max(1, -(-int(c_bytes / rate) // 5))


def _build(source: str, lib: Path, key: str, cc: str, label: str, folder: Path) -> None:
    """Compile ``source`` and install the entry ``lib`` (the caller holds the folder's lock)."""
    global COMPILES, _LAST_COMPILE_S
    for path in cache.remove_stale(folder, (BUILD_PREFIX,)):
        LOG.debug("removed %s, left by an interrupted build", path)
    build = Path(tempfile.mkdtemp(prefix=BUILD_PREFIX, dir=folder))
    try:
        src = build / "zone.c"
        src.write_text(source, encoding="utf-8")
        LOG.info("compiling the %s to C (about %d s, once; cached in %s)", label,
                 _expected_seconds(folder, len(source)), folder)
        out = build / "zone.so"
        cmd = [cc, *FLAGS, "-o", out.name, src.name]  # relative names: the library does not record the folder
        env = dict(os.environ, TMPDIR=str(build))  # the compiler's own temporaries stay in the private folder
        start = time.perf_counter()
        try:
            proc = subprocess.run(cmd, cwd=build, env=env, capture_output=True, text=True,
                                  timeout=COMPILE_TIMEOUT_S, check=False, shell=False)
        except subprocess.TimeoutExpired:
            raise JitError(f"{os.path.basename(cc)} did not finish within {COMPILE_TIMEOUT_S:.0f} s") from None
        except OSError as exc:
            raise JitError(f"cannot run the C compiler {cc}: {exc.strerror or exc}") from None
        seconds = time.perf_counter() - start
        if proc.returncode != 0 or not out.exists():
            last = (proc.stderr or proc.stdout).strip().splitlines()[-1:] or ["no output"]
            raise JitError(f"{os.path.basename(cc)} failed (exit {proc.returncode}): {last[0][:200]}")
        COMPILES += 1
        _LAST_COMPILE_S = round(seconds, 3)
        os.chmod(out, 0o700)
        meta = {"format": FORMAT, "key": key, "label": label, "sha256": _sha256(out), "bytes": out.stat().st_size,
                "c_bytes": len(source), "compile_s": round(seconds, 3), "compiler": compiler_identity(cc),
                "flags": list(FLAGS), "casadi": getattr(ca, "__version__", ""), "created_unix": round(time.time(), 3)}
        # manifest first, then the library: a kill in between leaves a manifest without its library (rebuilt)
        cache.write_atomic(_manifest(lib), (json.dumps(meta, indent=1) + "\n").encode())
        os.replace(out, lib)  # same folder tree: atomic; a process that has the old file loaded keeps it
        LOG.debug("compiled %s in %.1f s", lib, seconds)
    finally:
        shutil.rmtree(build, ignore_errors=True)
    _prune(folder, keep=lib)


def _discard(lib: Path) -> None:
    for path in (_manifest(lib), lib):
        with contextlib.suppress(OSError):
            path.unlink()


def _prune(folder: Path, keep: Path) -> None:
    """Remove the least recently used libraries beyond ``MAX_ENTRIES`` (a process that has one loaded keeps it)."""
    dated = []
    for p in folder.glob("*.so"):
        with contextlib.suppress(OSError):
            if p != keep:
                dated.append((p.stat().st_mtime, p))
    for _, old in sorted(dated, reverse=True)[MAX_ENTRIES - 1:]:
        _discard(old)
