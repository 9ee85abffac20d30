"""Running the points of a sweep: one granflowd process per point.

Directory layout of a sweep DIR:

    DIR/sweep.yaml              copy of the sweep file
    DIR/sweep.json              the plan: points, their values, granflowd path
    DIR/base.yaml               the inline base scene, if the sweep has one
    DIR/sweep.sbatch            the Slurm array job (--slurm)
    DIR/slurm/                  Slurm task logs
    DIR/points/<name>/scene.yaml      resolved scene (granflowd --check)
    DIR/points/<name>/status.json     state, exit status, last stderr line, wall seconds
    DIR/points/<name>/done            written after a clean, complete exit 0
    DIR/points/<name>/results.h5, snapshots/, granflowd.out, granflowd.err
"""

import json
import os
import shlex
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time

import yaml

from . import spec as specmod

STATES = ("done", "running", "interrupted", "failed", "pending")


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


def pid_alive(pid):
    try:
        os.kill(pid, 0)
        return True
    except ProcessLookupError:
        return False
    except PermissionError:
        return True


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
        "axes": sw.axes,
        "set": sw.set,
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
    tmp = scene + ".tmp"
    with open(tmp, "w", encoding="utf-8") as f:
        f.write(r.stdout)
    os.replace(tmp, scene)
    return scene


# ---------------------------------------------------------------- point state

def scene_of(pdir):
    try:
        with open(os.path.join(pdir, "scene.yaml"), encoding="utf-8") as f:
            return yaml.safe_load(f) or {}
    except (OSError, yaml.YAMLError):
        return {}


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


_squeue_cache = {}


def slurm_alive():
    """Set of 'JOB_TASK' and 'JOB' ids squeue lists now (None without squeue); cached 5 s."""
    now = time.time()
    if _squeue_cache and now - _squeue_cache["t"] < 5:
        return _squeue_cache["ids"]
    exe = shutil.which("squeue")
    ids = None
    if exe:
        try:
            r = subprocess.run([exe, "-h", "-r", "-o", "%i"], stdout=subprocess.PIPE,
                               stderr=subprocess.DEVNULL, text=True, timeout=30)
            if r.returncode == 0:
                ids = set(r.stdout.split())
        except (OSError, subprocess.TimeoutExpired):
            ids = None
    _squeue_cache.update({"t": now, "ids": ids})
    return ids


def point_state(out, pt):
    """(state, status dict) of one point, from its directory (and squeue for Slurm tasks)."""
    pdir = point_dir(out, pt)
    st = read_json(os.path.join(pdir, "status.json"), {}) or {}
    if os.path.exists(os.path.join(pdir, "done")):
        return "done", st
    s = st.get("state")
    if s == "running":
        if st.get("host") == socket.gethostname() and st.get("runner_pid") \
                and not pid_alive(st["runner_pid"]):
            return "interrupted", st    # its runner died (kill -9, node crash)
        job = st.get("slurm_job")
        if job and st.get("host") != socket.gethostname():
            alive = slurm_alive()
            if alive is not None and job not in alive and job.split("_")[0] not in alive:
                return "interrupted", st    # its Slurm task is gone (time limit, node failure)
        return "running", st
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


