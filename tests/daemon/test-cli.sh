#!/bin/bash
# test-cli.sh GRANFLOWD - the granflowd command line against DESIGN.md:
# --help, --check (and its warning when series points would outweigh the
# collisions), bad input (exit 2, one line on stderr naming key and file),
# --resume before snapshots, impossible packing, a short real run and its
# results.h5, reproducibility of two identical runs, unwritable state dir
# (exit 3).  Needs h5dump and h5ls (hdf5-tools).
set -u

G=${1:?usage: test-cli.sh PATH/TO/granflowd}
[ -x "$G" ] || { echo "FAIL: $G is not an executable"; exit 1; }
G=$(realpath "$G")
if ! command -v h5dump >/dev/null || ! command -v h5ls >/dev/null; then
	echo "FAIL: h5dump and h5ls (hdf5-tools) are needed"
	exit 1
fi
# shellcheck source=tests/testlib.sh
. "$(dirname "${BASH_SOURCE[0]}")/../testlib.sh"
make_tmp cli
cd "$tmp" || exit 1


# expect_bad DESC PATTERN ARGS...: exit 2 with exactly one stderr line
# matching every |-separated fixed string in PATTERN.
expect_bad() {
	local desc=$1 pat=$2 ok=1 p
	shift 2
	run "$G" --check "$@"
	if [ "$rc" -ne 2 ]; then
		fail "$desc: expected exit 2, got $rc (stderr: $err)"
		return
	fi
	local nl
	nl=$(wc -l <"$tmp/err")
	if [ "$nl" -ne 1 ]; then
		fail "$desc: expected one line on stderr, got $nl: $err"
		return
	fi
	IFS='|' read -r -a pats <<<"$pat"
	for p in "${pats[@]}"; do
		if ! grep -qF -- "$p" "$tmp/err"; then
			fail "$desc: stderr does not mention '$p': $err"
			ok=0
		fi
	done
	[ "$ok" = 1 ] && pass "$desc (exit 2: $err)"
}

# --help
run "$G" --help
if [ "$rc" -ne 0 ]; then
	fail "--help exited $rc, expected 0"
else
	for w in --set --state-dir --check; do
		grep -qF -- "$w" "$tmp/out" || fail "--help does not mention $w"
	done
	pass "--help exits 0"
fi

# --check
run "$G" --check
if [ "$rc" -ne 0 ]; then
	fail "--check exited $rc, expected 0 (stderr: $err)"
elif ! grep -q 'area_fraction' "$tmp/out"; then
	fail "--check does not print the resolved scene (no area_fraction): $out"
else
	pass "--check prints the resolved scene"
fi

run "$G" --check --set particles.count=4096
if [ "$rc" -ne 0 ]; then
	fail "--check --set particles.count=4096 exited $rc (stderr: $err)"
elif ! grep -qE '^[[:space:]]*count:[[:space:]]*4096([[:space:]]|$)' "$tmp/out"; then
	fail "--check --set particles.count=4096 does not show count: 4096: $(grep count "$tmp/out")"
else
	pass "--set particles.count=4096 shows in --check"
fi

# series points that pass over every disk: a warning where they would outweigh the
# collisions (N = 10^6 at the default series_every), none at the default scene
run "$G" --check --set particles.count=1000000
if [ "$rc" -ne 0 ] || ! grep -q "warning: sampling.series_every = 400 at N = 1000000:.*>= 250000" "$tmp/err"; then
	fail "--check at N = 10^6: exit $rc, no sampling warning: $err"
elif run "$G" --check && [ -s "$tmp/err" ]; then
	fail "--check of the default scene writes to stderr: $err"
else
	pass "--check warns when series points would outweigh the collisions (N = 10^6), not by default"
fi

# bad input: exit 2, one line naming the key and the file
printf 'particles: {count: 1024, bogus: 3}\n' >unknown.yaml
printf 'particles: {area_fraction: 0.95}\n' >nu.yaml
printf 'collisions: {restitution: 1.5}\n' >e.yaml
printf 'particles: {count: 1}\n' >count.yaml
printf 'shear: {rate: -1}\n' >rate.yaml
printf 'particles: {count: [1, 2]}\n' >type.yaml
printf 'name: ok\n' >good.yaml
expect_bad "unknown key" "unknown.yaml|bogus" unknown.yaml
expect_bad "nu = 0.95" "nu.yaml|particles.area_fraction" nu.yaml
expect_bad "e = 1.5" "e.yaml|collisions.restitution" e.yaml
expect_bad "count 1" "count.yaml|particles.count" count.yaml
expect_bad "negative shear rate" "rate.yaml|shear.rate" rate.yaml
expect_bad "wrong type" "type.yaml|particles.count" type.yaml
expect_bad "nonexistent scene file" "no-such-scene.yaml" no-such-scene.yaml
expect_bad "--set bogus.key=1" "bogus.key" --set bogus.key=1
expect_bad "two scene files" "good.yaml|nu.yaml" good.yaml nu.yaml

