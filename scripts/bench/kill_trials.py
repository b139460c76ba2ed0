"""SIGKILL a running job at random moments and check that nothing is lost.

    .venv/bin/python scripts/bench/kill_trials.py [--trials 20] [--ranks 2 4] [--seed 0]
        [--end-s 1.5] [--out runs/kill] [--md docs/kill_trials.md]

The scene is the restart tests' 6 m channel (tests/restart/channel_restart.toml:
inflow, outflow, the density filter and the re-initialisation all active),
run to ``--end-s`` with a checkpoint every 100 steps.  One run goes through
uninterrupted (on the first rank count).  Then each trial, on the rank
counts in turn:

1. starts ``mpiexec -n R mpisph run`` in its own process group and, at a
   moment drawn uniformly from the first 90 % of the run's duration
   (measured on the uninterrupted run), SIGKILLs the whole group (launcher and ranks);
2. checks the folder the kill left: ``profiles.h5`` opens and every record
   it counts is finite; the newest checkpoint that checkpoint.valid accepts
   (if one was written) is readable, and every profile record up to the
   checkpoint's time equals the uninterrupted run's (relative 1e-10);
3. restarts from it (``--restart``; a kill before the first checkpoint is
   started again from scratch with ``--force``) and checks that the run
   completes with the uninterrupted run's records and last snapshot (the
   restart tests' comparison: relative 1e-10).

Prints one line a trial and a summary; exit 1 if any trial lost something.
"""
import argparse
import json
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))
from mpisph import checkpoint, readers  # noqa: E402
from mpisph.launch import mpiexec  # noqa: E402

SCENE = ROOT / "tests" / "restart" / "channel_restart.toml"
RTOL = 1e-10


def env():
    return dict(os.environ, NUMBA_NUM_THREADS="1", UCX_TLS=os.environ.get("UCX_TLS", "tcp,sm,self"),
                HYDRA_LAUNCHER=os.environ.get("HYDRA_LAUNCHER", "fork"))


def command(ranks, scene, *args):
    return [mpiexec(), "-n", str(ranks), sys.executable, "-m", "mpi4py", "-m", "mpisph", "run", str(scene),
            *[str(a) for a in args]]


def write_scene(folder, end_s):
    text = SCENE.read_text().replace("end_s = 0.6", f"end_s = {end_s:g}")
    if f"end_s = {end_s:g}" not in text:
        raise SystemExit(f"kill_trials.py: error: {SCENE} has no 'end_s = 0.6' to replace")
    folder.mkdir(parents=True, exist_ok=True)
    scene = folder / "scene.toml"
    scene.write_text(text)
    return scene


def run(ranks, scene, *args, timeout=900):
    t0 = time.perf_counter()
    r = subprocess.run(command(ranks, scene, *args), capture_output=True, text=True, env=env(), cwd=ROOT,
                       timeout=timeout)
    if r.returncode != 0:
        raise RuntimeError(f"{' '.join(command(ranks, scene, *args))} exited {r.returncode}: {r.stderr[-2000:]}")
    return time.perf_counter() - t0


def records(folder):
    """(time, {dataset: rows}) of the records profiles.h5 counts."""
    d = readers.profiles(folder / "profiles.h5")
    return d["time"], {n: d[n] for n in ("depth", "velocity", "discharge")}


def last_snapshot(folder):
    t, snap = readers.snapshots(folder / "snapshots.h5", ("id", "x", "y", "vx", "vy", "rho"), last=1)[0]
    o = np.argsort(snap["id"])
    return t, {k: a[o] for k, a in snap.items()}


def same(a, b):
    return a.shape == b.shape and bool(np.allclose(a, b, rtol=RTOL, atol=RTOL * max(1.0, np.nanmax(np.abs(a))),
                                                   equal_nan=True))


