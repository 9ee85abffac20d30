#!/bin/bash
# measure-sweep.sh GRANFLOWD GRANFLOW_SWEEP SWEEP.yaml OUT [CANCELS] [-- RUN-OPTIONS...]
# The wall time of one `granflow-sweep run SWEEP --slurm --wait` on a private
# single-node Slurm (slurm-cluster.sh; MaxArraySize $MAX_ARRAY_SIZE, default 100),
# with interruptions: every 15 s one running array task is cancelled (scancel) until
# CANCELS (default 6) were, and one more is requeued (scontrol requeue).  The sweep
# directory OUT is kept (table, replicas.csv, figures).  Not part of the test suite;
# run it with nice (docs/sweeps.md, "Measured").
set -u
G=$(realpath "${1:?usage: measure-sweep.sh GRANFLOWD GRANFLOW_SWEEP SWEEP.yaml OUT [CANCELS] [-- OPTIONS]}")
SW=$(realpath "${2:?usage}"); SWEEP=$(realpath "${3:?usage}"); OUT=${4:?usage}
CANCELS=${5:-6}
shift 4; [ $# -gt 0 ] && [ "$1" != -- ] && shift
[ "${1:-}" = -- ] && shift
py=$(PATH=/usr/bin:/bin command -v python3)
MAX_ARRAY_SIZE=${MAX_ARRAY_SIZE:-100}
# shellcheck source=slurm-cluster.sh
. "$(dirname "$(realpath "$0")")/slurm-cluster.sh"
mkdir -p "$OUT" && OUT=$(realpath "$OUT")
t0=$(date +%s.%N)
"$SW" run "$SWEEP" --out "$OUT" --slurm --wait --granflowd "$G" --partition debug \
	--time 00:10:00 --poll 2 --progress-every 20 "$@" > "$OUT.log" 2>&1 &
waiter=$!
at_exit() { kill "$waiter" 2>/dev/null; slurm_stop; }
cancelled=0 requeued=0
while kill -0 "$waiter" 2>/dev/null; do
	sleep 15
	t=$(squeue -h -r -t RUNNING -o %i 2>/dev/null | grep _ | shuf -n 1)
	[ -z "$t" ] && continue
	if [ $cancelled -lt "$CANCELS" ]; then
		scancel "$t" && cancelled=$((cancelled + 1)) && echo "$(date +%T) scancel $t" >> "$OUT.interrupts"
	elif [ $requeued -lt 1 ]; then
		scontrol requeue "$t" && requeued=1 && echo "$(date +%T) scontrol requeue $t" >> "$OUT.interrupts"
	fi
done
wait "$waiter"; rc=$?
t1=$(date +%s.%N)
echo "exit $rc; wall $("$py" -c "print('%.1f' % ($t1 - $t0))") s; $cancelled task(s) cancelled, $requeued requeued"
tail -n 12 "$OUT.log"