class PointRunner:
    """Runs points; keeps the child processes so a signal can be forwarded."""

    def __init__(self, plan):
        self.plan = plan
        self.children = {}
        self.lock = threading.Lock()
        self.stopping = False

    def terminate_all(self, sig=signal.SIGTERM):
        self.stopping = True
        with self.lock:
            procs = list(self.children.values())
        for p in procs:
            try:
                p.send_signal(sig)
            except OSError:
                pass

    def run(self, pt, retry_failed=False):
        """Run one point to the end (or until stopped). Returns (state, status)."""
        out = self.plan["out"]
        pdir = point_dir(out, pt)
        state, st = point_state(out, pt)
        if state == "done":
            return "done", st
        if state == "running":
            return "running", st
        if state == "failed" and not retry_failed:
            return "failed", st
        if self.stopping:
            return state, st
        os.makedirs(pdir, exist_ok=True)
        scene_path = resolve_scene(self.plan, pt)
        scene = scene_of(pdir)
        status_path = os.path.join(pdir, "status.json")
        st.update({"index": pt["index"], "name": pt["name"], "values": pt["values"]})
        if results_complete(pdir, scene):
            # finished earlier, but the marker was not written (runner killed)
            st["state"] = "done"
            write_json(status_path, st)
            open(os.path.join(pdir, "done"), "w").close()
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
        st.update({
            "state": "running",
            "attempts": int(st.get("attempts", 0)) + 1,
            "host": socket.gethostname(),
            "runner_pid": os.getpid(),
            "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
            "resumed": resume,
            "command": cmd,
            "slurm_job": (os.environ.get("SLURM_ARRAY_JOB_ID", os.environ.get("SLURM_JOB_ID"))
                          and "%s_%s" % (os.environ.get("SLURM_ARRAY_JOB_ID",
                                                        os.environ.get("SLURM_JOB_ID")),
                                         os.environ.get("SLURM_ARRAY_TASK_ID", ""))),
        })
        st.pop("exit_status", None)
        st.pop("last_stderr", None)
        write_json(status_path, st)
        t0 = time.time()
        try:
            proc = subprocess.Popen(cmd, stdout=fo, stderr=fe, stdin=subprocess.DEVNULL)
        except OSError as e:
            fo.close()
            fe.close()
            st.update({"state": "failed", "exit_status": 127,
                       "last_stderr": "cannot start %s: %s" % (cmd[0], e.strerror)})
            write_json(status_path, st)
            return "failed", st
        with self.lock:
            self.children[pt["index"]] = proc
        if self.stopping:       # a signal came between the check and Popen
            proc.send_signal(signal.SIGTERM)
        rc = proc.wait()
        with self.lock:
            self.children.pop(pt["index"], None)
        fo.close()
        fe.close()
        wall = time.time() - t0
        st["wall_seconds"] = float(st.get("wall_seconds", 0.0)) + wall
        st["last_wall_seconds"] = wall
        st["finished"] = time.strftime("%Y-%m-%dT%H:%M:%S%z")
        st["exit_status"] = rc
        if rc == 0 and results_complete(pdir, scene):
            st["state"] = "done"
            write_json(status_path, st)
            open(os.path.join(pdir, "done"), "w").close()
            return "done", st
        if rc == 0:
            # stopped by SIGTERM/stop after a final snapshot: resume next time
            st["state"] = "interrupted"
            st["last_stderr"] = last_line(errpath, off)
            write_json(status_path, st)
            return "interrupted", st
        st["state"] = "failed"
        st["last_stderr"] = last_line(errpath, off) or (
            "killed by signal %d" % -rc if rc < 0 else "(no stderr)")
        write_json(status_path, st)
        return "failed", st


# ---------------------------------------------------------------- local run

def counts(plan):
    c = {s: 0 for s in STATES}
    walls = []
    for pt in plan["points"]:
        s, st = point_state(plan["out"], pt)
        c[s] += 1
        if s == "done" and st.get("wall_seconds"):
            walls.append(float(st["wall_seconds"]))
    return c, walls


def progress_line(c, n, mean_wall, jobs):
    left = c["pending"] + c["interrupted"] + c["running"]
    eta = mean_wall * left / max(1, jobs) if mean_wall is not None else None
    return ("done %d/%d  running %d  failed %d  pending %d%s  ETA %s"
            % (c["done"], n, c["running"], c["failed"], c["pending"] + c["interrupted"],
               "" if not c["interrupted"] else " (%d to resume)" % c["interrupted"],
               fmt_secs(eta) if left else "0:00:00"))


