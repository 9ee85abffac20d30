#!/bin/bash
# test-slurm.sh GRANFLOWD GRANFLOW_SWEEP SLURM4.yaml - granflow-sweep on a real Slurm:
# starts, as root, a private munged and a single-node slurmctld + slurmd on this
# host (configuration, state, spool, logs and ports of its own in a temporary
# directory; no cgroups; MaxArraySize=3), then
#  1. a dry run lists two array chunks (3 + 1 tasks) and submits nothing;
#     a --time that leaves no time to run is refused (exit 2);
#  2. `run SLURM4.yaml --slurm --wait --probe`: the probe job checks the compute
#     node; the 4 points go as two arrays (MaxArraySize 3); a second submission
#     while they are queued submits nothing; one running task is cancelled
#     (scancel) midway and another one's batch shell gets SIGTERM (as from
#     --signal=B:TERM@...); the waiting command resubmits both by itself (with
#     the hand-edited sweep.sbatch), the points resume from their snapshots, and
#     the command ends with the table and the figures and exit 0;
#  3. a replica sweep (2 grid points x 4 seeds, N = 64) with --points-per-task 2
#     --cpus-per-task 2: 4 tasks in arrays of 3 + 1, a dependent collect + figures
#     job (afterany) writes replicas.csv whose means, scatter errors and in-run
#     medians the test recomputes from table.csv;
#  4. a failing point: --wait exits 1, a rerun keeps the failure and exits 1.
# Stops every daemon it started on exit.  Exit 77 (skipped) if not root or
# Slurm/munge is not installed (scripts/packages.txt lists slurm-wlm and munge).
set -u
G=${1:?usage: test-slurm.sh GRANFLOWD GRANFLOW_SWEEP SLURM4.yaml}
SW=${2:?usage}
SWEEP=${3:?usage}
G=$(realpath "$G"); SW=$(realpath "$SW"); SWEEP=$(realpath "$SWEEP")
py=$(PATH=/usr/bin:/bin command -v python3)
MAX_ARRAY_SIZE=3
# shellcheck source=slurm-cluster.sh
. "$(dirname "$(realpath "$0")")/slurm-cluster.sh"

# wait_job JOB SECONDS: until squeue lists none of JOB's tasks
wait_job() {
	local end=$((SECONDS + $2))
	while [ $SECONDS -lt $end ]; do
		[ -z "$(squeue -h -j "$1" 2>/dev/null)" ] && return 0
		sleep 1
	done
	return 1
}
cd "$tmp" || exit 1
S="$tmp/sweep"
common=(--out "$S" --slurm --partition debug --time 00:05:00 --granflowd "$G")

# 1. dry run: the plan and the sbatch lines, nothing queued; a --time without room
"$SW" run "$SWEEP" "${common[@]}" --dry-run > dry.out 2>&1
rc=$?
nwould=$(grep -c "^would submit: sbatch" dry.out)
if [ $rc -eq 0 ] && [ "$nwould" -eq 2 ] && grep -q -- "--array=0-2 " dry.out && grep -q -- "--array=0-0 " dry.out \
	&& [ -z "$(squeue -h)" ] && [ ! -e "$S/slurm/jobs.json" ] && grep -q "4 to submit" dry.out; then
	pass "dry run: 2 arrays (3 + 1 tasks, MaxArraySize 3), nothing submitted"
else fail "dry run: exit $rc, $(cat dry.out), squeue: $(squeue -h)"; fi
"$SW" run "$SWEEP" --out "$tmp/t2" --slurm --time 00:02:00 --granflowd "$G" > t2.out 2>&1
rc=$?
[ $rc -eq 2 ] && grep -q "leaves no time to run" t2.out && [ -z "$(squeue -h)" ] \
	&& pass "--time 00:02:00 refused: $(head -c 120 t2.out)" || fail "--time 00:02:00: exit $rc: $(cat t2.out)"

