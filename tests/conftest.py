"""Shared helpers: run scenes in-process (one rank) or under mpiexec.

Every subprocess a test starts runs under a time limit, and its duration is
recorded against that limit: the end of the run lists the tightest margins
(limit / duration), so that a CI log shows how much slower a machine could
be before a test times out (the aim: every limit >= 4x the duration).
"""
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from mpisph.launch import mpiexec

ROOT = Path(__file__).resolve().parents[1]
CASES = ROOT / "cases"
REFERENCE = CASES / "reference"
PY = sys.executable
MARGIN_GOAL = 4.0
_margins = []          # (test, what, seconds, limit)


def record_margin(what, seconds, limit):
    """Note that a subprocess of the running test took ``seconds`` under a ``limit``."""
    test = os.environ.get("PYTEST_CURRENT_TEST", "?").rsplit(" ", 1)[0]
    _margins.append((test, what, float(seconds), float(limit)))


def timed_run(cmd, limit, what, backstop=0, **kw):
    """subprocess.run(cmd, capture_output=True, text=True) killed after
    ``limit + backstop`` seconds; its duration is recorded against ``limit``."""
    t0 = time.perf_counter()
    try:
        return subprocess.run(cmd, capture_output=True, text=True, timeout=limit + backstop, **kw)
    finally:
        record_margin(what, time.perf_counter() - t0, limit)


def pytest_sessionstart(session):
    """Fill numba's cache before any test runs a kernel (``mpisph warmup``, in
    a subprocess: seconds when the cache is already full).  The pair loops
    give other last bits in a process that compiles them than in one that
    loads them from the cache (tests/test_kernels.py,
    ``test_pair_loops_compiled_afresh_equal_loaded_from_cache``), so the
    runs a bitwise test compares must all load them."""
    if os.environ.get("MPISPH_NOJIT", "0") not in ("", "0"):
        return
    _warm()


_SOURCES = {}           # the hash of mpisph's sources the cache was warmed for (mpisph.jit.source_hash)
_MOVED = []             # tests before which the sources had changed


def _warm():
    from mpisph.jit import source_hash
    env = dict(os.environ, NUMBA_NUM_THREADS="1")
    subprocess.run([PY, "-m", "mpisph", "warmup"], cwd=ROOT, env=env, check=True, timeout=1800,
                   capture_output=True)
    _SOURCES["hash"] = source_hash()


@pytest.fixture(autouse=True)
def _sources_unchanged(request):
    """An edit of mpisph during the suite moves the cache folder (mpisph.jit):
    the next run would compile what the last one loaded.  Noticed before each
    test: the new folder is warmed first (so the runs a test compares load),
    and the end of the run names the tests it happened before."""
    if "hash" in _SOURCES:
        from mpisph.jit import source_hash
        if source_hash() != _SOURCES["hash"]:
            _MOVED.append(request.node.nodeid)
            _warm()
    yield


def pytest_terminal_summary(terminalreporter):
    tr = terminalreporter
    if _MOVED:
        tr.section("mpisph's sources changed during the run")
        tr.write_line(f"the numba cache was warmed again before {len(_MOVED)} test(s), first {_MOVED[0]}: "
                      f"an edit during a suite makes its bitwise comparisons mix sources")
    if not _margins:
        return
    rows = sorted(_margins, key=lambda r: r[3] / max(r[2], 1e-9))
    tight = [r for r in rows if r[3] < MARGIN_GOAL * r[2]]
    tr.section("subprocess time limits (tightest first)")
    tr.write_line(f"{len(rows)} subprocesses, {sum(r[2] for r in rows):.0f} s in all; "
                  f"{len(tight)} with a limit under {MARGIN_GOAL:g}x their duration")
    for test, what, sec, limit in rows[:10]:
        tr.write_line(f"  {limit / max(sec, 1e-9):7.1f}x  {sec:7.1f} s of {limit:5.0f} s  {test}  ({what})")


def script_path(name):
    """scripts/<name>.py, scripts/paper/<name>.py or scripts/bench/<name>.py."""
    for folder in ("", "paper", "bench"):
        path = ROOT / "scripts" / folder / f"{name}.py"
        if path.exists():
            return path
    raise FileNotFoundError(f"no script {name}.py under {ROOT / 'scripts'}")


def script(name):
    """A script (:func:`script_path`) loaded as a module (the scripts are not a package)."""
    import importlib.util
    spec = importlib.util.spec_from_file_location(name, script_path(name))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def run_scene(scene, t_end=None, max_steps=None, folder=None):
    """Run a Scene on this process (a one-rank decomposition); return the Simulation."""
    from decomposition.comm import SlabDecomposition, world
    from mpisph.simulation import Simulation
    comm = world()
    sim = Simulation(scene, SlabDecomposition.factory(comm), folder, log=None)
    sim.run(t_end=t_end, max_steps=max_steps, write=folder is not None)
    return sim


def mpirun(nranks, args, timeout=240, env=None):
    """``mpiexec -n N python -m mpi4py ARGS`` with a timeout; a hang is a failure."""
    e = dict(os.environ)
    e.update({"NUMBA_NUM_THREADS": "1", "UCX_TLS": e.get("UCX_TLS", "tcp,sm,self"),
              "HYDRA_LAUNCHER": e.get("HYDRA_LAUNCHER", "fork"), "MPIEXEC_TIMEOUT": str(timeout)})
    if env:
        e.update(env)
    cmd = [mpiexec(), "-n", str(nranks), PY, "-m", "mpi4py"] + [str(a) for a in args]
    what = f"mpiexec -n {nranks} " + " ".join(Path(str(a)).name for a in args[:3])
    try:
        # MPIEXEC_TIMEOUT ends a hung job; 30 s later the subprocess limit is the backstop
        return timed_run(cmd, timeout, what, backstop=30, env=e, cwd=ROOT)
    except subprocess.TimeoutExpired as exc:
        pytest.fail(f"mpiexec hung: {' '.join(cmd)}\n{exc.stdout}\n{exc.stderr}")


def mpirun_scene(d, folder, nranks, timeout=240):
    """Write the scene dict ``d`` to FOLDER/scene.toml, run it with ``mpisph run``
    on ``nranks`` ranks into FOLDER/run (which must succeed) and return that."""
    import tomli_w
    (folder / "scene.toml").write_text(tomli_w.dumps(d))
    r = mpirun(nranks, ["-m", "mpisph", "run", folder / "scene.toml", "--out", folder / "run"], timeout=timeout)
    assert r.returncode == 0, r.stdout + r.stderr
    return folder / "run"


def cli(args, timeout=120, cwd=None):
    """``python -m mpisph ARGS`` (one rank) as a subprocess."""
    e = dict(os.environ, NUMBA_NUM_THREADS="1")
    return timed_run([PY, "-m", "mpisph"] + [str(a) for a in args], timeout, f"mpisph {args[0]}",
                     env=e, cwd=cwd or ROOT)
