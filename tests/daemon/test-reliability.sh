#!/bin/bash
# test-reliability.sh GRANFLOWD GRANFLOWCTL - the breaks of issue 10, one
# check each: a second daemon on the state directory is refused (exit 2,
# naming the holder's pid); files 0600 and directories 0700; stale
# temporary files of dead writers removed at start; SIGHUP, SIGQUIT and
# SIGALRM end the run with a final snapshot and results (exit 0), SIGUSR2
# logs a status line and the run goes on; a FIFO and a directory named like
# the newest snapshot are skipped by --resume latest without blocking; a
# directory where the final snapshot goes is moved aside; a snapshot of
# another run renamed to a newer name, and one of another run under its own
# name, are skipped; replies keep coming and the run keeps going while a
# client loops on the largest legal `series`.  No timing is asserted
# beyond generous timeouts that only catch a hang.
set -u
G=${1:?usage: test-reliability.sh GRANFLOWD GRANFLOWCTL}
C=${2:?usage: test-reliability.sh GRANFLOWD GRANFLOWCTL}
# shellcheck source=tests/testlib.sh
. "$(dirname "${BASH_SOURCE[0]}")/../testlib.sh"
make_tmp reliability

# wait_for FILE PATTERN: until the daemon's log has the line (20 s at most)
wait_for() {
	for _ in $(seq 400); do
		grep -q "$2" "$1" 2>/dev/null && return 0
		sleep 0.05
	done
	return 1
}
mode_of() { stat -c %a "$1"; }

open_run=(--no-progress --set particles.count=256 --set run.measure=0
	--set snapshots.every_collisions=0 --set snapshots.every_seconds=0)

# ------------------------------------------------------------ lock, modes, tmp
mkdir -p "$tmp/a/snapshots"
: >"$tmp/a/results.h5.tmp-999999"
: >"$tmp/a/snapshots/snap-000000000001000.h5.tmp-999999"
"$G" "${open_run[@]}" --state-dir "$tmp/a" >"$tmp/a.out" 2>"$tmp/a.err" &
apid=$!
pids+=("$apid")
wait_for "$tmp/a.err" "run id" || fail "the daemon did not start: $(cat "$tmp/a.err")"
[ ! -e "$tmp/a/results.h5.tmp-999999" ] && [ ! -e "$tmp/a/snapshots/snap-000000000001000.h5.tmp-999999" ] &&
	grep -q "removed $tmp/a/results.h5.tmp-999999" "$tmp/a.err" &&
	pass "stale results.h5.tmp-* and snapshot temporaries removed at start and logged" ||
	fail "stale temporaries: $(ls "$tmp/a" "$tmp/a/snapshots"), log: $(cat "$tmp/a.err")"
[ "$(cat "$tmp/a/lock")" = "$apid" ] && pass "STATE_DIR/lock holds the pid" || fail "lock holds '$(cat "$tmp/a/lock")', not $apid"

"$G" "${open_run[@]}" --state-dir "$tmp/a" --socket "$tmp/other.sock" >/dev/null 2>"$tmp/a2.err"
rc=$?
[ "$rc" = 2 ] && grep -q "in use by granflowd pid $apid" "$tmp/a2.err" &&
	pass "a second granflowd on the state directory (other socket): exit 2 naming pid $apid" ||
	fail "second daemon: exit $rc, $(cat "$tmp/a2.err")"
[ ! -e "$tmp/other.sock" ] || fail "the refused daemon left its socket"

r=$("$C" --state-dir "$tmp/a" checkpoint) || fail "checkpoint: $r"
kill -USR2 "$apid"
wait_for "$tmp/a.err" "SIGUSR2: " && kill -0 "$apid" && pass "SIGUSR2 logs a status line, the run goes on" ||
	fail "SIGUSR2: $(tail -n 2 "$tmp/a.err")"
grep -q "checkpoint: snapshot .*: [0-9]* collisions, [0-9]* bytes, written in [0-9.]* s, RSS [0-9]* kB" "$tmp/a.err" &&
	pass "snapshots are logged with collisions, size, write time and RSS" ||
	fail "snapshot log line: $(grep snapshot "$tmp/a.err")"