# 2. one command: submit, follow, resubmit the cancelled task, table and figures
"$SW" run "$SWEEP" "${common[@]}" --wait --probe --poll 1 --progress-every 1 > wait.out 2>&1 &
waiter=$!
jobs1=
for _ in $(seq 1 240); do
	[ -f "$S/slurm/jobs.json" ] && jobs1=$("$py" -c 'import json,sys; print(" ".join(str(r["job"]) for r in json.load(open(sys.argv[1]))))' "$S/slurm/jobs.json") \
		&& [ "$(echo $jobs1 | wc -w)" -ge 2 ] && break
	sleep 0.5
done
[ "$(echo $jobs1 | wc -w)" -eq 2 ] && pass "submitted as two array jobs: $jobs1" || fail "array jobs: '$jobs1': $(cat wait.out)"
grep -q "probe on .*reachable" wait.out && pass "probe job: $(grep 'probe on' wait.out)" || fail "probe: $(cat wait.out)"
# hand edit of the template: kept, and used by the resubmission
sed -i 's/^#SBATCH --requeue$/&\necho "hand edit kept"/' "$S/sweep.sbatch"
# the same command again while they are queued: nothing submitted twice
"$SW" run "$SWEEP" "${common[@]}" --no-finish > again.out 2>&1
rc=$?
if [ $rc -eq 0 ] && grep -q " 0 to submit" again.out && ! grep -q "^submitted job" again.out; then
	pass "second submission while queued: $(head -n 1 again.out)"
