"""Running the points of a sweep: one granflowd process per point.

Directory layout of a sweep DIR:

    DIR/sweep.yaml              copy of the sweep file
    DIR/sweep.json              the plan: points, their values, granflowd path
    DIR/base.yaml               the inline base scene, if the sweep has one
    DIR/sweep.sbatch            the Slurm array job template (--slurm; written once)
    DIR/slurm/                  job records (jobs.json), task lists, task logs
    DIR/points/<name>/scene.yaml      resolved scene (granflowd --check)
    DIR/points/<name>/status.json     PointStatus: state, exit status, last stderr line,
                                      wall seconds, attempts, host, Slurm task
    DIR/points/<name>/runner.lock     flock held by the process running the point
    DIR/points/<name>/lock            flock held by granflowd for its whole life
    DIR/points/<name>/done            written after a clean, complete exit 0
    DIR/points/<name>/results.h5, snapshots/, granflowd.out, granflowd.err

A point is running while either lock is held (flock(2); on NFS Linux maps it
to a POSIX byte-range lock, which the server arbitrates across nodes); a point
whose status.json says running but whose locks are free was interrupted.
"""

import dataclasses
import errno
import fcntl
import json
import math
import os
import shlex
import shutil
import signal
import socket
import struct
import subprocess
import sys
import threading
import time

import yaml


STOP_SIGNALS = (-signal.SIGTERM, -signal.SIGINT, -signal.SIGHUP, -signal.SIGKILL)
STATES = ("done", "running", "queued", "interrupted", "failed", "pending")


class RunError(Exception):
    pass


# ---------------------------------------------------------------- helpers

def write_json(path, obj):
    tmp = "%s.tmp-%d" % (path, os.getpid())
    with open(tmp, "w", encoding="utf-8") as f:
        json.dump(obj, f, indent=1, sort_keys=True)
        f.write("\n")
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def read_json(path, default=None):
    try:
        with open(path, encoding="utf-8") as f:
            return json.load(f)
    except (OSError, ValueError):
        return default


def find_granflowd(explicit=None):
    cands = []
    if explicit:
        cands.append(explicit)
    elif os.environ.get("GRANFLOWD"):
        cands.append(os.environ["GRANFLOWD"])
    else:
        root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
        cands.append(os.path.join(root, "build", "src", "daemon", "granflowd"))
        w = shutil.which("granflowd")
        if w:
            cands.append(w)
    for c in cands:
        if os.path.isfile(c) and os.access(c, os.X_OK):
            return os.path.abspath(c)
    raise RunError("granflowd not found (tried %s); give --granflowd PATH or set GRANFLOWD"
                   % ", ".join(cands))


