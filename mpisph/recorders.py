"""What a run records as it goes, behind one interface: snapshots, profiles, probes.

Each recorder owns its file writer (mpisph.output.SnapshotWriter,
mpisph.profiles.ProfileRecorder, mpisph.probes.ProbeRecorder) and its
schedule, and offers the run loop three calls:

* ``due(t)``: whether it records after the step that reached t (the same on
  every rank: it depends on t alone);
* ``write(t, step)``: record now (collective: every rank calls it);
* ``state()``: where it stands, for a checkpoint.

A checkpoint stores the recorders' states merged into one dict
(``meta["output"]``, :func:`output_state`: its keys have not changed since
the checkpoints were first written, so a restart reads older checkpoints),
and a restart hands that dict back to :func:`open_recorders`, each recorder
taking its own keys.  A new run writes each recorder's first record at the
start time.
"""
import math

from . import output

# the keys of meta["output"] with their values for a run without that recorder
NO_RECORDER = dict(snap_count=0, snap_index=[], next_snap=None, prof_count=0, next_prof=None, probes=None)


class Snapshots:
    """Particle snapshots every ``output.snapshot_interval_s`` (none after the first when 0)."""

    def __init__(self, sim, resume):
        sc, st = sim.scene, sim.stepper
        self.sim = sim
        self.writer = output.SnapshotWriter(sim.folder, sc, sim.decomp, sc.output.fields, sim.walls_global,
                                            resume=resume["snap_index"] if resume else None)
        self.interval = sc.output.snapshot_interval_s
        if resume is None:
            self.writer.write(st.t, st.step_count, sim.fluid_with_pressure())
        self.next = resume["next_snap"] if resume and resume["next_snap"] is not None else (
            st.t + self.interval if self.interval > 0 else math.inf)

    def due(self, t):
        return t >= self.next * (1 - 1e-12)

    def write(self, t, step):
        self.writer.write(t, step, self.sim.fluid_with_pressure())
        self.next += self.interval

    def last_time(self):
        """The time of the newest snapshot written."""
        return self.writer.index[-1][1]

    def state(self):
        w = self.writer
        return dict(snap_count=w.count, snap_index=[list(r) for r in w.index], next_snap=self.next)


class Profiles:
    """Longitudinal profiles every ``profiles.interval_s`` (mpisph.profiles)."""

    def __init__(self, sim, resume):
        from .profiles import ProfileRecorder
        sc, st = sim.scene, sim.stepper
        self.sim = sim
        self.recorder = ProfileRecorder(sim.folder, sc, sim.decomp, resume=resume["prof_count"] if resume else None,
                                        counters=sim.counters())
        self.interval = sc.profiles.interval_s
        if resume is None:
            self.recorder.record(st.t, sim.fluid, sim.counters())
        self.next = resume["next_prof"] if resume and resume["next_prof"] is not None else st.t + self.interval

    def due(self, t):
        return t >= self.next * (1 - 1e-12)

    def write(self, t, step):
        self.recorder.record(t, self.sim.fluid, self.sim.counters())
        self.next += self.interval

    def state(self):
        return dict(prof_count=self.recorder.count, next_prof=self.next)


class Probes:
    """Probes and gauges, each series on its own interval (mpisph.probes)."""

    def __init__(self, sim, resume):
        from .probes import ProbeRecorder
        sc, st = sim.scene, sim.stepper
        self.sim = sim
        self.recorder = ProbeRecorder(sim.folder, sc, sim.decomp, st.t, resume=resume.get("probes") if resume else None)
        self.recorder.maybe_record(st.t, sim.fluid)        # a restart: nothing is due at its checkpoint's t

    def due(self, t):
        return any(t >= nt * (1 - 1e-12) for nt in self.recorder.next)

    def write(self, t, step):
        self.recorder.maybe_record(t, self.sim.fluid)

    def state(self):
        return dict(probes=self.recorder.state())


def open_recorders(sim, resume=None):
    """The recorders the scene asks for, in the order they write after a step:
    snapshots always, profiles where ``profiles.interval_s`` > 0, probes where
    the scene has probes or gauges.  ``resume``: meta["output"] of the
    checkpoint a restart continues from."""
    sc = sim.scene
    out = [Snapshots(sim, resume)]
    if sc.profiles.interval_s > 0:
        out.append(Profiles(sim, resume))
    if sc.probes or sc.gauges:
        out.append(Probes(sim, resume))
    return out


def output_state(recorders):
    """meta["output"] of a checkpoint: every recorder's state, merged."""
    out = dict(NO_RECORDER)
    for r in recorders or ():
        out.update(r.state())
    return out
