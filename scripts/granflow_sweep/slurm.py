"""Slurm: array jobs of packed points, job records, the queue, waiting and resubmitting.

DIR/slurm/ holds

    jobs.json           every submission: job id, kind (array, finish, probe), task list
    tasks-<stamp>-<c>.json   a chunk's task list: task i runs the points tasks[i]
    <job>_<task>.out    task logs (sweep.sbatch's --output)
    finish-<job>.out    the dependent collect + figures job's log
    probe-<job>.out, probe.json   the compute-node check
    submit.lock         flock held while a submitter decides and submits

A point is queued while a task of a recorded array job that lists it is in
squeue (pending, running, requeued, ...); it is running while its lock is held
(runner.point_state).  The submitter never submits a queued or running point.
"""

import os
import re
import shlex
import shutil
import subprocess
import sys
import time

from . import runner
from .runner import RunError

TEMPLATE_MARK = "granflow-sweep-template 3"
LIVE = {"PENDING", "RUNNING", "CONFIGURING", "COMPLETING", "REQUEUED", "REQUEUE_HOLD",
        "REQUEUE_FED", "RESIZING", "SUSPENDED", "SIGNALING", "STAGE_OUT", "STOPPED",
        "RESV_DEL_HOLD", "SPECIAL_EXIT"}
SLACK = 60           # Slurm may send the --signal up to 60 s early (sbatch(1))
MIN_RUN = 60         # a task must have at least this long before its stop signal


# ---------------------------------------------------------------- pure helpers

def parse_time(s):
    """Seconds of a Slurm time limit: M, M:S, H:M:S, D-H, D-H:M, D-H:M:S."""
    if s is None:
        return None
    txt = str(s).strip()
    m = re.match(r"^(?:(\d+)-)?(\d+)(?::(\d+))?(?::(\d+))?$", txt)
    if not m:
        raise RunError("--time %r: not a Slurm time (MM, MM:SS, HH:MM:SS, D-HH, D-HH:MM, "
                       "D-HH:MM:SS)" % txt)
    d, a, b, c = m.groups()
    a, b, c = int(a), b and int(b), c and int(c)
    if d is not None:
        d = int(d)
        h, mi, se = a, b or 0, c or 0
        return ((d * 24 + h) * 60 + mi) * 60 + se
    if c is not None:
        return (a * 60 + b) * 60 + c
    if b is not None:
        return a * 60 + b
    return a * 60