def fmt_secs(s):
    if s is None or s != s:
        return "?"
    s = int(round(s))
    return "%d:%02d:%02d" % (s // 3600, (s // 60) % 60, s % 60)


# ---------------------------------------------------------------- status.json

@dataclasses.dataclass
class PointStatus:
    """DIR/points/<name>/status.json.  Unknown keys read from the file are kept in extra."""
    index: int = -1
    name: str = ""
    values: dict = dataclasses.field(default_factory=dict)
    state: str = "pending"           # running, done, interrupted, failed (pending: no file)
    attempts: int = 0                # granflowd starts for this point
    host: str = ""
    runner_pid: int = 0
    started: str = ""
    finished: str = ""
    resumed: bool = False            # the last start resumed from a snapshot
    command: list = dataclasses.field(default_factory=list)
    slurm_job: str = ""              # JOB_TASK of the Slurm task that ran it last
    exit_status: object = None       # granflowd's exit status (negative: signal), None
    last_stderr: str = ""
    wall_seconds: float = 0.0        # all attempts
    last_wall_seconds: float = 0.0
    cpu_seconds: float = 0.0         # granflowd's user + system CPU time, all attempts
    #                                  (lives started by hand folded in: whole_cpu_seconds)
    daemon_cpu_seconds: float = 0.0  # results.h5 /parameters@cpu_seconds_spent after the
    #                                  last attempt: the daemon's own count over its lives
    snapshots: str = ""              # what was kept after done: keep, last, none
    extra: dict = dataclasses.field(default_factory=dict)

    @classmethod
    def from_dict(cls, d):
        names = {f.name for f in dataclasses.fields(cls)} - {"extra"}
        st = cls(**{k: v for k, v in d.items() if k in names})
        st.extra = {k: v for k, v in d.items() if k not in names}
        return st

    def to_dict(self):
        d = dict(self.extra)
        d.update({f.name: getattr(self, f.name) for f in dataclasses.fields(self)
                  if f.name != "extra"})
        return d

    def get(self, key, default=None):
        v = getattr(self, key, None) if key != "extra" else None
        if v is None or v == "":
            return self.extra.get(key, default)
        return v

    @classmethod
    def read(cls, pdir):
        d = read_json(os.path.join(pdir, "status.json"), None)
        return cls.from_dict(d) if isinstance(d, dict) else cls()

    def write(self, pdir):
        write_json(os.path.join(pdir, "status.json"), self.to_dict())


# ---------------------------------------------------------------- locks

_held = {}          # path -> fd of locks this process holds (flock on NFS is per process)
_held_lock = threading.Lock()


def lock_held(path):
    """True if another process holds an flock on PATH (a missing file: False)."""
    with _held_lock:
        if path in _held:
            return True
    try:
        fd = os.open(path, os.O_RDONLY | os.O_CLOEXEC)
    except OSError:
        return False
    try:
        # a POSIX record lock is tested without taking anything
        q = struct.pack("hhqqi4x", fcntl.F_WRLCK, 0, 0, 0, 0)
        try:
            r = fcntl.fcntl(fd, fcntl.F_GETLK, q)
            if struct.unpack("hhqqi4x", r)[0] != fcntl.F_UNLCK:
                return True
        except OSError:
            pass
        # an flock can only be tested by taking it: a shared one, dropped at once
        try:
            fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
        except OSError as e:
            return e.errno in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES)
        return False
    finally:
        os.close(fd)


def acquire_lock(path):
    """Take an exclusive flock on PATH (created); None if another process holds it."""
    fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        os.close(fd)
        return None
    os.ftruncate(fd, 0)
    os.write(fd, ("%d %s\n" % (os.getpid(), socket.gethostname())).encode())
    with _held_lock:
        _held[path] = fd
    return fd


def release_lock(path):
    with _held_lock:
        fd = _held.pop(path, None)
    if fd is not None:
        os.close(fd)


def point_locked(pdir):
    """True while a runner or a granflowd holds the point directory."""
    return lock_held(os.path.join(pdir, "runner.lock")) or lock_held(os.path.join(pdir, "lock"))


# ---------------------------------------------------------------- plan

def point_dir(out, point):
    return os.path.join(out, "points", point["name"])


def load_plan(out):
    p = read_json(os.path.join(out, "sweep.json"))
    if p is None:
        raise RunError("%s is not a sweep directory (no readable sweep.json); "
                       "create it with granflow-sweep run SWEEP.yaml --out %s" % (out, out))
    p["out"] = os.path.abspath(out)
    return p


