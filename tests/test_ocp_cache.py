"""The private cache folder (``workbench.cache``) and the compiled zone constraint (``workbench/jit.py``).

What is checked (each test names its case):

- the cache folder and every parent it creates get mode 0700; a pre-created folder that is group-writable,
  owned by someone else (simulated with a monkeypatched ``os.getuid``) or a symbolic link is refused with a
  one-line ``CacheError`` naming the path; the override must be absolute and outside the checkout;
- atomic writes leave a whole private file or nothing; the build lock is exclusive; temporaries and build
  folders that a killed build left are removed on the next start;
- a small SX function compiled to C with its derivative functions agrees with the interpreted one in value,
  gradient and Hessian through CasADi's AD (to 1e-12: the same operations, compiled), is compiled once and
  then reused (the compile counter, not the wall time); a truncated, altered or manifest-less library is
  rebuilt, never loaded; a group/other-writable library file is refused; two processes that need the same
  library at once compile it once (the lock);
- through the planner: ``jit="on"``, ``"off"`` and ``"nlp"`` (the whole NLP compiled) give the same plan
  (iterations equal, J within 1e-9 s); ``"nlp"`` compiles once and loads from the disk cache after, and takes the
  zone library's route, once per structure and with a warning, when the NLP does not compile;
  an unusable cache with ``jit="auto"`` interprets with a warning, with ``jit="on"`` gives a FAILED plan
  naming the folder;
- ``workbench plan --method collocation`` with ``TMPDIR`` containing a space, ``;`` and ``touch PWNED``
  compiles (no shell: nothing is run, the file is not created), and a second process reuses the cache (no
  compilation note on stderr, ``stats.jit.compiled_now`` false).

The planner's cases use one target and 10 intervals; the zone constraint's library takes about 3 s to
compile into each test's fresh cache (measured on the 2-core machine), so the file stays in the default run.
"""

from __future__ import annotations

import json
import logging
import os
import stat
import subprocess
import sys
import textwrap

import casadi as ca
import numpy as np
import pytest

from conftest import ROOT
from methods.ocp import transcription
from methods.ocp.planner import Collocation
from workbench import cache, jit
from workbench.errors import CacheError
from workbench.plan import PlanStatus

needs_cc = pytest.mark.skipif(not jit.available(), reason="no C compiler on PATH")


@pytest.fixture
def cache_root(tmp_path, monkeypatch):
    """A fresh cache root (not yet created) in WORKBENCH_CACHE_DIR; the in-process memos are reset."""
    root = tmp_path / "made" / "cache"
    monkeypatch.setenv(cache.ENV_VAR, str(root))
    jit._FUNCTIONS.clear()
    jit._SWEPT.clear()
    jit._FAILED.clear()
    transcription.clear_cache()
    yield root
    jit._FUNCTIONS.clear()
    jit._SWEPT.clear()
    jit._FAILED.clear()
    transcription.clear_cache()  # no later test may reuse a solver whose library lived here


def _mode(path) -> int:
    return stat.S_IMODE(os.lstat(path).st_mode)


# ------------------------------------------------------------------------------------------ the folder
def test_cache_folders_are_created_private(cache_root):
    path = cache.cache_dir("casadi")
    assert path == cache_root / "casadi"
    for folder in (cache_root.parent, cache_root, path):  # the parent "made" was created too
        assert folder.is_dir() and _mode(folder) == 0o700, (folder, oct(_mode(folder)))


def test_group_writable_folder_is_refused(cache_root):
    cache_root.mkdir(parents=True)
    os.chmod(cache_root, 0o770)
    with pytest.raises(CacheError, match="writable by group or others") as err:
        cache.cache_dir("casadi")
    assert str(cache_root) in str(err.value) and "\n" not in str(err.value)
    assert not (cache_root / "casadi").exists()


