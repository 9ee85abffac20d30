# slurm-cluster.sh - sourced by test-slurm.sh and measure-sweep.sh: starts, as root, a
# private munged and a single-node slurmctld + slurmd on this host (configuration,
# state, spool, logs and ports of its own in $tmp; no cgroups) and stops them on
# exit.  Set before sourcing: py (python3), MAX_ARRAY_SIZE (optional), KEEP=1 to
# keep $tmp.  Sources tests/testlib.sh; defines tmp, SLURM_CONF, die and
# slurm_stop (the at_exit it sets; a script that needs more at exit calls it
# from its own at_exit).  Exits 77 (skipped) if not root or Slurm/munge is
# not installed.
if [ "$(id -u)" -ne 0 ]; then echo "skip: needs root to start slurmctld/slurmd"; exit 77; fi
for p in munged mungekey slurmctld slurmd sbatch squeue scancel sinfo; do
	PATH=$PATH:/usr/sbin:/sbin command -v $p >/dev/null || { echo "skip: $p not installed"; exit 77; }
done
export PATH=$PATH:/usr/sbin:/sbin
# shellcheck source=tests/testlib.sh
. "$(dirname "${BASH_SOURCE[0]}")/../testlib.sh"
make_tmp slurm
chmod 755 "$tmp"
ctld= slurmd_pid= munge_pid=
slurm_stop() {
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
}
at_exit() { slurm_stop; }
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
MaxArraySize=${MAX_ARRAY_SIZE:-1001}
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