def make_plan(sw, out, granflowd):
    """Write DIR/sweep.json (or check an existing one matches) and return the plan."""
    out = os.path.abspath(out)
    os.makedirs(os.path.join(out, "points"), exist_ok=True)
    base = sw.base_file
    if sw.base_inline is not None:
        base = os.path.join(out, "base.yaml")
        with open(base, "w", encoding="utf-8") as f:
            f.write("# inline base scene of %s\n" % sw.path)
            yaml.safe_dump(sw.base_inline, f, sort_keys=False)
    points = sw.points()
    for pt in points:
        pt["args"] = sw.overrides(pt)
    plan = {
        "version": 1,
        "name": sw.name,
        "sweep_file": sw.path,
        "base": base,
        "axes": sw.all_axes(),
        "set": sw.set,
        "replicas": sw.replicas,
        "snapshots_after_done": sw.snapshots_after_done,
        "granflowd": granflowd,
        "points": points,
    }
    old = read_json(os.path.join(out, "sweep.json"))
    if old is not None:
        same = ([(p["name"], p["args"]) for p in old.get("points", [])]
                == [(p["name"], p["args"]) for p in points])
        if not same:
            raise RunError("%s already holds another sweep (%s): its points or overrides differ "
                           "from %s; use another --out" % (out, old.get("sweep_file"), sw.path))
    write_json(os.path.join(out, "sweep.json"), plan)
    with open(os.path.join(out, "sweep.yaml"), "w", encoding="utf-8") as f:
        f.write(sw.text)
    plan["out"] = out
    return plan


def resolve_scene(plan, pt, log=None):
    """granflowd --check BASE --set ... > DIR/points/<name>/scene.yaml (once per point)."""
    pdir = point_dir(plan["out"], pt)
    os.makedirs(pdir, exist_ok=True)
    scene = os.path.join(pdir, "scene.yaml")
    if os.path.exists(scene):
        return scene
    cmd = [plan["granflowd"], "--check"]
    if plan.get("base"):
        cmd.append(plan["base"])
    for a in pt["args"]:
        cmd += ["--set", a]
    r = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                       stdin=subprocess.DEVNULL, text=True)
    if r.returncode != 0:
        msg = (r.stderr.strip().splitlines() or ["(no message)"])[-1]
        raise RunError("point %d (%s): granflowd refused the scene (exit %d): %s\n  command: %s"
                       % (pt["index"], pt["name"], r.returncode, msg,
                          " ".join(shlex.quote(c) for c in cmd)))
    for line in r.stderr.splitlines():     # e.g. series points that outweigh the collisions
        if "warning:" in line:
            print("granflow-sweep: point %d (%s): %s" % (pt["index"], pt["name"], line.strip()),
                  file=sys.stderr)
    tmp = scene + ".tmp"
    with open(tmp, "w", encoding="utf-8") as f:
        f.write(r.stdout)
    os.replace(tmp, scene)
    return scene


def resolve_all(plan, jobs=None):
    """resolve_scene for every point that is not done, JOBS (default: cores) at once;
    the first refusal (in point order) is raised."""
    import concurrent.futures
    todo = [pt for pt in plan["points"]
            if not os.path.exists(os.path.join(point_dir(plan["out"], pt), "scene.yaml"))
            and not os.path.exists(os.path.join(point_dir(plan["out"], pt), "done"))]
    if not todo:
        return
    with concurrent.futures.ThreadPoolExecutor(max(1, jobs or os.cpu_count() or 1)) as ex:
        futs = [ex.submit(resolve_scene, plan, pt) for pt in todo]
        errs = [f.exception() for f in futs]
    for e in errs:
        if e is not None:
            raise e


def wait_cpu(proc):
    """Wait for PROC; (its exit status as Popen.returncode, its user + system CPU seconds)."""
    try:
        _, status, ru = os.wait4(proc.pid, 0)
    except ChildProcessError:       # reaped elsewhere
        return proc.wait(), 0.0
    proc.returncode = os.waitstatus_to_exitcode(status)
    return proc.returncode, ru.ru_utime + ru.ru_stime


# ---------------------------------------------------------------- point state

def scene_of(pdir):
    try:
        with open(os.path.join(pdir, "scene.yaml"), encoding="utf-8") as f:
            return yaml.safe_load(f) or {}
    except (OSError, yaml.YAMLError):
        return {}


