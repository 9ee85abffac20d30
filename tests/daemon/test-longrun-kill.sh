#!/bin/bash
# test-longrun-kill.sh GRANFLOWD KILLSHIM.so - kill -9 inside series store
# writes is harmless (issue 10 item 1, docs/reliability.md "Series store").
#
# (a) A run (N = 256, a dense T series: a point every 10 collisions, a
#     snapshot every 40000 collisions, 2*10^6 collisions) lives under
#     LD_PRELOAD=KILLSHIM, which SIGKILLs it at its K-th call that changes a
#     file of the store (a write/pwrite to series.d/ or series.h5's
#     temporary file, an fdatasync, ftruncate, or the rename of series.h5;
#     inside libhdf5 as well as in granflowd), K random in 1..KMAX, the call
#     skipped, torn in half or completed (random).  Then --resume latest, with
#     a new K, until the run ends.  Kills also land inside the resume's own
#     repair (cut-back, index rewrite).  Every life must end by the kill or
#     with exit 0, no life may lose the store ("series continue in memory"),
#     and the final digest, results.h5 and series.h5 must be bitwise the
#     uninterrupted run's.
# (b) Damage from outside, each resumed from an older snapshot of (a)'s
#     directory: series.h5 deleted, series.h5 overwritten with garbage (both:
#     rebuilt with a log line, results bitwise equal), series.d/T.value cut
#     below what the snapshot covers (a clear log line naming the file, exit 0,
#     no crash).
# KILL_SEED (environment) picks the kills; printed, so a failure can be rerun.
# CI uses a fixed seed (the kills land at the same calls every time, since
# the run and its store writes are deterministic): a random seed sometimes
# ends the run before 20 kills. KILL_SEED=random explores new kill points.
set -u
G=$(realpath "${1:?usage: test-longrun-kill.sh GRANFLOWD KILLSHIM.so}")
SHIM=$(realpath "${2:?usage: test-longrun-kill.sh GRANFLOWD KILLSHIM.so}")
command -v h5dump >/dev/null || { echo "FAIL: h5dump is needed"; exit 1; }
# shellcheck source=tests/testlib.sh
. "$(dirname "${BASH_SOURCE[0]}")/../testlib.sh"
make_tmp kill
seed=${KILL_SEED:-66609}
[ "$seed" = random ] && seed=$(( $(date +%s) % 100000 ))
RANDOM=$seed
echo "KILL_SEED=$seed"

N=256
scene=(--no-progress --set particles.count=$N --set observables=[temperature] --set sampling.series_every=10
       --set run.equilibrate=100 --set run.measure=$(( 2000000 / N - 100 ))
       --set snapshots.every_collisions=40000 --set snapshots.every_seconds=0 --set snapshots.keep=4
       --set run.seed=11)

"$G" "${scene[@]}" --state-dir "$tmp/ref" >"$tmp/ref.out" 2>"$tmp/ref.err" ||
	{ echo "FAIL: uninterrupted run: $(tail -n 3 "$tmp/ref.err")"; exit 1; }
ref=$(digest_of "$tmp/ref.out")
dump_h5 "$tmp/ref/results.h5" >"$tmp/ref.results"
dump_h5 "$tmp/ref/series.h5" >"$tmp/ref.store"
grep -q 'DATASPACE  SIMPLE { ( 19[0-9]\{4\} )' "$tmp/ref.store" ||
	fail "the uninterrupted run's store does not hold ~2*10^5 T points"
echo "uninterrupted: digest $ref"


# (a) lives killed inside store writes
KMAX=${KMAX:-90}
modes=(before torn after)
st="$tmp/a"
lives=0 kills=0
: >"$tmp/a.err"
while [ "$lives" -lt 400 ]; do
	lives=$((lives + 1))
	resume=()
	[ "$lives" -gt 1 ] && resume=(--resume latest)
	# one life in four is killed within its first 8 events: in the resume's
	# own repair (cut-back, index rewrite)
	if [ $(( RANDOM % 4 )) = 0 ]; then k=$(( RANDOM % 8 + 1 )); else k=$(( RANDOM % KMAX + 1 )); fi
	m=${modes[$(( RANDOM % 3 ))]}
	# (ASAN_OPTIONS: a sanitizer build would refuse a preload ahead of its
	# runtime; the outer 2>/dev/null keeps bash's "Killed" notice quiet)
	rc=$( { ASAN_OPTIONS=${ASAN_OPTIONS:+$ASAN_OPTIONS:}verify_asan_link_order=0 \
		GF_KILLSHIM_AT=$k GF_KILLSHIM_MODE=$m LD_PRELOAD="$SHIM" \
		"$G" "${scene[@]}" --state-dir "$st" "${resume[@]}" >"$tmp/a.out" 2>"$tmp/life.err"
		echo $?; } 2>/dev/null )
	cat "$tmp/life.err" >>"$tmp/a.err"
	[ "$rc" = 0 ] && break
	if [ "$rc" != 137 ] || ! grep -q '^killshim: SIGKILL' "$tmp/life.err"; then
		fail "(a) life $lives (K = $k, $m) exited $rc: $(tail -n 3 "$tmp/life.err")"
		break
	fi
	kills=$((kills + 1))