# ------------------------------------------------------------ series loop
# one client asks for the largest legal series as fast as it can; status
# must still be answered and the run must go on
( for _ in $(seq 2000); do "$C" --state-dir "$tmp/a" series T limit=100000 >/dev/null || break; done ) &
lpid=$!
pids+=("$lpid")
sleep 1
c0=$(field "$("$C" --timeout 5 --state-dir "$tmp/a" status)" collisions)
ok=1
for _ in $(seq 10); do
	r=$("$C" --timeout 5 --state-dir "$tmp/a" status) || { ok=0; break; }
	sleep 0.1
done
c1=$(field "$r" collisions)
kill "$lpid" 2>/dev/null
wait "$lpid" 2>/dev/null
[ "$ok" = 1 ] && [ "$c1" -gt "$c0" ] && pass "under a series limit=100000 loop: status answered, run going on ($c0 -> $c1 collisions)" ||
	fail "series loop: status ok=$ok, collisions $c0 -> $c1"
n=$("$C" --state-dir "$tmp/a" series T limit=100000 | python3 -c 'import json,sys; r=json.load(sys.stdin); assert len(r["t"]) == len(r["value"]); print(len(r["t"]))') &&
	pass "a series reply parses ($n points)" || fail "series reply does not parse"

kill -HUP "$apid"
wait "$apid"
rc=$?
[ "$rc" = 0 ] && grep -q "stopped by SIGHUP" "$tmp/a.err" && grep -q "final (signal) snapshot" "$tmp/a.err" &&
	grep -q "results $tmp/a/results.h5: [0-9]* bytes" "$tmp/a.err" && [ ! -e "$tmp/a/control.sock" ] &&
	pass "SIGHUP: final snapshot, results, socket removed, exit 0" || fail "SIGHUP: exit $rc, $(tail -n 3 "$tmp/a.err")"
h5dump -a /parameters/run_id "$tmp/a/results.h5" | grep -q "\"$(cat "$tmp/a/run-id")\"" &&
	h5dump -a /granflow/run_id "$(ls "$tmp/a/snapshots"/snap-*.h5 | tail -n 1)" | grep -q "\"$(cat "$tmp/a/run-id")\"" &&
	pass "the run id is in results.h5 (/parameters@run_id) and snapshots (/granflow@run_id)" ||
	fail "run id $(cat "$tmp/a/run-id") not in results/snapshot"

# ------------------------------------------------------------ SIGQUIT, SIGALRM
# and the same stop request twice (TERM2: scancel signals every process of a
# job): each one final snapshot and results, exit 0
for sig in QUIT ALRM TERM2; do
	d="$tmp/s$sig"
	"$G" "${open_run[@]}" --state-dir "$d" >/dev/null 2>"$d.err" &
	p=$!
	pids+=("$p")
	wait_for "$d.err" "run id"
	sleep 0.3
	if [ "$sig" = TERM2 ]; then kill -TERM "$p"; kill -TERM "$p"; else kill -"$sig" "$p"; fi
	wait "$p"
	rc=$?
	# (the final results.h5: its log line; a live one is there from the start)
	[ "$rc" = 0 ] && grep -q "stopped by SIG${sig%2}" "$d.err" && grep -q "results $d/results.h5: [0-9]* bytes" "$d.err" &&
		ls "$d/snapshots"/snap-*.h5 >/dev/null 2>&1 &&
		pass "SIG$sig: final snapshot and results, exit 0" || fail "SIG$sig: exit $rc, $(tail -n 3 "$d.err")"
done
# modes of what the daemon created (STATE_DIR made by it)
d="$tmp/sQUIT"
m=$(mode_of "$d")/$(mode_of "$d/snapshots")/$(mode_of "$d/results.h5")/$(mode_of "$(ls "$d/snapshots"/snap-*.h5 | tail -n 1)")/$(mode_of "$d/lock")/$(mode_of "$d/run-id")
[ "$m" = 700/700/600/600/600/600 ] && pass "modes: state dir, snapshots/ 0700; results, snapshot, lock, run-id 0600" ||
	fail "modes (dir/snapshots/results/snapshot/lock/run-id): $m"