def daemon_cpu(pdir):
    """results.h5 /parameters@cpu_seconds_spent: the CPU seconds granflowd counts over
    every life in the directory (each resume adds to the largest count of its
    snapshots, so a hand resume from an older snapshot than the newest still counts
    the work past it); /parameters@cpu_seconds (the lives that made the state) from a
    granflowd before session 9; None if absent (an older granflowd, no results.h5
    yet)."""
    path = os.path.join(pdir, "results.h5")
    if not os.path.exists(path):
        return None
    import h5py
    try:
        with h5py.File(path, "r") as f:
            a = f["parameters"].attrs if "parameters" in f else {}
            v = a.get("cpu_seconds_spent", a.get("cpu_seconds"))
            return float(v) if v is not None else None
    except (OSError, KeyError, ValueError, TypeError):
        return None


def whole_cpu_seconds(pdir, st):
    """The point's CPU seconds over every life: the runner's own (wait4 of each
    granflowd it started, lost work included) plus what granflowd counted since the
    runner's last attempt ended, i.e. lives started by hand (`granflowd --state-dir P
    --resume latest --set run.until_time=...`), a resume from an older snapshot too
    (daemon_cpu: the count of every life).  A daemon count below the recorded one (a
    granflowd before session 9 resumed by hand from an older snapshot) adds nothing."""
    own = float(st.cpu_seconds or 0.0)
    d = daemon_cpu(pdir)
    if d is None:
        return own
    return own + max(0.0, d - float(st.daemon_cpu_seconds or 0.0))


def results_complete(pdir, scene=None):
    """True if results.h5 holds a finished measurement (not a stop/SIGTERM snapshot)."""
    path = os.path.join(pdir, "results.h5")
    if not os.path.exists(path):
        return False
    import h5py
    try:
        with h5py.File(path, "r") as f:
            for obj in (f, f.get("averages"), f.get("parameters")):
                if obj is not None and "phase" in obj.attrs:
                    ph = obj.attrs["phase"]
                    ph = ph.decode() if isinstance(ph, bytes) else str(ph)
                    return ph == "done"
            if "averages" not in f:
                return False
            a = f["averages"].attrs
            scene = scene if scene is not None else scene_of(pdir)
            run = scene.get("run", {}) or {}
            if run.get("target_error") and int(a.get("targets_met", 0)) == 1:
                return True
            # the measurement ends after (equilibrate + measure) * N collisions in all
            # (measured_collisions counts whole blocks only, so it can fall a little short)
            measure = float(run.get("measure", 0) or 0)
            equil = float(run.get("equilibrate", 0) or 0)
            n = float((scene.get("particles", {}) or {}).get("count", 0) or 0)
            total = float(f["parameters"].attrs.get("collisions", 0)) if "parameters" in f else 0
            return measure > 0 and n > 0 and total >= (equil + measure) * n
    except (OSError, KeyError, ValueError):
        return False


def point_state(out, pt, queued=None):
    """(state, PointStatus) of one point from its directory: done (the marker), running
    (its runner or granflowd holds the lock), queued (QUEUED, a set of point indices a
    live Slurm task will run, holds it), interrupted, failed or pending."""
    pdir = point_dir(out, pt)
    st = PointStatus.read(pdir)
    if os.path.exists(os.path.join(pdir, "done")):
        return "done", st
    if lock_held(os.path.join(pdir, "runner.lock")):
        return "running", st
    s = st.state
    # granflowd's own lock is looked at only where it decides something (a granflowd
    # that outlived its runner), so that the probe rarely meets a starting granflowd
    if s == "running" and lock_held(os.path.join(pdir, "lock")):
        return "running", st
    if queued is not None and pt["index"] in queued:
        return "queued", st
    if s == "running":
        return "interrupted", st    # its runner died (kill -9, node crash, time limit)
    if s in ("failed", "interrupted"):
        return s, st
    return "pending", st


def last_line(path, offset):
    try:
        with open(path, "rb") as f:
            f.seek(offset)
            data = f.read()
    except OSError:
        return ""
    lines = [l.strip() for l in data.decode("utf-8", "replace").splitlines() if l.strip()]
    return lines[-1] if lines else ""