done
echo "(a) $lives lives, $kills killed inside store writes:"
sed -n 's/^killshim: SIGKILL at event [0-9]* (\([a-z]*\)): \([a-z0-9]*\) \(.*\) [0-9]*$/\1 \2 \3/p' "$tmp/a.err" |
	sed 's|'"$st"'/||; s|\.tmp-[0-9]*|.tmp|' | sort | uniq -c | sort -rn | sed 's/^/    /'
grep '^granflowd: series store:' "$tmp/a.err" | sed 's/[0-9][0-9]* points/N points/g; s/([0-9]* after/(M after/' |
	sort | uniq -c | sed 's/^/    log: /' | head -n 8
[ "$kills" -ge 20 ] || fail "(a) only $kills kills inside store writes (want >= 20)"
inside=$(grep -c '^killshim: SIGKILL .*series\.d/' "$tmp/a.err")
index=$(grep -c '^killshim: SIGKILL .*series\.h5' "$tmp/a.err")
[ "$inside" -ge 5 ] && [ "$index" -ge 5 ] ||
	fail "(a) kills in raw writes $inside, in the index $index: want >= 5 of each"
! grep -q 'series continue in memory' "$tmp/a.err" ||
	fail "(a) a life lost the store: $(grep -m1 'series continue in memory' "$tmp/a.err")"
! grep -qi 'damaged\|lost' "$tmp/a.err" ||
	fail "(a) damage reported: $(grep -m1 -i 'damaged\|lost' "$tmp/a.err")"
same_as_ref "(a) $kills x SIGKILL inside store writes + resume latest" "$st" "$tmp/a.out"

# (b) damage from outside, resumed from the oldest kept snapshot
old=$(ls "$st"/snapshots/snap-*.h5 | head -n 1)
damage() {   # NAME COMMAND...: copy (a), damage it, resume from its oldest snapshot
	local name=$1
	shift
	rm -rf "$tmp/b"
	cp -a "$st" "$tmp/b"
	(cd "$tmp/b" && "$@")
	"$G" --no-progress --resume "$tmp/b/snapshots/$(basename "$old")" --state-dir "$tmp/b" \
		>"$tmp/b.out" 2>"$tmp/b.err"
}
damage "deleted" rm series.h5
grep -q 'series store: .*index .*series.h5 was damaged (missing.*rebuilt it' "$tmp/b.err" ||
	fail "(b) series.h5 deleted: no rebuild line: $(grep -i series "$tmp/b.err" | head -n 3)"
same_as_ref "(b) series.h5 deleted, rebuilt" "$tmp/b" "$tmp/b.out"
damage "garbage" sh -c 'head -c 5000 /dev/urandom >series.h5'
grep -q 'series store: .*series.h5 was damaged.*rebuilt it' "$tmp/b.err" ||
	fail "(b) series.h5 garbage: no rebuild line: $(grep -i series "$tmp/b.err" | head -n 3)"
same_as_ref "(b) series.h5 overwritten with garbage, rebuilt" "$tmp/b" "$tmp/b.out"
damage "cut" truncate -s 800 series.d/T.value
rc=$?
if [ "$rc" = 0 ] && grep -q 'series.d/T.value holds 100 points, fewer than the .* snapshot covers.*lost' "$tmp/b.err" &&
	[ -n "$(digest_of "$tmp/b.out")" ] && [ -s "$tmp/b/results.h5" ]; then
	pass "(b) series.d/T.value cut below the snapshot: said so, run finished (exit 0)"
else
	fail "(b) series.d/T.value cut: exit $rc, log: $(grep -i series "$tmp/b.err" | head -n 3)"
fi
[ "$fails" = 0 ] || { echo "test-longrun-kill: $fails failed (KILL_SEED=$seed)"; exit 1; }
echo "test-longrun-kill: all passed"