def run_local(plan, jobs, retry_failed=False, quiet=False, every=10.0):
    runner = PointRunner(plan)
    n = len(plan["points"])
    todo = []
    for pt in plan["points"]:
        s, _ = point_state(plan["out"], pt)
        if s == "done" or (s == "failed" and not retry_failed) or s == "running":
            continue
        todo.append(pt)
    c, walls = counts(plan)
    skipped = c["done"]
    print("sweep %s: %d points in %s; %d done already, %d to run, %d failed%s, %d running elsewhere"
          % (plan["name"], n, plan["out"], skipped, len(todo), c["failed"],
             "" if retry_failed or not c["failed"] else " (kept; --retry-failed reruns them)",
             c["running"]), flush=True)
    if not todo:
        return c
    q = list(todo)
    qlock = threading.Lock()
    session_walls = []
    events = []

    def worker():
        while True:
            with qlock:
                if not q or runner.stopping:
                    return
                pt = q.pop(0)
            try:
                s, st = runner.run(pt, retry_failed=retry_failed)
            except Exception as e:   # a refused scene, an unwritable directory
                s, st = "failed", {"exit_status": None, "last_stderr": str(e)}
                pdir = point_dir(plan["out"], pt)
                os.makedirs(pdir, exist_ok=True)
                old = read_json(os.path.join(pdir, "status.json"), {}) or {}
                old.update({"index": pt["index"], "name": pt["name"], "state": "failed",
                            "exit_status": None, "last_stderr": str(e)})
                write_json(os.path.join(pdir, "status.json"), old)
            with qlock:
                if s == "done" and st.get("last_wall_seconds") is not None:
                    session_walls.append(st.get("wall_seconds", st["last_wall_seconds"]))
                events.append((pt, s, st))

    old_handlers = {}

    def on_signal(signum, frame):
        if not runner.stopping:
            print("\n%s: stopping: SIGTERM to %d running granflowd (each checkpoints); "
                  "rerun the same command to resume" % (signal.Signals(signum).name,
                                                      len(runner.children)), flush=True)
        runner.terminate_all()

    for sg in (signal.SIGINT, signal.SIGTERM):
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
                    print("  done      %-32s %8.1f s" % (pt["name"], st.get("last_wall_seconds", 0)),
                          flush=True)
                elif s == "failed":
                    print("  FAILED    %-32s exit %s: %s" % (pt["name"], st.get("exit_status"),
                                                            st.get("last_stderr", "")), flush=True)
                elif s == "interrupted":
                    print("  stopped   %-32s (checkpointed; resumes next run)" % pt["name"],
                          flush=True)
            now = time.time()
            if evs or now - last >= every:
                last = now
                c, walls = counts(plan)
                allw = session_walls or walls
                mean = sum(allw) / len(allw) if allw else None
                if not quiet:
                    print("[%s] %s" % (time.strftime("%H:%M:%S"),
                                       progress_line(c, n, mean, jobs)), flush=True)
    finally:
        for sg, h in old_handlers.items():
            signal.signal(sg, h)
    c, walls = counts(plan)
    return c


# ---------------------------------------------------------------- Slurm

SBATCH = """#!/bin/bash
# {out}/sweep.sbatch - granflow sweep {name}: one Slurm array task per state point.
# Generated by: {cmdline}
# Task i runs `granflow-sweep run-point {out} i`: it skips a finished point, resumes an
# interrupted one from its newest snapshot (granflowd --resume latest) and records
# failures in points/<name>/status.json.
#SBATCH --job-name=gf-{name}
#SBATCH --array=0-{last}{amax}
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=1
#SBATCH --output={out}/slurm/%A_%a.out
#SBATCH --open-mode=append
#SBATCH --chdir={out}
# SIGTERM to this script 120 s before the time limit: granflowd writes a snapshot and exits 0.
#SBATCH --signal=B:TERM@120
# Requeue after preemption or a node failure (if the cluster allows it).
#SBATCH --requeue
{extra}
# Requeue hint: after a time limit, a preemption or a failure, run the same command again,
#   {cmdline}
# it resubmits only the unfinished points (sbatch --array=<their indices>), and each
# continues from its snapshot.  A single task can also be requeued by hand:
#   scontrol requeue <jobid>_<index>

py={python}
"$py" {tool} run-point {out} "$SLURM_ARRAY_TASK_ID" &
child=$!
trap 'kill -TERM "$child" 2>/dev/null' TERM INT
while :; do
	wait "$child"
	rc=$?
	kill -0 "$child" 2>/dev/null || break
done
exit $rc
"""