def prune_snapshots(pdir, policy):
    """After a point is done: keep every snapshot, the newest only (last), or none.
    Returns the bytes freed."""
    snaps = os.path.join(pdir, "snapshots")
    if policy == "keep" or not os.path.isdir(snaps):
        return 0
    names = sorted(n for n in os.listdir(snaps) if n.startswith("snap-") and n.endswith(".h5"))

    def key(n):       # snap-<collisions>.h5, newest = most collisions
        try:
            return int(n[5:-3])
        except ValueError:
            return -1
    names.sort(key=key)
    drop = names if policy == "none" else names[:-1]
    freed = 0
    for n in drop:
        path = os.path.join(snaps, n)
        try:
            freed += os.path.getsize(path)
            os.unlink(path)
        except OSError:
            pass
    if policy == "none":
        for n in os.listdir(snaps):       # the 'latest' link and temporaries
            path = os.path.join(snaps, n)
            if os.path.islink(path) or ".tmp" in n:
                try:
                    os.unlink(path)
                except OSError:
                    pass
        try:
            os.rmdir(snaps)
        except OSError:
            pass
    return freed


def mark_done(pdir, st, policy):
    st.state = "done"
    prune_snapshots(pdir, policy)
    st.snapshots = policy
    st.write(pdir)
    open(os.path.join(pdir, "done"), "w").close()


def slurm_task_id():
    job = os.environ.get("SLURM_ARRAY_JOB_ID") or os.environ.get("SLURM_JOB_ID")
    if not job:
        return ""
    task = os.environ.get("SLURM_ARRAY_TASK_ID")
    return "%s_%s" % (job, task) if task else job