def test_foreign_owned_folder_is_refused(cache_root, monkeypatch):
    cache_root.mkdir(parents=True, mode=0o700)
    real = os.getuid()
    monkeypatch.setattr(os, "getuid", lambda: real + 4242)  # the folder now belongs to "someone else"
    with pytest.raises(CacheError, match="owned by uid") as err:
        cache.cache_dir("casadi")
    assert "refus" in str(err.value) or "neither you nor root" in str(err.value)


def test_symlinked_folder_is_refused(cache_root, tmp_path):
    target = tmp_path / "elsewhere"
    target.mkdir(mode=0o700)
    cache_root.parent.mkdir(mode=0o700)
    cache_root.symlink_to(target)
    with pytest.raises(CacheError, match="symbolic link"):
        cache.cache_dir("casadi")


def test_override_must_be_absolute_and_outside_the_checkout(monkeypatch):
    monkeypatch.setenv(cache.ENV_VAR, "relative/cache")
    with pytest.raises(CacheError, match="absolute"):
        cache.cache_dir("casadi")
    monkeypatch.setenv(cache.ENV_VAR, str(ROOT / "cache"))
    with pytest.raises(CacheError, match="inside the source tree"):
        cache.cache_dir("casadi")
    monkeypatch.delenv(cache.ENV_VAR)
    assert cache.CHECKOUT not in cache.cache_root().parents  # the platform's folder is outside too


@pytest.mark.parametrize("bad", ["", "..", "a/b", "."])
def test_folder_names_are_plain(cache_root, bad):
    with pytest.raises(ValueError):
        cache.cache_dir(bad)


def test_atomic_writes_are_private_and_whole(cache_root):
    folder = cache.cache_dir("dp")
    path = cache.write_atomic(folder / "table.bin", b"x" * 1000)
    assert path.read_bytes() == b"x" * 1000 and _mode(path) == 0o600
    with pytest.raises(RuntimeError):
        with cache.atomic_output(folder / "other.bin") as tmp:
            tmp.write_bytes(b"half")
            raise RuntimeError("killed half-way")
    assert sorted(p.name for p in folder.iterdir()) == ["table.bin"]


def test_the_build_lock_is_exclusive(cache_root):
    folder = cache.cache_dir("casadi")
    with cache.locked(folder) as first:
        assert first
        with cache.locked(folder, blocking=False) as second:  # flock: another open file description
            assert not second
    with cache.locked(folder, blocking=False) as again:
        assert again


def test_stale_temporaries_are_removed(cache_root):
    folder = cache.cache_dir("casadi")
    (folder / ".abc.so.x1y2.tmp").write_bytes(b"half")
    (folder / "build-dead").mkdir()
    (folder / "build-dead" / "nlp.c").write_text("int x;")
    (folder / "keep.so").write_bytes(b"whole")
    removed = cache.remove_stale(folder, ("build-",))
    assert sorted(p.name for p in removed) == [".abc.so.x1y2.tmp", "build-dead"]
    assert sorted(p.name for p in folder.iterdir()) == ["keep.so"]


# ------------------------------------------------------------------------------- compiled functions
def _tiny(c: float = 3.0) -> ca.Function:
    """A small SX function of two inputs with nonzero first and second derivatives (c makes distinct ones)."""
    x = ca.SX.sym("x", 3)
    p = ca.SX.sym("p", 2)
    out = ca.sin(x[0]) * x[1] + p[0] * x[2] ** 2 + c * ca.exp(-p[1] * x[0] * x[2])
    return ca.Function(f"tiny{int(c * 10)}", [x, p], [out], ["x", "p"], ["c"])


def _derivatives(f: ca.Function, x0, p0) -> list[np.ndarray]:
    """Value, gradient and Hessian in x through CasADi's AD of ``f`` called from MX (as inside an NLP)."""
    x = ca.MX.sym("x", 3)
    p = ca.MX.sym("p", 2)
    y = f(x, p)
    h, g = ca.hessian(y, x)
    return [np.asarray(v) for v in ca.Function("d", [x, p], [y, g, h])(x0, p0)]