def write_sbatch(plan, partition=None, time_limit=None, array_max=None, extra=None):
    out = plan["out"]
    os.makedirs(os.path.join(out, "slurm"), exist_ok=True)
    lines = []
    if partition:
        lines.append("#SBATCH --partition=%s" % partition)
    if time_limit:
        lines.append("#SBATCH --time=%s" % time_limit)
    for e in extra or []:
        lines.append("#SBATCH %s" % e)
    tool = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                        "granflow-sweep")
    text = SBATCH.format(
        out=shlex.quote(out), name=plan["name"], sweep=shlex.quote(plan["sweep_file"]),
        last=len(plan["points"]) - 1, amax=("%%%d" % array_max) if array_max else "",
        extra="\n".join(lines), python=shlex.quote(sys.executable or "/usr/bin/python3"),
        tool=shlex.quote(tool), cmdline=plan.get("cmdline") or
        "granflow-sweep run %s --out %s --slurm" % (shlex.quote(plan["sweep_file"]),
                                                    shlex.quote(out)))
    path = os.path.join(out, "sweep.sbatch")
    with open(path, "w", encoding="utf-8") as f:
        f.write(text)
    os.chmod(path, 0o755)
    return path


def compress_ranges(idx):
    parts = []
    idx = sorted(idx)
    i = 0
    while i < len(idx):
        j = i
        while j + 1 < len(idx) and idx[j + 1] == idx[j] + 1:
            j += 1
        parts.append(str(idx[i]) if i == j else "%d-%d" % (idx[i], idx[j]))
        i = j + 1
    return ",".join(parts)


def submit_slurm(plan, partition=None, time_limit=None, array_max=None, retry_failed=False,
                 sbatch="sbatch"):
    path = write_sbatch(plan, partition, time_limit, array_max)
    todo = []
    busy = 0
    for pt in plan["points"]:
        s, _ = point_state(plan["out"], pt)
        if s == "running":
            busy += 1
        elif s == "done" or (s == "failed" and not retry_failed):
            continue
        else:
            todo.append(pt["index"])
    n = len(plan["points"])
    print("wrote %s (%d array tasks)" % (path, n))
    if not todo:
        print("nothing to submit: %d done, %d running%s" % (
            n - busy - len(todo), busy,
            "" if retry_failed else "; failed points are kept (--retry-failed resubmits them)"))
        return None
    exe = shutil.which(sbatch)
    if not exe:
        raise RunError("sbatch not found in PATH; submit %s by hand on the cluster "
                       "(sbatch %s)" % (path, path))
    cmd = [exe, "--parsable"]
    if len(todo) != n:
        cmd.append("--array=%s%s" % (compress_ranges(todo),
                                      ("%%%d" % array_max) if array_max else ""))
    cmd.append(path)
    r = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if r.returncode != 0:
        raise RunError("sbatch failed (exit %d): %s" % (r.returncode,
                                                        r.stderr.strip() or r.stdout.strip()))
    job = r.stdout.strip().split(";")[0]
    with open(os.path.join(plan["out"], "slurm", "jobs.txt"), "a") as f:
        f.write("%s %s %s\n" % (time.strftime("%Y-%m-%dT%H:%M:%S"), job, " ".join(cmd[1:])))
    print("submitted job %s: %d of %d points (%s)" % (job, len(todo), n,
                                                   "all" if len(todo) == n else
                                                   "--array=" + compress_ranges(todo)))
    return job


def run_point_cli(out, index):
    plan = load_plan(out)
    pts = plan["points"]
    if not (0 <= index < len(pts)):
        raise RunError("point index %d out of range 0..%d" % (index, len(pts) - 1))
    pt = pts[index]
    runner = PointRunner(plan)

    def on_signal(signum, frame):
        print("run-point %d: %s, passing SIGTERM to granflowd (checkpoint and exit)"
              % (index, signal.Signals(signum).name), file=sys.stderr, flush=True)
        runner.terminate_all()

    signal.signal(signal.SIGTERM, on_signal)
    signal.signal(signal.SIGINT, on_signal)
    print("run-point %d %s on %s" % (index, pt["name"], socket.gethostname()), flush=True)
    s, st = runner.run(pt, retry_failed=True)
    print("run-point %d %s: %s (exit %s%s)" % (index, pt["name"], s, st.get("exit_status"),
                                              (": " + st["last_stderr"])
                                              if s == "failed" and st.get("last_stderr") else ""),
          flush=True)
    if s == "failed":
        rc = st.get("exit_status")
        return rc if isinstance(rc, int) and rc > 0 else 1
    return 0