class PointRunner:
    """Runs points; keeps the child processes so a signal can be forwarded."""

    def __init__(self, plan, own_session=True):
        self.plan = plan
        self.children = {}
        self.signalled = set()
        self.lock = threading.Lock()
        self.stopping = False
        # locally each granflowd gets a session of its own, so Ctrl-C reaches only the
        # runner, which passes one SIGTERM on; in a Slurm task they stay in the task's
        # process group, so the site's process tracking signals them too
        self.own_session = own_session

    def terminate_all(self, sig=signal.SIGTERM, forward=True):
        """Stop: start no more points; send SIG once to every running granflowd (a
        second SIGTERM while it writes its final snapshot would cut that short)."""
        self.stopping = True
        if not forward:
            return
        with self.lock:
            procs = [(k, p) for k, p in self.children.items() if k not in self.signalled]
            self.signalled.update(k for k, _ in procs)
        for _, p in procs:
            try:
                p.send_signal(sig)
            except OSError:
                pass

    def run(self, pt, retry_failed=False):
        """Run one point to the end (or until stopped). Returns (state, PointStatus)."""
        out = self.plan["out"]
        pdir = point_dir(out, pt)
        state, st = point_state(out, pt)
        if state in ("done", "running"):
            return state, st
        if state == "failed" and not retry_failed:
            return "failed", st
        if self.stopping:
            return state, st
        os.makedirs(pdir, exist_ok=True)
        lockpath = os.path.join(pdir, "runner.lock")
        if acquire_lock(lockpath) is None:
            return "running", PointStatus.read(pdir)    # another runner got there first
        try:
            if os.path.exists(os.path.join(pdir, "done")):
                return "done", PointStatus.read(pdir)
            if lock_held(os.path.join(pdir, "lock")):
                return "running", PointStatus.read(pdir)    # a granflowd started by hand
            return self._run_locked(pt, pdir)
        finally:
            release_lock(lockpath)

    def _run_locked(self, pt, pdir):
        policy = self.plan.get("snapshots_after_done", "last")
        st = PointStatus.read(pdir)
        scene_path = resolve_scene(self.plan, pt)
        scene = scene_of(pdir)
        st.index, st.name, st.values = pt["index"], pt["name"], pt["values"]
        # lives started by hand since the last attempt count as the point's too
        st.cpu_seconds = whole_cpu_seconds(pdir, st)
        d = daemon_cpu(pdir)
        if d is not None:
            st.daemon_cpu_seconds = d
        if results_complete(pdir, scene):
            # finished earlier, but the marker was not written (runner killed)
            mark_done(pdir, st, policy)
            return "done", st
        snaps = os.path.join(pdir, "snapshots")
        resume = os.path.isdir(snaps) and any(
            n.startswith("snap-") and n.endswith(".h5") for n in os.listdir(snaps))
        cmd = [self.plan["granflowd"], scene_path, "--state-dir", pdir, "--no-progress"]
        sock = os.path.join(pdir, "control.sock")
        if len(sock) > 100:        # sun_path holds 108 bytes
            import hashlib
            h = hashlib.sha1(pdir.encode()).hexdigest()[:12]
            cmd += ["--socket", os.path.join("/tmp", "gfsweep-%s.sock" % h)]
        if resume:
            cmd += ["--resume", "latest"]
        errpath = os.path.join(pdir, "granflowd.err")
        outpath = os.path.join(pdir, "granflowd.out")
        fo = open(outpath, "ab")
        fe = open(errpath, "ab")
        off = fe.tell()
        st.state = "running"
        st.attempts += 1
        st.host = socket.gethostname()
        st.runner_pid = os.getpid()
        st.started = time.strftime("%Y-%m-%dT%H:%M:%S%z")
        st.resumed = resume
        st.command = cmd
        st.slurm_job = slurm_task_id()
        st.exit_status = None
        st.last_stderr = ""
        st.write(pdir)
        t0 = time.time()
        try:
            proc = subprocess.Popen(cmd, stdout=fo, stderr=fe, stdin=subprocess.DEVNULL,
                                    start_new_session=self.own_session)
        except OSError as e:
            fo.close()
            fe.close()
            st.state, st.exit_status = "failed", 127
            st.last_stderr = "cannot start %s on %s: %s" % (cmd[0], st.host, e.strerror)
            st.write(pdir)
            return "failed", st
        with self.lock:
            self.children[pt["index"]] = proc
            self.signalled.discard(pt["index"])
        if self.stopping:       # a signal came between the check and Popen
            self.terminate_all()
        rc, cpu = wait_cpu(proc)
        with self.lock:
            self.children.pop(pt["index"], None)
        st.cpu_seconds = float(st.cpu_seconds or 0.0) + cpu
        d = daemon_cpu(pdir)        # this life is in cpu already: only the mark moves
        if d is not None:
            st.daemon_cpu_seconds = d
        fo.close()
        fe.close()
        wall = time.time() - t0
        st.wall_seconds = float(st.wall_seconds or 0.0) + wall
        st.last_wall_seconds = wall
        st.finished = time.strftime("%Y-%m-%dT%H:%M:%S%z")
        st.exit_status = rc
        if rc == 0 and results_complete(pdir, scene):
            mark_done(pdir, st, policy)
            return "done", st
        if rc == 0:
            # stopped by SIGTERM/stop after a final snapshot: resume next time
            st.state = "interrupted"
            st.last_stderr = last_line(errpath, off)
            st.write(pdir)
            return "interrupted", st
        msg = last_line(errpath, off) or (
            "killed by signal %d" % -rc if rc < 0 else "(no stderr)")
        time.sleep(0.3)         # let a stop signal that came with granflowd's reach us
        if self.stopping or rc in STOP_SIGNALS:
            # stopped from outside (scancel, a time limit, Ctrl-C) before or while it
            # wrote its snapshot: resumable, from the newest snapshot there is
            st.state = "interrupted"
            st.last_stderr = "exit %d while stopping: %s" % (rc, msg)
            st.write(pdir)
            return "interrupted", st
        st.state = "failed"
        st.last_stderr = msg
        st.write(pdir)
        return "failed", st


def record_failure(out, pt, msg):
    pdir = point_dir(out, pt)
    os.makedirs(pdir, exist_ok=True)
    st = PointStatus.read(pdir)
    st.index, st.name, st.values = pt["index"], pt["name"], pt["values"]
    st.state, st.exit_status, st.last_stderr = "failed", None, msg
    st.write(pdir)
    return st


