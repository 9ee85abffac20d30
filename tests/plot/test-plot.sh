#!/bin/bash
# test-plot.sh GRANFLOWD GRANFLOW_PLOT - scripts/granflow-plot on a real run:
# a short run (N = 256, nu = 0.8, e = 0.9) with every observable and a
# snapshot; every subcommand writes a non-empty PNG of the size asked for
# (width and height read from the IHDR chunk), at the default 1200x900 and at
# an odd size; disks in both colourings; a results file without the
# observables behind a picture exits 1 naming what is missing; bad --size
# exits 2; --help works.  Skipped (77) without numpy, h5py and matplotlib.
set -u
G=${1:?usage: test-plot.sh GRANFLOWD GRANFLOW_PLOT}
P=${2:?usage: test-plot.sh GRANFLOWD GRANFLOW_PLOT}
G=$(realpath "$G"); P=$(realpath "$P")
py=/usr/bin/python3
if ! "$py" -c 'import numpy, h5py, matplotlib' 2>/dev/null; then
	echo "SKIP: /usr/bin/python3 lacks numpy, h5py or matplotlib (python3-numpy python3-h5py python3-matplotlib)"
	exit 77
fi
# shellcheck source=tests/testlib.sh
. "$(dirname "${BASH_SOURCE[0]}")/../testlib.sh"
make_tmp plot

# width x height of a PNG from its IHDR chunk, or "bad"
png_size() {
	"$py" - "$1" <<'EOS'
import struct, sys
try:
    b = open(sys.argv[1], "rb").read(24)
    assert b[:8] == b"\x89PNG\r\n\x1a\n" and b[12:16] == b"IHDR"
    print("%dx%d" % struct.unpack(">II", b[16:24]))
except Exception:
    print("bad")
EOS
}

# check_png FILE WxH WHAT
check_png() {
	if [ ! -s "$1" ]; then
		fail "$3: $1 missing or empty"
		return
	fi
	local s
	s=$(png_size "$1")
	[ "$s" = "$2" ] && pass "$3: $(basename "$1") is $s, $(stat -c %s "$1") bytes" ||
		fail "$3: $(basename "$1") is $s, wanted $2"
}

"$P" --help >"$tmp/help" 2>&1 && grep -q "ctheta" "$tmp/help" && pass "--help lists the subcommands" ||
	fail "--help: $(head -3 "$tmp/help")"

"$G" --no-progress --state-dir "$tmp" --set particles.count=256 --set particles.area_fraction=0.8 \
	--set collisions.restitution=0.9 --set run.equilibrate=20 --set run.measure=200 \
	--set 'observables=[temperature,shear_rate,stress,pair_distribution,collision_angles,crystal]' \
	--set sampling.series_every=128 --set snapshots.every_collisions=25600 \
	>"$tmp/run.out" 2>"$tmp/run.err"
rc=$?
snap=$(ls "$tmp"/snapshots/snap-*.h5 2>/dev/null | tail -1)
if [ "$rc" != 0 ] || [ ! -s "$tmp/results.h5" ] || [ -z "$snap" ]; then
	echo "FAIL: the run (exit $rc): $(tail -3 "$tmp/run.err")"
	exit 1
fi
pass "run: results.h5 and $(basename "$snap")"

for size in 1200x900 1001x643; do
	opt=(); [ "$size" = 1200x900 ] || opt=(--size "$size")
	for c in series gr ctheta profiles crystal; do
		out="$tmp/$c-$size.png"
		if "$P" "$c" "$tmp/results.h5" -o "$out" "${opt[@]}" >"$tmp/p.out" 2>"$tmp/p.err"; then
			check_png "$out" "$size" "$c"
		else
			fail "$c $size: exit $?: $(cat "$tmp/p.err")"
		fi
	done
	for col in psi6 energy; do
		out="$tmp/disks-$col-$size.png"
		if "$P" disks "$snap" --color "$col" -o "$out" "${opt[@]}" >"$tmp/p.out" 2>"$tmp/p.err"; then
			check_png "$out" "$size" "disks --color $col"
		else
			fail "disks $col $size: exit $?: $(cat "$tmp/p.err")"
		fi
	done
done

# default output name beside the input
cp "$tmp/results.h5" "$tmp/r2.h5"
"$P" gr "$tmp/r2.h5" >/dev/null 2>&1 && check_png "$tmp/r2-gr.png" 1200x900 "default name r2-gr.png"

# a run without pair_distribution / crystal: exit 1 naming the missing element
mkdir "$tmp/plain"
"$G" --no-progress --state-dir "$tmp/plain" --set particles.count=64 --set run.equilibrate=5 \
	--set run.measure=20 --set 'observables=[temperature,shear_rate]' \
	--set snapshots.every_collisions=0 >/dev/null 2>&1
for c in gr ctheta profiles crystal; do
	"$P" "$c" "$tmp/plain/results.h5" -o "$tmp/plain/$c.png" >/dev/null 2>"$tmp/p.err"
	rc=$?
	[ "$rc" = 1 ] && grep -q "observables/" "$tmp/p.err" && [ ! -e "$tmp/plain/$c.png" ] &&
		pass "$c without its observable: exit 1 ($(cat "$tmp/p.err"))" ||
		fail "$c without its observable: exit $rc, $(cat "$tmp/p.err")"
done
"$P" series "$tmp/plain/results.h5" -o "$tmp/plain/s.png" >/dev/null 2>&1 &&
	check_png "$tmp/plain/s.png" 1200x900 "series of a plain run"

"$P" gr "$tmp/results.h5" --size 12x9000000 >/dev/null 2>"$tmp/p.err"
[ $? = 2 ] && pass "bad --size: exit 2" || fail "bad --size accepted"
"$P" gr "$tmp/no-such.h5" >/dev/null 2>"$tmp/p.err"
[ $? = 2 ] && pass "missing file: exit 2 ($(cat "$tmp/p.err"))" || fail "missing file: $(cat "$tmp/p.err")"

finish
