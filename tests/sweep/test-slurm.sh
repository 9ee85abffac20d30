#!/bin/bash
# test-slurm.sh GRANFLOWD GRANFLOW_SWEEP SLURM4.yaml - granflow-sweep on a real Slurm:
# starts, as root, a private munged and a single-node slurmctld + slurmd on this
# host (configuration, state, spool, logs and ports of its own in a temporary
# directory; no cgroups), submits a 4-point sweep with `granflow-sweep run
# --slurm`, sends SIGTERM to the batch shells of the running array tasks
# (scancel --batch --signal=TERM, what --signal=B:TERM@120 does before a time
# limit), checks that they checkpointed, reruns the same command (which
# resubmits only the unfinished points, which resume from their snapshots),
# collects and checks 4 rows with finite N1 and stderr.  Stops every daemon it
# started on exit.  Exit 77 (skipped) if not root or Slurm/munge is not installed
# (scripts/packages.txt lists slurm-wlm and munge).
set -u
G=${1:?usage: test-slurm.sh GRANFLOWD GRANFLOW_SWEEP SLURM4.yaml}
SW=${2:?usage}
SWEEP=${3:?usage}
G=$(realpath "$G"); SW=$(realpath "$SW"); SWEEP=$(realpath "$SWEEP")
py=$(PATH=/usr/bin:/bin command -v python3)
if [ "$(id -u)" -ne 0 ]; then echo "skip: needs root to start slurmctld/slurmd"; exit 77; fi
for p in munged mungekey slurmctld slurmd sbatch squeue scancel sinfo; do
	PATH=$PATH:/usr/sbin:/sbin command -v $p >/dev/null || { echo "skip: $p not installed"; exit 77; }
done
export PATH=$PATH:/usr/sbin:/sbin
tmp=$(mktemp -d "${TMPDIR:-/tmp}/granflow-slurm.XXXXXX") || exit 1
chmod 755 "$tmp"
ctld= slurmd_pid= munge_pid=
cleanup() {
	if [ -n "$ctld" ]; then
		scancel --full --quiet --user=root 2>/dev/null
		for _ in $(seq 1 40); do
			[ -z "$(squeue -h 2>/dev/null)" ] && break
			sleep 0.5
		done
	fi
	for p in $slurmd_pid $ctld; do kill "$p" 2>/dev/null; done
	for p in $slurmd_pid $ctld; do
		for _ in $(seq 1 40); do kill -0 "$p" 2>/dev/null || break; sleep 0.25; done
		kill -9 "$p" 2>/dev/null
	done
	[ -n "$munge_pid" ] && kill "$munge_pid" 2>/dev/null
	if [ "${KEEP:-0}" = 1 ]; then echo "kept $tmp"; else rm -rf "$tmp"; fi
}
trap cleanup EXIT
fails=0; passes=0
fail() { echo "FAIL: $*"; fails=$((fails + 1)); }
pass() { echo "ok: $*"; passes=$((passes + 1)); }
die() { echo "FAIL: $*"; for f in "$tmp"/slurmctld.log "$tmp"/slurmd.log "$tmp"/munge/munged.log; do
	[ -f "$f" ] && { echo "--- $f"; tail -n 15 "$f"; }; done; exit 1; }

# munge: a fresh key, a socket of our own (its directory must be 0755)
mkdir -p "$tmp/munge" "$tmp/state" "$tmp/spool"
chmod 755 "$tmp/munge"
mungekey --create --keyfile="$tmp/munge/munge.key" || die "mungekey failed"
chmod 600 "$tmp/munge/munge.key"
munged --key-file="$tmp/munge/munge.key" --socket="$tmp/munge/munge.socket" \
	--pid-file="$tmp/munge/munged.pid" --log-file="$tmp/munge/munged.log" \
	--seed-file="$tmp/munge/munged.seed" || die "munged did not start"
munge_pid=$(cat "$tmp/munge/munged.pid")
munge -S "$tmp/munge/munge.socket" -n | unmunge -S "$tmp/munge/munge.socket" >/dev/null \
	|| die "munge credential round trip failed"
pass "munged running (pid $munge_pid)"

