#!/bin/bash
# test-averages.sh GRANFLOWD GRANFLOWCTL - `get NAME` and `series NAME` for
# every average a scene measures (issue 11 item 4): block values with their
# times and collision counts, bounded (at most 512 blocks), consistent with
# each other and with `observables`; T and gamma_cal stay sampled series
# unless `blocks` is asked; the errors (unknown name, not measured, no block
# yet).  Needs python3.
set -u

G=$(realpath "${1:?usage: test-averages.sh GRANFLOWD GRANFLOWCTL}")
C=$(realpath "${2:?usage: test-averages.sh GRANFLOWD GRANFLOWCTL}")
py=$(PATH=/usr/bin:/bin command -v python3 || command -v python3)
# shellcheck source=tests/testlib.sh
. "$(dirname "${BASH_SOURCE[0]}")/../testlib.sh"
make_tmp avg

# start NAME ARGS...: granflowd in $tmp/NAME with its socket, until it answers
start() {
	local name=$1
	shift
	"$G" --no-progress --state-dir "$tmp/$name" --socket "$tmp/$name.sock" "$@" \
		>"$tmp/$name.out" 2>"$tmp/$name.err" &
	pids+=($!)
	for _ in $(seq 200); do
		"$C" --socket "$tmp/$name.sock" status >/dev/null 2>&1 && return 0
		sleep 0.05
	done
	fail "granflowd $name did not answer: $(cat "$tmp/$name.err")"
	return 1
}

# 1. still equilibrating: no block yet
start eq --set particles.count=64 --set run.equilibrate=1e7 --set run.measure=0 || exit 1
s="$tmp/eq.sock"
r=$("$C" --socket "$s" get N1)
jcheck "get N1 while equilibrating" "$r" '"no measured block of N1 yet" in r["error"]'
r=$("$C" --socket "$s" series p)
jcheck "series p while equilibrating" "$r" '"no measured block of p yet" in r["error"]'
"$C" --socket "$s" stop >/dev/null

# 2. measuring, with g(r) and the local-flow averages
start m --set particles.count=256 --set run.equilibrate=20 --set run.measure=0 \
	--set observables=[temperature,shear_rate,stress,collision_angles,pair_distribution,local_flow] || exit 1
s="$tmp/m.sock"
for _ in $(seq 400); do
	r=$("$C" --socket "$s" series N1)
	"$py" -c 'import json,sys; sys.exit(0 if len(json.loads(sys.argv[1]).get("t", [])) >= 20 else 1)' "$r" && break
	sleep 0.05
done
jcheck "series N1: block values" "$r" \
	'r["name"] == "N1" and r["kind"] == "blocks" and 20 <= len(r["t"]) == len(r["value"]) == len(r["collisions"]) <= 512 and r["t"] == sorted(r["t"]) and all(math.isfinite(v) for v in r["value"])'
# each block ends block_width elementary blocks of N/2 = 128 collisions after the one before
jcheck "series N1: collisions at the blocks' ends" "$r" \
	'all(b - a == r["block_width"] * 128 for a, b in zip(r["collisions"], r["collisions"][1:]))'
r=$("$C" --socket "$s" series N1 limit=3)
jcheck "series N1 limit=3" "$r" 'len(r["t"]) == len(r["value"]) == 3'
t2=$("$py" -c 'import json,sys; print(json.loads(sys.argv[1])["t"][1])' "$r")
r=$("$C" --socket "$s" series N1 since="$t2")
jcheck "series N1 since=$t2" "$r" "len(r['t']) >= 1 and min(r['t']) > $t2"
# every average observables lists answers get NAME with a block value
obs=$("$C" --socket "$s" observables)
names=$("$py" -c 'import json,sys; print(" ".join(sorted(json.loads(sys.argv[1])["observables"])))' "$obs")
n=0
for name in $names; do
	r=$("$C" --socket "$s" get "$name")
	if [ "$name" = T ] || [ "$name" = gamma_cal ]; then
		jcheck "get $name: the sampled series" "$r" "r['kind'] == 'samples' and r['name'] == '$name'"
		r=$("$C" --socket "$s" get "$name" blocks)
	fi
	"$py" -c 'import json,sys; r=json.loads(sys.argv[1]); sys.exit(0 if r.get("kind") == "blocks" and r["name"] == sys.argv[2] and r["time"] > 0 and r["collisions"] > 0 and r["block_width"] >= 1 else 1)' "$r" "$name" \
		&& n=$((n + 1)) || fail "get $name: $r"
done
[ "$n" -ge 25 ] && pass "get NAME: a block value for each of the $n averages observables lists" \
	|| fail "get NAME: only $n averages answered"
jcheck "observables lists the local-flow averages" "$obs" \
	'{"T_local", "N1_local", "N1_k_local", "g_contact", "theta_av"} <= set(r["observables"])'
# T's block values on request
r=$("$C" --socket "$s" series T blocks)
jcheck "series T blocks" "$r" 'r["kind"] == "blocks" and len(r["t"]) >= 20'
"$C" --socket "$s" stop >/dev/null

# 3. errors
start e --set particles.count=64 --set run.equilibrate=5 --set run.measure=0 \
	--set observables=[temperature] || exit 1
s="$tmp/e.sock"
for _ in $(seq 200); do
	"$C" --socket "$s" get T blocks | grep -q '"kind"' && break
	sleep 0.05
done
r=$("$C" --socket "$s" get N1)
jcheck "get N1 without stress" "$r" '"does not measure N1" in r["error"]'
r=$("$C" --socket "$s" get N2)
jcheck "get N2: unknown" "$r" '"unknown series or average" in r["error"]'
r=$("$C" --socket "$s" series T_local limit=0)
jcheck "series T_local limit=0" "$r" '"limit must be" in r["error"]'
r=$("$C" --socket "$s" get T blocks extra)
jcheck "get T blocks extra" "$r" '"usage" in r["error"]'
"$C" --socket "$s" stop >/dev/null

finish