def signal_margin(limit):
    """Seconds before the time limit at which the batch shell gets SIGTERM: a tenth of
    the limit, at least 30 s and at most 300 s (granflowd's snapshot takes about a
    second per 10^5 disks); 120 s without a known limit.  Refused (RunError) when the
    limit leaves a task less than MIN_RUN seconds before the signal, counting the 60 s
    Slurm may signal early."""
    if limit is None:
        return 120
    margin = int(min(300, max(30, limit // 10)))
    if limit - margin - SLACK < MIN_RUN:
        raise RunError("--time %s leaves no time to run: the stop signal comes %d s before "
                       "the limit, and Slurm may send it up to %d s earlier, so a task could "
                       "be stopped after %d s; give --time of at least %s"
                       % (fmt_limit(limit), margin, SLACK, max(0, limit - margin - SLACK),
                          fmt_limit(MIN_RUN + SLACK + 30 + 1)))
    return margin


def fmt_limit(s):
    return "%02d:%02d:%02d" % (s // 3600, (s // 60) % 60, s % 60)


def pack(indices, per_task):
    """Consecutive groups of PER_TASK point indices (the last may be shorter)."""
    per_task = max(1, int(per_task))
    return [indices[i:i + per_task] for i in range(0, len(indices), per_task)]


def chunk(tasks, max_array):
    """Split a task list into arrays of at most MAX_ARRAY tasks, each submitted with
    indices 0..m-1 (Slurm's largest array index is MaxArraySize - 1)."""
    m = max(1, int(max_array))
    return [tasks[i:i + m] for i in range(0, len(tasks), m)]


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


def parse_config(text):
    """`scontrol show config` lines 'Key = value' -> dict."""
    conf = {}
    for line in text.splitlines():
        m = re.match(r"^\s*([A-Za-z][A-Za-z0-9_]*)\s*=\s*(.*?)\s*$", line)
        if m:
            conf[m.group(1)] = m.group(2)
    return conf


def parse_squeue(text):
    """'JOBID_TASK STATE' lines (squeue -h -r -o '%i %T') -> {id: state}."""
    out = {}
    for line in text.splitlines():
        f = line.split()
        if len(f) >= 2:
            out[f[0]] = f[1]
    return out


# ---------------------------------------------------------------- the site

def _run(cmd, timeout=60):
    try:
        r = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                           timeout=timeout, stdin=subprocess.DEVNULL)
    except FileNotFoundError:
        raise RunError("%s not found in PATH (Slurm client commands are needed for --slurm)"
                       % cmd[0])
    except subprocess.TimeoutExpired:
        raise RunError("%s did not answer in %d s" % (" ".join(cmd[:2]), timeout))
    return r


def max_array_size():
    """MaxArraySize from `scontrol show config` (Slurm's default 1001 if not shown)."""
    if not shutil.which("scontrol"):
        return 1001
    r = _run(["scontrol", "show", "config"])
    if r.returncode != 0:
        return 1001
    v = parse_config(r.stdout).get("MaxArraySize", "1001")
    try:
        return max(1, int(v.split()[0]))
    except ValueError:
        return 1001


def squeue_me():
    """{JOB_TASK or JOB: state} of this user's jobs, array tasks one per line."""
    import getpass
    r = _run(["squeue", "-h", "-r", "-u", getpass.getuser(), "-o", "%i %T"])
    if r.returncode != 0:
        raise RunError("squeue failed (exit %d): %s; cannot tell which points are queued, "
                       "so nothing is submitted" % (r.returncode, r.stderr.strip()))
    return parse_squeue(r.stdout)


# ---------------------------------------------------------------- job records

def sdir(out):
    return os.path.join(out, "slurm")


def records(out):
    return runner.read_json(os.path.join(sdir(out), "jobs.json"), []) or []


def add_record(out, rec):
    recs = records(out)
    recs.append(rec)
    runner.write_json(os.path.join(sdir(out), "jobs.json"), recs)


def task_lists(out, rec):
    cache = rec.get("_tasks")
    if cache is None:
        cache = runner.read_json(os.path.join(sdir(out), rec["tasks_file"]), []) or []
    return cache


def live_view(out, queue=None):
    """(queued point indices, live array tasks, running array tasks, live job ids) from
    the records and squeue."""
    recs = [r for r in records(out) if r.get("kind") == "array"]
    if not recs:
        return set(), 0, 0, set()
    q = squeue_me() if queue is None else queue
    queued, live, running, jobs = set(), 0, 0, set()
    for rec in recs:
        job = str(rec["job"])
        tasks = task_lists(out, rec)
        for i, pts in enumerate(tasks):
            s = q.get("%s_%d" % (job, i))
            if s is None and len(tasks) == 1:
                s = q.get(job)
            if s is None or s.split()[0] not in LIVE:
                continue
            live += 1
            jobs.add(job)
            if s == "RUNNING":
                running += 1
            queued.update(pts)
    return queued, live, running, jobs


def live_finish_jobs(out, queue):
    return [str(r["job"]) for r in records(out) if r.get("kind") == "finish"
            and any(k == str(r["job"]) or k.startswith(str(r["job"]) + "_") for k in queue)]


# ---------------------------------------------------------------- template

TEMPLATE = """#!/bin/bash
# {mark}
# {out}/sweep.sbatch - granflow sweep {name}: the Slurm array job template.
# Written once by granflow-sweep and never overwritten: edit it freely (modules,
# environment, #SBATCH lines).  granflow-sweep submits it as
#   sbatch --array=0-(m-1)[%K] --time=... --signal=B:TERM@<margin> --cpus-per-task=C
#          [--partition --account --qos --mem --constraint --mail-type --sbatch-arg ...]
#          sweep.sbatch slurm/tasks-<stamp>-<chunk>.json
# Options on the sbatch command line override #SBATCH lines below.  Array task i runs
# the points listed in tasks[i] of that file, C at a time (`granflow-sweep run-task`):
# each skips a finished point, resumes an interrupted one from its newest snapshot and
# records failures in points/<name>/status.json.  SIGTERM (the --signal before the
# time limit, scancel) is passed on: every granflowd writes a snapshot and exits 0.
#SBATCH --job-name=gf-{name}
#SBATCH --ntasks=1
#SBATCH --output={out}/slurm/%A_%a.out
#SBATCH --open-mode=append
#SBATCH --chdir={out}
# Requeue after preemption or a node failure (if the cluster allows it).
#SBATCH --requeue

py={python}
tool={tool}
"$py" "$tool" run-task {out} "$1" "$SLURM_ARRAY_TASK_ID" &
child=$!
# SIGTERM to this shell alone (--signal=B:TERM@...) goes on as SIGUSR1: run-task then
# passes SIGTERM to each granflowd, unless Slurm signalled every process of the job
# (scancel, a time limit), granflowd included, which a second SIGTERM would disturb
trap 'kill -USR1 "$child" 2>/dev/null' TERM INT
while :; do
	wait "$child"
	rc=$?
	kill -0 "$child" 2>/dev/null || break
done
exit $rc
"""


def tool_path():
    return os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                        "granflow-sweep")


def python_path():
    return sys.executable or "/usr/bin/python3"


def ensure_template(plan):
    """DIR/sweep.sbatch: written if missing (an older generated one is moved aside)."""
    out = plan["out"]
    os.makedirs(sdir(out), exist_ok=True)
    path = os.path.join(out, "sweep.sbatch")
    if os.path.exists(path):
        with open(path, encoding="utf-8", errors="replace") as f:
            if TEMPLATE_MARK in f.read():
                return path, False
        os.replace(path, path + ".old")
        print("note: %s was written by an older granflow-sweep; moved to sweep.sbatch.old"
              % path)
    text = TEMPLATE.format(mark=TEMPLATE_MARK, out=shlex.quote(out), name=plan["name"],
                           python=shlex.quote(python_path()), tool=shlex.quote(tool_path()))
    with open(path, "w", encoding="utf-8") as f:
        f.write(text)
    os.chmod(path, 0o755)
    return path, True


# ---------------------------------------------------------------- submitting

class Options:
    """The sbatch options of a submission (from the command line)."""

    def __init__(self, a):
        self.partition = a.partition
        self.time = a.time
        self.limit = parse_time(a.time)
        self.margin = signal_margin(self.limit)
        self.array_max = a.array_max
        self.account = a.account
        self.qos = a.qos
        self.mem = a.mem
        self.constraint = a.constraint
        self.mail_type = a.mail_type
        self.extra = list(a.sbatch_arg or [])
        self.points_per_task = a.points_per_task
        self.cpus = a.cpus_per_task
        for flag, v in (("--array-max", a.array_max), ("--points-per-task", a.points_per_task),
                        ("--cpus-per-task", a.cpus_per_task)):
            if v is not None and v < 1:
                raise RunError("%s %d: must be >= 1" % (flag, v))
        if a.retries < 0:
            raise RunError("--retries %d: must be >= 0" % a.retries)

    def site(self):
        """Options every job of the sweep gets."""
        o = []
        for flag, v in (("--partition", self.partition), ("--account", self.account),
                        ("--qos", self.qos), ("--constraint", self.constraint),
                        ("--mail-type", self.mail_type)):
            if v:
                o.append("%s=%s" % (flag, v))
        return o + self.extra

    def array(self, m):
        o = ["--array=0-%d%s" % (m - 1, ("%%%d" % self.array_max) if self.array_max else ""),
             "--signal=B:TERM@%d" % self.margin, "--cpus-per-task=%d" % self.cpus]
        if self.time:
            o.append("--time=%s" % self.time)
        if self.mem:
            o.append("--mem=%s" % self.mem)
        return o + self.site()


def sbatch(args, what):
    r = _run(["sbatch", "--parsable"] + args, timeout=120)
    if r.returncode != 0:
        msg = (r.stderr.strip() or r.stdout.strip() or "(no message)").splitlines()[-1]
        raise RunError("sbatch (%s) failed (exit %d): %s" % (what, r.returncode, msg))
    return r.stdout.strip().split(";")[0]


class SubmitLock:
    def __init__(self, out):
        self.path = os.path.join(sdir(out), "submit.lock")

    def __enter__(self):
        os.makedirs(os.path.dirname(self.path), exist_ok=True)
        end = time.time() + 60
        while runner.acquire_lock(self.path) is None:
            if time.time() > end:
                raise RunError("another granflow-sweep is submitting this sweep (it holds "
                               "%s)" % self.path)
            time.sleep(0.5)
        return self

    def __exit__(self, *exc):
        runner.release_lock(self.path)


def selection(plan, queued, retry_failed):
    """(indices to submit, {state: count}) over every point."""
    c = {s: 0 for s in runner.STATES}
    todo = []
    for pt in plan["points"]:
        s, _ = runner.point_state(plan["out"], pt, queued)
        c[s] += 1
        if s in ("pending", "interrupted") or (s == "failed" and retry_failed):
            todo.append(pt["index"])
    return todo, c


def submit(plan, opt, retry_failed=False, dry_run=False, round_=0, quiet=False):
    """Submit every point that is not done, running or queued (nor failed, unless
    RETRY_FAILED) as packed, chunked arrays.  Returns (job ids, submitted indices,
    counts)."""
    out = plan["out"]
    with SubmitLock(out) if not dry_run else _Null():
        queued, _, _, _ = live_view(out)
        todo, c = selection(plan, queued, retry_failed)
        tasks = pack(todo, opt.points_per_task)
        amax = max_array_size()
        chunks = chunk(tasks, amax)
        n = len(plan["points"])
        if not quiet:
            print("sweep %s: %d points: %d done, %d running, %d queued, %d failed%s, "
                  "%d to submit" % (plan["name"], n, c["done"], c["running"], c["queued"],
                                    c["failed"],
                                    "" if retry_failed or not c["failed"]
                                    else " (kept; --retry-failed resubmits them)", len(todo)))
        if not todo:
            return [], [], c
        path, _new = ensure_template(plan) if not dry_run else (
            os.path.join(out, "sweep.sbatch"), False)
        stamp = time.strftime("%Y%m%dT%H%M%S") + "-%d" % os.getpid()
        jobs = []
        for k, ch in enumerate(chunks):
            tf = "tasks-%s-%d.json" % (stamp, k)
            args = opt.array(len(ch)) + [path, os.path.join(sdir(out), tf)]
            what = "%d tasks of %s point(s), points %s" % (
                len(ch), opt.points_per_task, compress_ranges([i for t in ch for i in t]))
            if dry_run:
                print("would submit: sbatch --parsable %s   # %s"
                      % (" ".join(shlex.quote(x) for x in args), what))
                continue
            runner.write_json(os.path.join(sdir(out), tf), ch)
            job = sbatch(args, "array chunk %d" % k)
            add_record(out, {"job": job, "kind": "array", "tasks_file": tf, "tasks": len(ch),
                             "points": sum(len(t) for t in ch), "round": round_,
                             "submitted": time.strftime("%Y-%m-%dT%H:%M:%S"),
                             "sbatch": args})
            jobs.append(job)
            print("submitted job %s: %s" % (job, what), flush=True)
        if dry_run:
            print("dry run: nothing submitted (%d array job(s), %d tasks, MaxArraySize %d)"
                  % (len(chunks), len(tasks), amax))
        return jobs, todo, c


class _Null:
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False


def submit_finish(plan, opt, after, figures_opts=""):
    """The collect + figures job, started when every job in AFTER has ended."""
    out = plan["out"]
    args = ["--job-name=gf-%s-finish" % plan["name"], "--ntasks=1", "--cpus-per-task=1",
            "--dependency=afterany:%s" % ":".join(after), "--kill-on-invalid-dep=yes",
            "--output=%s" % os.path.join(sdir(out), "finish-%j.out"),
            "--chdir=%s" % out] + (["--time=%s" % opt.time] if opt.time else []) + opt.site()
    wrap = "%s %s finish %s" % (shlex.quote(python_path()), shlex.quote(tool_path()),
                                shlex.quote(out))
    job = sbatch(args + ["--wrap", wrap], "collect + figures")
    add_record(out, {"job": job, "kind": "finish", "after": after,
                     "submitted": time.strftime("%Y-%m-%dT%H:%M:%S")})
    print("submitted job %s: collect + figures after job(s) %s end (log %s)"
          % (job, ",".join(after), os.path.join(sdir(out), "finish-%s.out" % job)))
    return job


# ---------------------------------------------------------------- probe

def probe_node_cli(out, granflowd):
    """On a compute node: check Python's modules, granflowd and the sweep directory;
    write DIR/slurm/probe.json (which the submitter then reads, so the file system is
    shared)."""
    import socket
    res = {"host": socket.gethostname(), "python": sys.executable, "problems": []}
    for mod in ("yaml", "h5py", "numpy"):
        try:
            __import__(mod)
        except ImportError as e:
            res["problems"].append("python %s cannot import %s: %s" % (sys.executable, mod, e))
    if not (os.path.isfile(granflowd) and os.access(granflowd, os.X_OK)):
        res["problems"].append("granflowd %s is not an executable file here" % granflowd)
    else:
        plan = runner.load_plan(out)
        scene = None
        for pt in plan["points"]:
            p = os.path.join(runner.point_dir(out, pt), "scene.yaml")
            if os.path.exists(p):
                scene = p
                break
        if scene:
            r = subprocess.run([granflowd, "--check", scene], stdout=subprocess.DEVNULL,
                               stderr=subprocess.PIPE, text=True)
            if r.returncode != 0:
                res["problems"].append("granflowd --check %s: exit %d: %s"
                                       % (scene, r.returncode, r.stderr.strip()[-200:]))
    res["ok"] = not res["problems"]
    runner.write_json(os.path.join(sdir(out), "probe.json"), res)
    for p in res["problems"]:
        print("probe: %s" % p, file=sys.stderr)
    print("probe on %s: %s" % (res["host"], "ok" if res["ok"] else "FAILED"))
    return 0 if res["ok"] else 1


def probe(plan, opt):
    """A one-task job (sbatch --wait) that runs probe-node on a compute node."""
    out = plan["out"]
    pj = os.path.join(sdir(out), "probe.json")
    try:
        os.unlink(pj)
    except OSError:
        pass
    os.makedirs(sdir(out), exist_ok=True)
    args = ["--wait", "--job-name=gf-%s-probe" % plan["name"], "--ntasks=1",
            "--cpus-per-task=1", "--time=00:05:00",
            "--output=%s" % os.path.join(sdir(out), "probe-%j.out"),
            "--chdir=%s" % out] + opt.site()
    wrap = "%s %s probe-node %s %s" % (shlex.quote(python_path()), shlex.quote(tool_path()),
                                       shlex.quote(out), shlex.quote(plan["granflowd"]))
    print("probe: a one-task job checks python, granflowd and %s on a compute node ..." % out,
          flush=True)
    r = _run(["sbatch", "--parsable"] + args + ["--wrap", wrap], timeout=3600)
    res = runner.read_json(pj)
    if res is None:
        raise RunError("probe job failed (sbatch exit %d%s) and wrote no %s: the sweep "
                       "directory is not shared with the compute nodes, or python %s / %s "
                       "is not there; see %s" % (
                           r.returncode, ": " + r.stderr.strip() if r.stderr.strip() else "",
                           pj, python_path(), tool_path(),
                           os.path.join(sdir(out), "probe-*.out")))
    if not res.get("ok"):
        raise RunError("probe on %s: %s" % (res.get("host"), "; ".join(res["problems"])))
    print("probe on %s: python modules, granflowd and the sweep directory reachable"
          % res.get("host"))


# ---------------------------------------------------------------- run-task

def run_task_cli(out, tasks_file, index):
    plan = runner.load_plan(out)
    tf = tasks_file if os.path.isabs(tasks_file) else os.path.join(sdir(out), tasks_file)
    tasks = runner.read_json(tf)
    if tasks is None:
        raise RunError("cannot read the task list %s" % tf)
    if not 0 <= index < len(tasks):
        raise RunError("task %d out of range 0..%d of %s" % (index, len(tasks) - 1, tf))
    idx = [i for i in tasks[index] if 0 <= i < len(plan["points"])]
    gd = plan["granflowd"]
    if not (os.path.isfile(gd) and os.access(gd, os.X_OK)):
        import socket
        msg = "granflowd %s is not an executable file on %s" % (gd, socket.gethostname())
        for i in idx:
            runner.record_failure(out, plan["points"][i], msg)
        print("run-task: %s" % msg, file=sys.stderr)
        return 1
    cpus = int(os.environ.get("SLURM_CPUS_PER_TASK", "1") or 1)
    c = runner.run_local(plan, max(1, cpus), retry_failed=True, quiet=True, indices=idx,
                         label="run-task %d of %s" % (index, os.path.basename(tf)),
                         slurm_task=True)
    states = [runner.point_state(out, plan["points"][i])[0] for i in idx]
    del c
    print("run-task %d: %s" % (index, ", ".join("%s %s" % (plan["points"][i]["name"], s)
                                                for i, s in zip(idx, states))), flush=True)
    return 1 if "failed" in states else 0


# ---------------------------------------------------------------- waiting

def follow(plan, opt, retries, retry_failed, poll=10.0, every=30.0):
    """Follow the queue until no task of the sweep is live; resubmit interrupted points
    up to RETRIES times.  Returns the final counts."""
    out = plan["out"]
    n = len(plan["points"])
    rate = runner.Rate()
    last_done = None
    last_print = 0.0
    round_ = 0
    line = None
    while True:
        queue = squeue_me()
        queued, live, running, _ = live_view(out, queue)
        c, walls = runner.counts(plan, queued)
        now = time.time()
        if last_done is not None and c["done"] > last_done:
            rate.add(c["done"] - last_done, now)
        last_done = c["done"]
        if live == 0 and c["running"] == 0:
            left = c["pending"] + c["interrupted"] + (c["failed"] if retry_failed else 0)
            if left and round_ < retries:
                round_ += 1
                print("[%s] no task left in the queue; %d point(s) unfinished (%d interrupted):"
                      " resubmitting, round %d of %d" % (time.strftime("%H:%M:%S"), left,
                                                       c["interrupted"], round_, retries),
                      flush=True)
                jobs, _, _ = submit(plan, opt, retry_failed, round_=round_, quiet=True)
                continue
            print("[%s] %s" % (time.strftime("%H:%M:%S"),
                               runner.progress_line(c, n, None if runner.unfinished(c) else 0)),
                  flush=True)
            return c, round_
        mean = sum(walls) / len(walls) if walls else None
        parallel = running * min(opt.cpus, opt.points_per_task)
        eta = runner.eta_seconds(runner.unfinished(c), mean, parallel, rate.rate(now))
        new = runner.progress_line(c, n, eta) + "  (tasks: %d running, %d queued)" % (
            running, live - running)
        if new != line and now - last_print >= every or now - last_print >= 10 * every:
            print("[%s] %s" % (time.strftime("%H:%M:%S"), new), flush=True)
            line, last_print = new, now
        time.sleep(poll)
