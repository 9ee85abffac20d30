#!/bin/bash
# test-longrun.sh GRANFLOWD - snapshot size independent of run length (issue 10,
# compressed): N = 256, a dense T(t) series (a point every 10 collisions, 10^6
# points), 10^7 collisions, a snapshot every 10^6 kept; the last snapshot is at
# most 1.1 x the first.  Then the series store: (a) resumed from a middle
# snapshot while the store already holds the whole run (it is cut back,
# ftruncate of series.d/), (b) kill -9 at three moments, each followed by --resume
# latest; in both the digest, results.h5 and the store (series.h5) are
# bitwise the uninterrupted run's.  Needs h5dump.
set -u
G=$(realpath "${1:?usage: test-longrun.sh GRANFLOWD}")
command -v h5dump >/dev/null || { echo "FAIL: h5dump is needed"; exit 1; }
# shellcheck source=tests/testlib.sh
. "$(dirname "${BASH_SOURCE[0]}")/../testlib.sh"
make_tmp long

N=256
scene=(--set particles.count=$N --set observables=[temperature] --set sampling.series_every=10
       --set run.equilibrate=100 --set run.measure=$(( 10000000 / N - 100 + 1 ))
       --set snapshots.every_collisions=1000000 --set snapshots.keep=1000 --set run.seed=7)

SECONDS=0
"$G" "${scene[@]}" --state-dir "$tmp/ref" >"$tmp/ref.out" 2>"$tmp/ref.err" ||
	{ echo "FAIL: uninterrupted run: $(tail -n 3 "$tmp/ref.err")"; exit 1; }
ref=$(digest_of "$tmp/ref.out")
dump_h5 "$tmp/ref/results.h5" >"$tmp/ref.results"
dump_h5 "$tmp/ref/series.h5" >"$tmp/ref.store"
echo "uninterrupted: digest $ref, ${SECONDS}s"

# sizes of the snapshots, oldest first
snaps=("$tmp"/ref/snapshots/snap-*.h5)
first=$(stat -c %s "${snaps[0]}")
last=$(stat -c %s "${snaps[${#snaps[@]}-1]}")
printf '%-28s %12s\n' snapshot bytes
for f in "${snaps[@]}"; do printf '%-28s %12s\n' "$(basename "$f")" "$(stat -c %s "$f")"; done
printf 'series store %s: %s bytes\n' series.h5 "$(stat -c %s "$tmp/ref/series.h5")"
points=$(h5dump -H -d /observables/T/value "$tmp/ref/series.h5" | sed -n 's/.*DATASPACE  SIMPLE { ( \([0-9]*\) ).*/\1/p')
if [ "${#snaps[@]}" -ge 10 ] && [ "$points" -ge 1000000 ] && [ $((last * 10)) -le $((first * 11)) ]; then
	pass "${#snaps[@]} snapshots, $points T points: last $last bytes <= 1.1 x first $first"
else
	fail "${#snaps[@]} snapshots, $points T points: last $last bytes, first $first"
fi


# (a) the finished run's directory, resumed from its middle snapshot
cp -a "$tmp/ref" "$tmp/a"
mid=$(ls "$tmp"/a/snapshots/snap-*.h5 | sed -n 5p)
"$G" --resume "$mid" --state-dir "$tmp/a" >"$tmp/a.out" 2>"$tmp/a.err"
same_as_ref "(a) resume from $(basename "$mid") with the whole run in the store" "$tmp/a" "$tmp/a.out"

# (b) kill -9 at three moments, then --resume latest
"$G" "${scene[@]}" --state-dir "$tmp/b" >"$tmp/b.out" 2>"$tmp/b.err" &
pid=$!
pids+=("$pid")
for wait in 9.3 7.1 11.7; do
	sleep "$wait"
	kill -9 "$pid" 2>/dev/null
	wait "$pid" 2>/dev/null
	"$G" "${scene[@]}" --resume latest --state-dir "$tmp/b" >"$tmp/b.out" 2>>"$tmp/b.err" &
	pid=$!
	pids+=("$pid")
done
wait "$pid"
grep -c '^granflowd: resuming from' "$tmp/b.err" | grep -q '^3$' ||
	fail "(b): not every restart resumed from a snapshot: $(grep -i 'resum\|fresh' "$tmp/b.err" | head -n 4)"
same_as_ref "(b) 3 x kill -9 + resume latest" "$tmp/b" "$tmp/b.out"
echo "${SECONDS}s"
[ "$fails" = 0 ] || { echo "test-longrun: $fails failed"; exit 1; }
echo "test-longrun: all passed"