# --resume before snapshots exist
run "$G" --resume x --state-dir "$tmp/resume"
if [ "$rc" -ne 2 ]; then   # changes with snapshots (issue 3)
	fail "--resume x: expected exit 2 (snapshots not implemented), got $rc (stderr: $err)"
else
	pass "--resume x exits 2 for now"
fi

# impossible packing: exit 2 with a sentence about the area fraction
run "$G" --set particles.count=2 --set particles.area_fraction=0.85 --no-progress --state-dir "$tmp/pack"
if [ "$rc" -ne 2 ]; then
	fail "impossible packing (N=2, nu=0.85): expected exit 2, got $rc (stderr: $err)"
elif ! grep -qi 'area.fraction' "$tmp/err"; then
	fail "impossible packing: stderr does not mention the area fraction: $err"
else
	pass "impossible packing exits 2: $err"
fi

# a short real run
short=(--set run.equilibrate=20 --set run.measure=100 --no-progress)
run "$G" "${short[@]}" --state-dir "$tmp/s1"
if [ "$rc" -ne 0 ]; then
	fail "short run exited $rc, expected 0 (stderr: $err)"
else
	pass "short run exits 0"
	for k in T N1 N1_k N1_c p mu gamma_cal; do
		grep -q "^  $k " "$tmp/out" || fail "short run: the table has no line starting with '  $k '"
	done
	if [ ! -f "$tmp/s1/results.h5" ]; then
		fail "short run did not write $tmp/s1/results.h5"
	else
		if h5dump -a /averages/T/mean "$tmp/s1/results.h5" >"$tmp/h5a" 2>&1; then
			pass "h5dump -a /averages/T/mean"
		else
			fail "h5dump -a /averages/T/mean results.h5 failed: $(head -n 5 "$tmp/h5a")"
		fi
		h5ls -r "$tmp/s1/results.h5" >"$tmp/h5ls" 2>&1 || fail "h5ls -r results.h5 failed: $(head -n 5 "$tmp/h5ls")"
		for obj in /observables/T/value /error_vs_runtime; do
			grep -q "^${obj}[[:space:]]" "$tmp/h5ls" || fail "h5ls -r results.h5 does not show $obj"
		done
	fi
fi

# the same scene twice: same averages and series
run "$G" "${short[@]}" --state-dir "$tmp/s2"
if [ "$rc" -ne 0 ]; then
	fail "second short run exited $rc (stderr: $err)"
elif [ -f "$tmp/s1/results.h5" ] && [ -f "$tmp/s2/results.h5" ]; then
	same=1
	for what in "-A -g /averages" "-d /observables/T/value"; do
		# shellcheck disable=SC2086 # the options are words on purpose
		h5dump $what "$tmp/s1/results.h5" | sed 1d >"$tmp/d1"
		# shellcheck disable=SC2086
		h5dump $what "$tmp/s2/results.h5" | sed 1d >"$tmp/d2"
		if [ ! -s "$tmp/d1" ]; then
			fail "h5dump $what gave nothing"
			same=0
		elif ! cmp -s "$tmp/d1" "$tmp/d2"; then
			fail "two identical runs differ in h5dump $what: $(diff "$tmp/d1" "$tmp/d2" | head -n 6)"
			same=0
		fi
	done
	[ "$same" = 1 ] && pass "two identical runs give identical /averages and /observables/T/value"
fi

# unwritable state directory: exit 3
run "$G" "${short[@]}" --state-dir /proc/granflow-nope
if [ "$rc" -ne 3 ]; then
	fail "--state-dir /proc/granflow-nope: expected exit 3, got $rc (stderr: $err)"
else
	pass "unwritable state dir exits 3"
fi

# inelastic collapse without the TC model: diagnosed, exit 4, never a hang
run timeout 60 "$G" --no-progress --state-dir "$tmp/collapse" --set particles.count=256 \
	--set collisions.tc_time=0 --set collisions.restitution=0.05 --set shear.rate=0 \
	--set particles.area_fraction=0.6 --set run.measure=2000
if [ "$rc" -ne 4 ]; then
	fail "collapse scene: expected exit 4, got $rc (stderr: $err)"
elif ! grep -q "inelastic collapse" <<<"$err"; then
	fail "collapse scene: no diagnosis on stderr ($err)"
else
	pass "inelastic collapse exits 4 with a diagnosis"
fi

finish