# ---------------------------------------------------------------- counts, ETA

def counts(plan, queued=None):
    """({state: number of points}, [wall seconds of the done points])."""
    c = {s: 0 for s in STATES}
    walls = []
    for pt in plan["points"]:
        s, st = point_state(plan["out"], pt, queued)
        c[s] += 1
        if s == "done" and st.wall_seconds:
            walls.append(float(st.wall_seconds))
    return c, walls


def unfinished(c):
    return c["pending"] + c["interrupted"] + c["running"] + c["queued"]


def eta_seconds(left, mean_wall, parallel, rate=None):
    """Seconds until LEFT points are done: LEFT / RATE (points per second measured over
    the last finished points) when known, else mean wall time x LEFT / PARALLEL (the
    points that run at once: pool jobs, or the Slurm tasks running now)."""
    if left <= 0:
        return 0.0
    if rate:
        return left / rate
    if mean_wall is None or parallel <= 0:
        return None
    return mean_wall * math.ceil(left / parallel)


def progress_line(c, n, eta):
    left = unfinished(c)
    parts = ["done %d/%d" % (c["done"], n), "running %d" % c["running"]]
    if c["queued"]:
        parts.append("queued %d" % c["queued"])
    parts.append("failed %d" % c["failed"])
    parts.append("pending %d%s" % (c["pending"] + c["interrupted"],
                                   " (%d to resume)" % c["interrupted"] if c["interrupted"]
                                   else ""))
    parts.append("ETA %s" % (fmt_secs(eta) if left else "0:00:00"))
    return "  ".join(parts)


class Rate:
    """Points finished per second over a sliding window of finish times."""

    def __init__(self, window=50):
        self.t = []
        self.window = window

    def add(self, k=1, now=None):
        now = time.time() if now is None else now
        self.t.extend([now] * k)
        del self.t[:-self.window]

    def rate(self, now=None):
        now = time.time() if now is None else now
        if len(self.t) < 3 or now - self.t[0] <= 0:
            return None
        return len(self.t) / (now - self.t[0])


# ---------------------------------------------------------------- local pool