def check_left(folder, through):
    """What the kill left: (problems, checkpoint time or None)."""
    problems = []
    ck = checkpoint.latest(folder)
    try:
        t, rec = records(folder)
    except (OSError, KeyError):
        # killed while the file was being made: a loss only if a checkpoint promised records
        if ck is not None and checkpoint.valid(ck):
            return [f"profiles.h5 unreadable beside the valid {ck.name}"], checkpoint.read(ck)[0]["t"]
        return [], None
    if not np.all(np.isfinite(t)):
        problems.append("a counted profile record has a non-finite time")
    if ck is None:
        return problems, None
    if not checkpoint.valid(ck):
        return problems + [f"{ck.name} is not valid"], None
    t_ck = checkpoint.read(ck)[0]["t"]
    tt, trec = through
    keep = tt <= t_ck + 1e-12
    if (t <= t_ck + 1e-12).sum() != keep.sum():
        problems.append(f"{(t <= t_ck + 1e-12).sum()} records up to the checkpoint's t = {t_ck:.4f} s, "
                        f"the uninterrupted run has {keep.sum()}")
    else:
        for n in rec:
            if not same(rec[n][:keep.sum()], trec[n][keep]):
                problems.append(f"profiles {n} up to the checkpoint differ from the uninterrupted run")
    return problems, t_ck


def check_complete(folder, through_folder):
    problems = []
    if json.loads((folder / "run.json").read_text())["status"] != "complete":
        problems.append("run.json does not say complete")
    (ta, ra), (tb, rb) = records(folder), records(through_folder)
    if not same(ta, tb) or any(not same(ra[n], rb[n]) for n in ra):
        problems.append("the completed profiles differ from the uninterrupted run")
    (sa, pa), (sb, pb) = last_snapshot(folder), last_snapshot(through_folder)
    if sa != sb or not np.array_equal(pa["id"], pb["id"]) or any(not same(pa[k], pb[k]) for k in pa if k != "id"):
        problems.append("the last snapshot differs from the uninterrupted run")
    return problems


def trial(ranks, scene, folder, kill_after_s, through_folder, through):
    """One kill and restart; returns a dict with the trial's findings."""
    p = subprocess.Popen(command(ranks, scene, "--out", folder, "--force", "--checkpoint-steps", 100),
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env(), cwd=ROOT,
                         start_new_session=True)
    time.sleep(kill_after_s)
    finished = p.poll() is not None
    try:
        os.killpg(p.pid, signal.SIGKILL)
    except ProcessLookupError:        # the whole job had already ended
        finished = True
    p.wait(timeout=60)
    out = dict(ranks=ranks, kill_s=kill_after_s, finished=finished)
    if not (folder / "profiles.h5").exists():
        out.update(t_ck=None, problems=[], note="killed before profiles.h5 was made")
        run(ranks, scene, "--out", folder, "--force")
    else:
        problems, t_ck = check_left(folder, through)
        out.update(t_ck=t_ck, problems=problems)
        if t_ck is None:
            run(ranks, scene, "--out", folder, "--force")
        else:
            run(ranks, scene, "--restart", folder)
    out["problems"] += check_complete(folder, through_folder)
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--trials", type=int, default=20)
    ap.add_argument("--ranks", type=int, nargs="+", default=[2, 4])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--end-s", type=float, default=1.5)
    ap.add_argument("--out", type=Path, default=Path("runs/kill"))
    a = ap.parse_args(argv)
    rng = random.Random(a.seed)
    scene = write_scene(a.out, a.end_s)
    through_folder = a.out / "through"
    wall = run(a.ranks[0], scene, "--out", through_folder, "--force", "--checkpoint-steps", 100)
    through = records(through_folder)
    print(f"uninterrupted: {wall:.1f} s on {a.ranks[0]} ranks, {len(through[0])} records", flush=True)
    lost = 0
    for i in range(a.trials):
        ranks = a.ranks[i % len(a.ranks)]
        r = trial(ranks, scene, a.out / f"trial{i:02d}", rng.uniform(0.0, 0.9 * wall), through_folder, through)
        lost += bool(r["problems"])
        ck = "none" if r["t_ck"] is None else f"t = {r['t_ck']:.3f} s"
        print(f"trial {i:2d}: {ranks} ranks, killed after {r['kill_s']:5.1f} s"
              f"{' (had finished)' if r['finished'] else ''}, checkpoint {ck}: "
              f"{'; '.join(r['problems']) or 'nothing lost, restart complete'}", flush=True)
    print(f"{a.trials} trials, {lost} lost something")
    return 1 if lost else 0


if __name__ == "__main__":
    sys.exit(main())