# ------------------------------------------------------------ FIFO, directory, foreign snapshots
snap_a=$(ls "$tmp/a/snapshots"/snap-*.h5 | tail -n 1)
mkfifo "$tmp/a/snapshots/snap-900000000000000.h5"
mkdir "$tmp/a/snapshots/snap-800000000000000.h5"
# a snapshot of another run under a newer name, and another run's under its own name
"$G" "${open_run[@]}" --set run.seed=77 --state-dir "$tmp/b" >/dev/null 2>"$tmp/b.err" &
bpid=$!
pids+=("$bpid")
wait_for "$tmp/b.err" "run id"
sleep 0.5
r=$("$C" --state-dir "$tmp/b" checkpoint)
snap_b=$(field "$r" snapshot)
"$C" --state-dir "$tmp/b" stop >/dev/null
wait "$bpid"
cp "$snap_b" "$tmp/a/snapshots/snap-700000000000000.h5"
cb=$(basename "$snap_b")
if [ "$cb" \> "$(basename "$snap_a")" ]; then
	cp "$snap_b" "$tmp/a/snapshots/$cb"
	own_name=1
else
	own_name=0
fi
timeout -k 5 60 "$G" --no-progress --state-dir "$tmp/a" --resume latest >/dev/null 2>"$tmp/a3.err" &
p=$!
pids+=("$p")
wait_for "$tmp/a3.err" "run id"
"$C" --state-dir "$tmp/a" stop >/dev/null
wait "$p"
rc=$?
grep -q "skipping $tmp/a/snapshots/snap-900000000000000.h5: not a regular file" "$tmp/a3.err" &&
	grep -q "skipping $tmp/a/snapshots/snap-800000000000000.h5: not a regular file" "$tmp/a3.err" &&
	pass "--resume latest skips a FIFO and a directory named like snapshots, without blocking" ||
	fail "FIFO/directory: exit $rc, $(cat "$tmp/a3.err")"
grep -q "skipping $tmp/a/snapshots/snap-700000000000000.h5: \(it holds the state at\|it belongs to run\)" "$tmp/a3.err" &&
	pass "a snapshot of another run renamed to a newer name is skipped and logged" ||
	fail "renamed foreign snapshot: $(cat "$tmp/a3.err")"
if [ "$own_name" = 1 ]; then
	grep -q "skipping $tmp/a/snapshots/$cb: it belongs to run $(cat "$tmp/b/run-id")" "$tmp/a3.err" &&
		pass "another run's snapshot under its own (newer) name is skipped by run id" ||
		fail "foreign snapshot by run id: $(cat "$tmp/a3.err")"
fi
[ "$rc" = 0 ] && grep -q "resuming from $snap_a " "$tmp/a3.err" &&
	pass "and the run resumes from its own newest snapshot" || fail "resume: exit $rc, $(cat "$tmp/a3.err")"

# a directory where the final snapshot of a finishing run goes
fin=(--no-progress --set particles.count=64 --set run.equilibrate=10 --set run.measure=40
	--set snapshots.every_collisions=0 --set snapshots.every_seconds=0)
"$G" "${fin[@]}" --state-dir "$tmp/f1" >"$tmp/f1.out" 2>"$tmp/f1.err"
last=$(basename "$(ls "$tmp/f1/snapshots"/snap-*.h5 | tail -n 1)")
mkdir -p "$tmp/f2/snapshots/$last"
"$G" "${fin[@]}" --state-dir "$tmp/f2" >/dev/null 2>"$tmp/f2.err"
rc=$?
[ "$rc" = 0 ] && [ -f "$tmp/f2/snapshots/$last" ] && grep -q "not a regular file; moved it aside" "$tmp/f2.err" &&
	pass "a directory at the final snapshot's name is moved aside; the snapshot is written, exit 0" ||
	fail "directory at the final name: exit $rc, $(cat "$tmp/f2.err")"

finish