def run_local(plan, jobs, retry_failed=False, quiet=False, every=10.0, indices=None,
              label="sweep", slurm_task=False):
    """Run the unfinished points (all, or those in INDICES) with JOBS at once.

    Locally SIGINT/SIGTERM are passed on to every granflowd (once).  In a Slurm task
    (SLURM_TASK), SIGTERM came from Slurm to every process of the job (scancel, a time
    limit, preemption), granflowd included, so it is not passed on; SIGUSR1 comes from
    sweep.sbatch's trap when only the batch shell was signalled (--signal=B:TERM@...) and
    is passed on as SIGTERM, unless a SIGTERM came within a second."""
    runner = PointRunner(plan, own_session=not slurm_task)
    pts = plan["points"] if indices is None else [plan["points"][i] for i in indices]
    n = len(plan["points"])
    todo = []
    c = {s: 0 for s in STATES}
    for pt in pts:
        s, _ = point_state(plan["out"], pt)
        c[s] += 1
        if s == "done" or (s == "failed" and not retry_failed) or s == "running":
            continue
        todo.append(pt)
    print("%s %s: %d points in %s; %d done already, %d to run, %d failed%s, %d running elsewhere"
          % (label, plan["name"], len(pts), plan["out"], c["done"], len(todo),
             c["failed"] if not retry_failed else 0,
             "" if retry_failed or not c["failed"] else " (kept; --retry-failed reruns them)",
             c["running"]), flush=True)
    if not todo:
        return counts(plan)[0]
    q = list(todo)
    qlock = threading.Lock()
    session_walls = []
    events = []
    rate = Rate()

    def worker():
        while True:
            with qlock:
                if not q or runner.stopping:
                    return
                pt = q.pop(0)
            try:
                s, st = runner.run(pt, retry_failed=retry_failed)
            except Exception as e:   # a refused scene, an unwritable directory
                s, st = "failed", record_failure(plan["out"], pt, str(e))
            with qlock:
                if s == "done" and st.last_wall_seconds:
                    session_walls.append(st.wall_seconds)
                    rate.add()
                events.append((pt, s, st))

    old_handlers = {}

    term_seen = []

    def on_signal(signum, frame):
        name = signal.Signals(signum).name
        if slurm_task and signum == signal.SIGTERM:
            term_seen.append(time.time())
            print("%s: %s from Slurm (granflowd got it too): stopping" % (label, name),
                  file=sys.stderr, flush=True)
            runner.terminate_all(forward=False)
            return
        if slurm_task and signum == signal.SIGUSR1:
            def later():
                time.sleep(1.0)
                if not term_seen:
                    print("%s: stop signal to the batch shell: passing SIGTERM to granflowd "
                          "(checkpoint and exit)" % label, file=sys.stderr, flush=True)
                    runner.terminate_all()
            threading.Thread(target=later, daemon=True).start()
            return
        if not runner.stopping:
            print("\n%s: stopping: passing SIGTERM to %d running granflowd (each checkpoints); "
                  "rerun the same command to resume" % (name, len(runner.children)),
                  file=sys.stderr, flush=True)
        runner.terminate_all()

    if threading.current_thread() is threading.main_thread():
        sigs = (signal.SIGINT, signal.SIGTERM) + ((signal.SIGUSR1,) if slurm_task else ())
        for sg in sigs:
            old_handlers[sg] = signal.signal(sg, on_signal)
    threads = [threading.Thread(target=worker, daemon=True) for _ in range(max(1, jobs))]
    for t in threads:
        t.start()
    last = 0.0
    try:
        while any(t.is_alive() for t in threads):
            for t in threads:
                t.join(timeout=0.2)
            with qlock:
                evs = events[:]
                del events[:]
            for pt, s, st in evs:
                if s == "done":
                    print("  done      %-32s %8.1f s" % (pt["name"], st.last_wall_seconds),
                          flush=True)
                elif s == "failed":
                    print("  FAILED    %-32s exit %s: %s" % (pt["name"], st.exit_status,
                                                            st.last_stderr), flush=True)
                elif s == "interrupted":
                    print("  stopped   %-32s (checkpointed; resumes next run)" % pt["name"],
                          flush=True)
            now = time.time()
            if evs or now - last >= every:
                last = now
                if not quiet:
                    c, walls = counts(plan)
                    allw = session_walls or walls
                    mean = sum(allw) / len(allw) if allw else None
                    running = min(jobs, len(q) + len(runner.children))
                    eta = eta_seconds(unfinished(c), mean, max(1, running or jobs),
                                      rate.rate(now))
                    print("[%s] %s" % (time.strftime("%H:%M:%S"), progress_line(c, n, eta)),
                          flush=True)
    finally:
        for sg, h in old_handlers.items():
            signal.signal(sg, h)
    return counts(plan)[0]


def clean(plan, policy):
    """Apply POLICY (keep, last, none) to the snapshots of every done point; remove the
    leftovers of finished points (control sockets, temporaries).  Returns (points, bytes)."""
    k, freed = 0, 0
    for pt in plan["points"]:
        pdir = point_dir(plan["out"], pt)
        if not os.path.exists(os.path.join(pdir, "done")) or point_locked(pdir):
            continue
        f = prune_snapshots(pdir, policy)
        for n in ("control.sock",):
            p = os.path.join(pdir, n)
            if os.path.exists(p):
                try:
                    os.unlink(p)
                except OSError:
                    pass
        st = PointStatus.read(pdir)
        if st.snapshots != policy and (policy != "keep"):
            st.snapshots = policy
            st.write(pdir)
        k += 1 if f else 0
        freed += f
    return k, freed