# two free TCP ports
read -r p1 p2 < <("$py" -c '
import socket
ss = [socket.socket() for _ in range(2)]
for s in ss: s.bind(("", 0))
print(*[s.getsockname()[1] for s in ss])')
host=$(hostname -s)
cpus=$(nproc)
cat > "$tmp/slurm.conf" <<EOS
ClusterName=granflowtest
SlurmctldHost=$host
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$tmp/munge/munge.socket
SlurmctldPort=$p1
SlurmdPort=$p2
StateSaveLocation=$tmp/state
SlurmdSpoolDir=$tmp/spool
SlurmctldPidFile=$tmp/slurmctld.pid
SlurmdPidFile=$tmp/slurmd.pid
SlurmctldLogFile=$tmp/slurmctld.log
SlurmdLogFile=$tmp/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
SwitchType=switch/none
ReturnToService=2
SchedulerType=sched/backfill
KillWait=30
NodeName=$host CPUs=$cpus RealMemory=1000 State=UNKNOWN
PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP
EOS
export SLURM_CONF="$tmp/slurm.conf"
slurmctld -D -c -f "$SLURM_CONF" > "$tmp/slurmctld.stdout" 2>&1 &
ctld=$!
for _ in $(seq 1 40); do scontrol ping 2>/dev/null | grep -q UP && break; sleep 0.5; done
scontrol ping 2>/dev/null | grep -q UP || die "slurmctld did not come up: $(tail -n 3 "$tmp/slurmctld.stdout")"
slurmd -D -f "$SLURM_CONF" > "$tmp/slurmd.stdout" 2>&1 &
slurmd_pid=$!
state=
for _ in $(seq 1 60); do
	state=$(sinfo -h -o %T 2>/dev/null)
	[ "$state" = idle ] && break
	sleep 0.5
done
[ "$state" = idle ] || die "node $host not idle (state '$state'): $(tail -n 3 "$tmp/slurmd.stdout")"
pass "slurmctld (pid $ctld) and slurmd (pid $slurmd_pid) up, node $host idle with $cpus CPUs"

# wait_job JOB SECONDS: until squeue lists none of JOB's tasks
wait_job() {
	local end=$((SECONDS + $2))
	while [ $SECONDS -lt $end ]; do
		[ -z "$(squeue -h -j "$1" 2>/dev/null)" ] && return 0
		sleep 1
	done
	return 1
}
submit() {
	"$SW" run "$SWEEP" --out "$tmp/sweep" --slurm --partition debug --time 00:10:00 \
		--granflowd "$G" > "$tmp/submit.out" 2>&1
	rc=$?
	job=$(sed -n 's/^submitted job \([0-9]*\).*/\1/p' "$tmp/submit.out")
}

cd "$tmp" || exit 1
submit
[ $rc -eq 0 ] && [ -n "$job" ] && pass "submitted job $job: $(tail -n 1 "$tmp/submit.out")" \
	|| die "submit: exit $rc: $(cat "$tmp/submit.out")"
grep -q -- "--signal=B:TERM@120" "$tmp/sweep/sweep.sbatch" && grep -q -- "--array=0-3" "$tmp/sweep/sweep.sbatch" \
	&& pass "sweep.sbatch: --array=0-3, --signal=B:TERM@120" || fail "sweep.sbatch lacks --array=0-3 or --signal"

# signal the batch shells of the running tasks once they measure, like a time limit would
running=
for _ in $(seq 1 120); do
	running=$(squeue -h -r -j "$job" -t RUNNING -o %i 2>/dev/null | tr '\n' ' ')
	[ -n "$running" ] && ls "$tmp"/sweep/points/*/snapshots/snap-*.h5 >/dev/null 2>&1 && break
	sleep 0.5
done
[ -n "$running" ] || die "no task of job $job started running"
sleep 1
running=$(squeue -h -r -j "$job" -t RUNNING -o %i 2>/dev/null | tr '\n' ' ')
# shellcheck disable=SC2086
scancel --batch --signal=TERM $running
pass "SIGTERM to the batch shells of running tasks $running"
wait_job "$job" 600 || die "job $job still queued after 600 s: $(squeue -r -j "$job")"
"$SW" status "$tmp/sweep" --points > "$tmp/status1" 2>&1
n_int=$(grep -c " interrupted " "$tmp/status1")
n_done=$(grep -c " done " "$tmp/status1")
if [ "$n_int" -ge 1 ] && [ $((n_int + n_done)) -eq 4 ]; then
	pass "after SIGTERM: $n_int interrupted (checkpointed), $n_done done"
else fail "after SIGTERM: $(cat "$tmp/status1")"; fi
grep -q "passing SIGTERM to granflowd" "$tmp"/sweep/slurm/*.out && pass "run-point passed SIGTERM on to granflowd" \
	|| fail "no 'passing SIGTERM' in the task logs"

# the same command again: only the unfinished points are resubmitted, and resume
submit
[ $rc -eq 0 ] && [ -n "$job" ] && pass "resubmitted job $job: $(tail -n 1 "$tmp/submit.out")" \
	|| die "resubmit: exit $rc: $(cat "$tmp/submit.out")"
grep -q "$n_int of 4 points" "$tmp/submit.out" && pass "resubmitted only the $n_int unfinished points" \
	|| fail "resubmission: $(cat "$tmp/submit.out")"
wait_job "$job" 600 || die "job $job still queued after 600 s"
"$SW" collect "$tmp/sweep" > "$tmp/collect.out" 2>&1 || fail "collect: $(cat "$tmp/collect.out")"
"$py" - "$tmp/sweep" > "$tmp/chk" 2>&1 <<'EOP'
import csv, glob, json, math, os, sys
d = sys.argv[1]
rows = list(csv.DictReader(open(os.path.join(d, "table.csv"))))
assert len(rows) == 4, "%d rows" % len(rows)
for r in rows:
    assert r["phase"] == "done", (r["name"], r["phase"])
    for k in ("N1", "N1_stderr", "N1_c", "N1_c_stderr", "p", "mu"):
        v = float(r[k])
        assert math.isfinite(v), (r["name"], k, r[k])
    assert float(r["N1_stderr"]) > 0
resumed = 0
for s in glob.glob(os.path.join(d, "points", "*", "status.json")):
    st = json.load(open(s))
    if st.get("resumed"):
        resumed += 1
        assert st["attempts"] == 2, st
        err = open(os.path.join(os.path.dirname(s), "granflowd.err")).read()
        assert "resuming from" in err, err[-300:]
assert resumed >= 1, "no point resumed"
print("slurm table ok: 4 rows, %d resumed" % resumed)
EOP
grep -q "slurm table ok" "$tmp/chk" && pass "$(cat "$tmp/chk")" || fail "table: $(cat "$tmp/chk")"
ls "$tmp"/sweep/slurm/*.out >/dev/null 2>&1 && pass "task logs in DIR/slurm/" || fail "no task logs"
submit
grep -q "nothing to submit" "$tmp/submit.out" && pass "third run: nothing to submit" \
	|| fail "third run: $(cat "$tmp/submit.out")"

echo "$passes passed, $fails failed"
[ $fails -eq 0 ]