else fail "second submission: exit $rc: $(cat again.out)"; fi
# running_task [EXCEPT]: a running task (not EXCEPT) whose point has a snapshot
running_task() {
	victim= vdir=
	for _ in $(seq 1 240); do
		for t in $(squeue -h -r -t RUNNING -o %i 2>/dev/null); do
			[ "$t" = "${1:-}" ] && continue
			pd=$(grep -l "\"slurm_job\": \"$t\"" "$S"/points/*/status.json 2>/dev/null | head -n 1)
			[ -n "$pd" ] && ls "$(dirname "$pd")"/snapshots/snap-*.h5 >/dev/null 2>&1 \
				&& { victim=$t; vdir=$(dirname "$pd"); return 0; }
		done
		sleep 0.5
	done
	return 1
}
# one running task cancelled (Slurm signals all its processes), and the batch shell
# of another one signalled alone (what --signal=B:TERM@... does before the time limit)
if running_task; then
	scancel "$victim"
	v1=$victim vdir1=$vdir
	pass "cancelled running task $v1 ($(basename "$vdir1")) midway"
else fail "no running task with a snapshot to cancel"; fi
if running_task "${v1:-}"; then
	scancel --batch --signal=TERM "$victim"
	v2=$victim vdir2=$vdir
	pass "SIGTERM to the batch shell of running task $v2 ($(basename "$vdir2"))"
else fail "no second running task with a snapshot"; fi
wait "$waiter"; rc=$?
if [ $rc -eq 0 ] && grep -q "2 point(s) unfinished (2 interrupted): resubmitting, round 1" wait.out; then
	pass "--wait: exit 0 after resubmitting: $(grep resubmitting wait.out | head -n 1)"
else fail "--wait: exit $rc: $(tail -n 20 wait.out)"; fi
eta_re='ETA [0-9]+:[0-9]{2}:[0-9]{2}  \(tasks: [1-9][0-9]* running'
grep -Eq "$eta_re" wait.out && pass "progress with an ETA while tasks run: $(grep -E "$eta_re" wait.out | tail -n 1)" \
	|| fail "no ETA line: $(cat wait.out)"
grep -q "hand edit kept" "$S/sweep.sbatch" && grep -q "hand edit kept" "$S"/slurm/*.out \
	&& pass "hand-edited sweep.sbatch kept and used by the resubmission" || fail "template edit lost or unused"
grep -q "from Slurm (granflowd got it too)" "$S/slurm/${v1:-x}.out" && grep -q "passing SIGTERM to granflowd" "$S/slurm/${v2:-x}.out" \
	&& pass "scancel: not passed on (granflowd got it); batch shell only: passed on" \
	|| fail "signal logs: $(cat "$S/slurm/${v1:-x}.out" "$S/slurm/${v2:-x}.out")"
"$py" - "$S" "${vdir1:-none}" "${vdir2:-none}" > chk 2>&1 <<'EOP'
import csv, glob, json, math, os, sys
d, vdirs = sys.argv[1], sys.argv[2:]
rows = list(csv.DictReader(open(os.path.join(d, "table.csv"))))
assert len(rows) == 4, "%d rows" % len(rows)
for r in rows:
    assert r["phase"] == "done", (r["name"], r["phase"])
    for k in ("N1", "N1_stderr", "N1_c", "N1_c_stderr", "p", "mu"):
        assert math.isfinite(float(r[k])), (r["name"], k, r[k])
    assert float(r["N1_stderr"]) > 0
for vdir in vdirs:
    st = json.load(open(os.path.join(vdir, "status.json")))
    assert st["attempts"] == 2 and st["resumed"], st
    err = open(os.path.join(vdir, "granflowd.err")).read()
    assert "resuming from" in err, err[-300:]
snaps = glob.glob(os.path.join(d, "points", "*", "snapshots", "snap-*.h5"))
assert len(snaps) == 4, "snapshots_after_done last: %d snapshots for 4 points" % len(snaps)
for f in ("fig2a", "fig2b", "fig3", "fig6", "fig9", "relaxation"):
    assert os.path.getsize(os.path.join(d, "figures", f + ".png")) > 5000, f
recs = json.load(open(os.path.join(d, "slurm", "jobs.json")))
arr = [r for r in recs if r["kind"] == "array"]
pts = sorted(i for r in arr for t in json.load(open(os.path.join(d, "slurm", r["tasks_file"])))
             for i in t)
assert len(arr) == 3 and [r["tasks"] for r in arr] == [3, 1, 2], recs
assert len(pts) == 6 and len(set(pts)) == 4, pts
print("slurm --wait ok: 4 rows done, %s resumed, 1 snapshot each, 6 figures, "
      "points submitted %s" % (" and ".join(os.path.basename(v) for v in vdirs), pts))
EOP
grep -q "slurm --wait ok" chk && pass "$(cat chk)" || fail "table: $(cat chk)"
"$SW" run "$SWEEP" "${common[@]}" --no-finish > third.out 2>&1
rc=$?
[ $rc -eq 0 ] && grep -q "4 done, 0 running, 0 queued, 0 failed, 0 to submit" third.out && grep -q "nothing queued" third.out \
	&& pass "third run: $(head -n 1 third.out)" || fail "third run: exit $rc: $(cat third.out)"

# 3. replicas, packed 2 points per task, arrays of 3 + 1 tasks, a dependent finish job
cat > "$tmp/rep.yaml" <<EOS
name: rep
base: $(dirname "$SWEEP")/../../etc/granflow/scenes/usf-nu0.50-e0.70.yaml
axes: {collisions.restitution: [0.7, 0.9]}
replicas: 4
snapshots_after_done: none
set: {particles.count: 64, particles.area_fraction: 0.4, run.equilibrate: 50, run.measure: 600,
      run.target_error: {}, observables: [temperature, shear_rate, stress]}
EOS
R="$tmp/rep"
"$SW" run "$tmp/rep.yaml" --out "$R" --slurm --partition debug --time 00:05:00 --granflowd "$G" \
	--points-per-task 2 --cpus-per-task 2 --sbatch-arg=--comment=granflowtest > rep.out 2>&1
rc=$?
fin=$(sed -n 's/^submitted job \([0-9]*\): collect + figures.*/\1/p' rep.out)
[ $rc -eq 0 ] && [ -n "$fin" ] && [ "$(grep -c '^submitted job .*tasks of 2 point' rep.out)" -eq 2 ] \
	&& pass "replica sweep: 2 arrays of 2-point tasks and finish job $fin" || fail "replica submit: exit $rc: $(cat rep.out)"
wait_job "$fin" 300 || fail "finish job $fin still queued after 300 s"
for _ in $(seq 1 20); do [ -f "$R/replicas.csv" ] && break; sleep 0.5; done
grep -q "figures: wrote" "$R"/slurm/finish-"$fin".out && pass "finish job wrote the figures" \
	|| fail "finish log: $(cat "$R"/slurm/finish-*.out)"
"$py" - "$R" > chk 2>&1 <<'EOP'
import csv, json, math, os, statistics, sys
d = sys.argv[1]
rows = list(csv.DictReader(open(os.path.join(d, "table.csv"))))
reps = list(csv.DictReader(open(os.path.join(d, "replicas.csv"))))
assert len(rows) == 8 and all(r["phase"] == "done" for r in rows), [r["phase"] for r in rows]
assert len(reps) == 2, len(reps)
for g in reps:
    mine = [r for r in rows if r["collisions.restitution"] == g["collisions.restitution"]]
    assert len(mine) == 4 and g["replicas_done"] == "4", g
    assert sorted(int(r["run.seed"]) for r in mine) == [1, 2, 3, 4]
    for q in ("T", "N1", "p"):
        m = [float(r[q]) for r in mine]
        s = [float(r[q + "_stderr"]) for r in mine]
        sd = statistics.stdev(m)
        want = (statistics.mean(m), sd / 2, statistics.median(s), statistics.median(s) / sd)
        got = tuple(float(g[q + k]) for k in ("_mean", "_stderr", "_inrun_median", "_ratio"))
        assert all(abs(a - b) <= 1e-9 * max(1, abs(a)) for a, b in zip(want, got)), (q, want, got)
recs = json.load(open(os.path.join(d, "slurm", "jobs.json")))
arr = [r for r in recs if r["kind"] == "array"]
assert [r["tasks"] for r in arr] == [3, 1], arr
for r in arr:
    assert "--cpus-per-task=2" in r["sbatch"] and "--comment=granflowtest" in r["sbatch"], r
    assert all(len(t) == 2 for t in json.load(open(os.path.join(d, "slurm", r["tasks_file"]))))
snaps = [p for p in os.listdir(os.path.join(d, "points")) if os.path.isdir(os.path.join(d, "points", p, "snapshots"))]
assert not snaps, "snapshots_after_done none left %s" % snaps
print("replicas ok: 2 groups x 4 seeds, mean/scatter/in-run median/ratio recomputed, arrays 3 + 1 of 2-point tasks")
EOP
grep -q "replicas ok" chk && pass "$(cat chk)" || fail "replicas: $(cat chk)"

# 4. a point that fails (64 disks cannot start at nu = 0.85): --wait exits 1; the same
# command again keeps it (exit 1, nothing submitted, counted as failed, not done)
cat > "$tmp/bad.yaml" <<EOS
base: $(dirname "$SWEEP")/../../etc/granflow/scenes/usf-nu0.50-e0.70.yaml
axes: {particles.area_fraction: [0.4, 0.85]}
set: {particles.count: 64, run.equilibrate: 10, run.measure: 50, run.target_error: {}}
EOS
"$SW" run "$tmp/bad.yaml" --out "$tmp/bad" --slurm --wait --poll 1 --time 00:05:00 --granflowd "$G" > bad1.out 2>&1
rc1=$?
"$SW" run "$tmp/bad.yaml" --out "$tmp/bad" --slurm --time 00:05:00 --granflowd "$G" > bad2.out 2>&1
rc2=$?
if [ $rc1 -eq 1 ] && grep -q "done 1/2  running 0  failed 1" bad1.out && [ $rc2 -eq 1 ] \
	&& grep -q "1 done, 0 running, 0 queued, 1 failed (kept; --retry-failed resubmits them), 0 to submit" bad2.out; then
	pass "failed point: --wait exits 1, the rerun keeps it: $(head -n 1 bad2.out)"
else fail "failed point: exits $rc1, $rc2: $(cat bad1.out bad2.out)"; fi

finish