@needs_cc
def test_compiled_function_agrees_with_the_interpreted_one_and_is_reused(cache_root):
    f = _tiny()
    before = jit.COMPILES
    g, record = jit.compiled(f, ("tiny", 1))
    assert record["route"] == "compiled" and record["compiled_now"] and jit.COMPILES == before + 1
    assert _mode(record["library"]) == 0o700 and g.name() == f.name()
    for x0, p0 in [([0.3, -1.2, 2.0], [0.5, 0.1]), ([-2.0, 0.7, -0.4], [1.5, -0.3])]:
        for a, b in zip(_derivatives(g, x0, p0), _derivatives(f, x0, p0), strict=True):
            np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12)  # the same operations, compiled
    again, rec2 = jit.compiled(f, ("tiny", 1))  # memoised in the process
    assert again is g and not rec2["compiled_now"]
    jit._FUNCTIONS.clear()  # as in a new process: found on disk, checked, loaded, not compiled
    _, rec3 = jit.compiled(f, ("tiny", 1))
    assert not rec3["compiled_now"] and rec3["library"] == record["library"] and jit.COMPILES == before + 1


@needs_cc
@pytest.mark.parametrize("damage", ["truncate", "flip", "no_manifest"])
def test_damaged_library_is_rebuilt_not_loaded(cache_root, damage, caplog):
    source = jit.generate(_tiny(c=4.0 + len(damage)))  # a library no process has loaded (one loaded is never
    lib, built = jit.library(source)                   # rewritten in place: every write is a rename)
    assert built
    data = lib.read_bytes()
    if damage == "truncate":
        lib.write_bytes(data[: len(data) // 2])
    elif damage == "flip":
        lib.write_bytes(data[:-100] + bytes([data[-100] ^ 0xFF]) + data[-99:])
    else:
        lib.with_suffix(".json").unlink()
    before = jit.COMPILES
    with caplog.at_level(logging.WARNING, logger="workbench"):
        lib2, built2 = jit.library(source)
    assert built2 and jit.COMPILES == before + 1 and lib2 == lib
    assert "incomplete or damaged" in caplog.text
    assert jit._valid(lib, jit.source_key(source, jit.compiler()))  # whole again, as its manifest says
    g = ca.external(_tiny(c=4.0 + len(damage)).name(), str(lib))
    assert np.isfinite(float(g([0.1, 0.2, 0.3], [1.0, 1.0]))).all()


@needs_cc
def test_foreign_writable_library_file_is_refused(cache_root):
    source = jit.generate(_tiny(c=5.5))
    lib, _ = jit.library(source)
    os.chmod(lib, 0o772)
    with pytest.raises(CacheError, match="writable by group or others"):
        jit.library(source)


@needs_cc
def test_leftovers_of_a_killed_build_are_removed_on_the_next_start(cache_root):
    folder = cache.cache_dir(jit.KIND)
    (folder / "build-killed").mkdir()
    (folder / "build-killed" / "zone.c").write_text("/* half */")
    (folder / ".0123.json.abcdefgh.tmp").write_text("{")
    jit.library(jit.generate(_tiny(c=7.1)))
    names = {p.name for p in folder.iterdir()}
    assert not any(n.startswith(jit.BUILD_PREFIX) or n.endswith(".tmp") for n in names), names
    assert sum(n.endswith(".so") for n in names) == 1


@needs_cc
def test_two_processes_building_the_same_library_compile_it_once(cache_root):
    script = textwrap.dedent("""
        import casadi as ca
        from workbench import jit
        x = ca.SX.sym("x", 3); p = ca.SX.sym("p", 2)
        f = ca.Function("race", [x, p], [ca.sin(x[0]) * p[1] + ca.exp(x[2] * p[0])])
        lib, built = jit.library(jit.generate(f))
        print(jit.COMPILES, lib)
    """)
    env = dict(os.environ, PYTHONPATH=str(ROOT), WORKBENCH_CACHE_DIR=str(cache_root))
    procs = [subprocess.Popen([sys.executable, "-c", script], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              text=True) for _ in range(2)]
    outs = [p.communicate(timeout=300) for p in procs]
    assert all(p.returncode == 0 for p in procs), [o[1] for o in outs]
    counts = sorted(int(o[0].split()[0]) for o in outs)
    paths = {o[0].split()[1] for o in outs}
    assert counts == [0, 1], outs  # one compiled; the other waited for the lock and loaded it (or came later)
    assert len(paths) == 1
    entries = sorted(p.name for p in (cache_root / jit.KIND).iterdir() if not p.name.startswith("."))
    assert len(entries) == 2 and entries[0].endswith(".json") and entries[1].endswith(".so"), entries


@needs_cc
def test_a_failing_compiler_interprets_with_auto_and_raises_with_on(cache_root, monkeypatch, caplog):
    monkeypatch.setattr(jit, "FLAGS", (*jit.FLAGS, "-fno-such-option-anywhere"))  # the compiler exits 1
    f = _tiny(c=8.8)
    with caplog.at_level(logging.WARNING, logger="workbench"):
        g, record = jit.compiled_or_interpreted(f, "auto", ("tiny", 8.8))
    assert g is f and record["route"] == "interpreted" and "failed (exit" in record["fallback"]
    assert "interpreting them instead" in caplog.text
    assert not list((cache_root / jit.KIND).glob("*.so"))  # nothing half-built is left to load
    assert not any(p.name.startswith(jit.BUILD_PREFIX) for p in (cache_root / jit.KIND).iterdir())
    with pytest.raises(jit.JitError, match="failed \\(exit"):
        jit.compiled_or_interpreted(f, "on", ("tiny", 8.8))


# ------------------------------------------------------------------------------ through the planner
ONE_TARGET = [{"id": 1, "bearing_deg": 0.0, "distance_nm": 10.5, "course_deg": 180.0, "speed_kn": 15.0}]


@needs_cc
def test_unusable_cache_interprets_with_auto_and_fails_with_on(cache_root, make_problem, caplog):
    cache_root.mkdir(parents=True)
    os.chmod(cache_root, 0o777)
    problem = make_problem(targets=ONE_TARGET, shape="ellipse")
    with caplog.at_level(logging.WARNING, logger="workbench"):
        plan = Collocation.with_options(n_intervals=10, init="straight", jit="auto").solve(problem)
    assert plan.status is PlanStatus.OPTIMAL
    assert plan.stats["jit"]["route"] == "interpreted" and str(cache_root) in plan.stats["jit"]["fallback"]
    assert "interpreting them instead" in caplog.text and str(cache_root) in caplog.text
    failed = Collocation.with_options(n_intervals=10, init="straight", jit="on").solve(problem)
    assert failed.status is PlanStatus.FAILED
    assert "writable by group or others" in failed.message and str(cache_root) in failed.message


@needs_cc
def test_jit_on_and_off_give_the_same_plan(cache_root, make_problem):
    problem = make_problem(targets=ONE_TARGET, shape="ellipse")
    on = Collocation.with_options(n_intervals=10, init="straight", jit="on").solve(problem)
    off = Collocation.with_options(n_intervals=10, init="straight", jit="off").solve(problem)
    assert on.stats["jit"]["route"] == "compiled" and off.stats["jit"]["route"] == "interpreted"
    assert on.status is off.status is PlanStatus.OPTIMAL and on.iterations == off.iterations
    assert on.J_s == pytest.approx(off.J_s, abs=1e-9)  # same operations compiled: the same iterates


@needs_cc
def test_jit_nlp_compiles_the_whole_nlp_once_and_gives_the_plan_of_auto(cache_root, make_problem):
    """The whole NLP compiled (jit="nlp") evaluates the same operations as the zone library route: the same
    iterations and J within 1e-9 s (measured: equal states at 12 intervals on Table 1); a second planner of the same
    structure in the process reuses the built solver, and after the transcription cache is cleared (a new process)
    the library comes from the disk cache: generated and loaded, not compiled."""
    problem = make_problem(targets=ONE_TARGET, shape="ellipse")
    auto = Collocation.with_options(n_intervals=10, init="straight", jit="auto").solve(problem)
    before = jit.COMPILES
    nlp = Collocation.with_options(n_intervals=10, init="straight", jit="nlp").solve(problem)
    assert jit.COMPILES == before + 1
    record = nlp.stats["jit"]
    assert record["route"] == "nlp" and record["compiled_now"] and record["library"].startswith(str(cache_root))
    assert nlp.status is auto.status is PlanStatus.OPTIMAL and nlp.iterations == auto.iterations
    assert nlp.J_s == pytest.approx(auto.J_s, abs=1e-9)
    again = Collocation.with_options(n_intervals=10, init="straight", jit="nlp").solve(problem)
    assert not again.stats["solver_built"] and not again.stats["jit"]["compiled_now"]
    transcription.clear_cache()
    loaded = Collocation.with_options(n_intervals=10, init="straight", jit="nlp").solve(problem)
    assert jit.COMPILES == before + 1 and loaded.stats["jit"]["library"] == record["library"]
    assert loaded.J_s == nlp.J_s


@needs_cc
def test_jit_nlp_takes_the_zone_library_route_when_the_nlp_does_not_compile(cache_root, make_problem, monkeypatch,
                                                                             caplog):
    from methods.ocp import planner

    monkeypatch.setattr(planner, "_NLP_FAILED", {})
    real = jit.library

    def no_nlp(source, label="zone constraints"):
        if "NLP" in label:
            raise jit.JitError("cc failed (exit 1): simulated")
        return real(source, label)

    monkeypatch.setattr(jit, "library", no_nlp)
    problem = make_problem(targets=ONE_TARGET, shape="ellipse")
    with caplog.at_level(logging.WARNING, logger="workbench"):
        plan = Collocation.with_options(n_intervals=10, init="straight", jit="nlp").solve(problem)
    assert plan.status is PlanStatus.OPTIMAL
    assert plan.stats["jit"]["route"] == "compiled" and "simulated" in plan.stats["jit"]["nlp_fallback"]
    assert "could not compile the collocation NLP" in caplog.text
    assert len(planner._NLP_FAILED) == 1  # not tried again for this structure in this process


SCENARIO_ONE_TARGET = """\
name = "head_on_small"
[own_ship]
preset = "container"
course_deg = 0.0
speed_kn = 20.0
[conditions]
visibility = "good"
safe_distance_nm = 0.5
[planning]
horizon_nm = 16.0
[[targets]]
id = 1
bearing_deg = 0.0
distance_nm = 10.5
course_deg = 180.0
speed_kn = 15.0
"""


@needs_cc
def test_cli_compiles_without_a_shell_whatever_tmpdir_and_a_second_process_reuses_it(tmp_path):
    (tmp_path / "s.toml").write_text(SCENARIO_ONE_TARGET)
    hostile = tmp_path / "a b;touch PWNED;c"  # a space and a command, as in issue 20 item 5
    hostile.mkdir()
    env = dict(os.environ, PYTHONPATH=str(ROOT), WORKBENCH_CACHE_DIR=str(tmp_path / "cache"), TMPDIR=str(hostile))
    cmd = [sys.executable, "-m", "workbench", "plan", "s.toml", "--method", "collocation", "--set", "n_intervals=10",
           "--set", "init=straight", "--out", "p.json"]

    first = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
    assert first.returncode == 0, first.stderr
    assert "compiling the zone constraints of the CasADi planners to C (about" in first.stderr
    stats = json.loads((tmp_path / "p.json").read_text())["stats"]["jit"]
    assert stats["route"] == "compiled" and stats["compiled_now"]
    assert not list(tmp_path.rglob("PWNED")) and not os.path.exists("PWNED")

    second = subprocess.run(cmd + ["--force"], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
    assert second.returncode == 0, second.stderr
    assert "compiling" not in second.stderr
    stats2 = json.loads((tmp_path / "p.json").read_text())["stats"]["jit"]
    assert stats2["route"] == "compiled" and not stats2["compiled_now"] and stats2["library"] == stats["library"]
    assert not list(tmp_path.rglob("PWNED"))
