#!/bin/bash
# test-local.sh GRANFLOWD GRANFLOW_SWEEP TINY.yaml - granflow-sweep on this machine:
# a 4-point sweep with --jobs 2; a second run skips every finished point without
# starting granflowd; collect writes table.csv (4 rows, finite N1 and stderr) and
# table.h5; figures writes non-empty 800x600 PNGs with their CSVs; bad sweep files
# exit 2 naming the key; a failing point is recorded in status.json with its exit
# status and last stderr line; an interrupted sweep (SIGTERM) resumes its point
# from the snapshot with --resume latest; a point extended by hand afterwards
# (granflowd --resume latest --set run.measure=...) reports both lives' CPU seconds.
set -u
G=${1:?usage: test-local.sh GRANFLOWD GRANFLOW_SWEEP TINY.yaml}
SW=${2:?usage}
TINY=${3:?usage}
G=$(realpath "$G"); SW=$(realpath "$SW"); TINY=$(realpath "$TINY")
ROOT=$(cd "$(dirname "$SW")/.." && pwd)
py=$(PATH=/usr/bin:/bin command -v python3)
# shellcheck source=tests/testlib.sh
. "$(dirname "${BASH_SOURCE[0]}")/../testlib.sh"
make_tmp sweep
bg=
at_exit() { [ -n "$bg" ] && kill "$bg" 2>/dev/null; }
cd "$tmp" || exit 1

# granflowd wrapper that logs every start
cat > "$tmp/gfd" <<EOS
#!/bin/bash
echo "\$*" >> "$tmp/calls"
exec "$G" "\$@"
EOS
chmod +x "$tmp/gfd"
ncalls() { [ -f "$tmp/calls" ] && wc -l < "$tmp/calls" || echo 0; }

# 1. run
"$SW" run "$TINY" --out "$tmp/s" --jobs 2 --granflowd "$tmp/gfd" > out1 2>&1
rc=$?
[ $rc -eq 0 ] && pass "run: exit 0" || { fail "run: exit $rc"; cat out1; }
n=$(ls "$tmp"/s/points/*/done 2>/dev/null | wc -l)
[ "$n" -eq 4 ] && pass "4 points done" || fail "$n points done, not 4"
grep -q "done 4/4" out1 && pass "progress line done 4/4" || fail "no progress line 'done 4/4'"
grep -q "ETA" out1 && pass "progress shows an ETA" || fail "no ETA in the progress"
c1=$(ncalls)
[ "$c1" -ge 4 ] && pass "granflowd started $c1 times (4 checks + 4 runs)" || fail "granflowd started $c1 times"

# 2. second run skips everything and starts no granflowd
"$SW" run "$TINY" --out "$tmp/s" --jobs 2 --granflowd "$tmp/gfd" > out2 2>&1
rc=$?
c2=$(ncalls)
[ $rc -eq 0 ] && pass "rerun: exit 0" || { fail "rerun: exit $rc"; cat out2; }
[ "$c2" -eq "$c1" ] && pass "rerun started no granflowd" || fail "rerun started $((c2 - c1)) granflowd"
grep -q "4 done already, 0 to run" out2 && pass "rerun reports 4 done already" || { fail "rerun message"; cat out2; }
"$SW" status "$tmp/s" > st 2>&1 && grep -q "done 4/4" st && pass "status: done 4/4" || { fail "status"; cat st; }

# 3. collect
"$SW" collect "$tmp/s" > out3 2>&1 || { fail "collect: exit $?"; cat out3; }
"$py" - "$tmp/s" > chk 2>&1 <<'EOP'
import csv, math, sys, h5py
d = sys.argv[1]
rows = list(csv.DictReader(open(d + "/table.csv")))
assert len(rows) == 4, "%d rows" % len(rows)
need = ["particles.area_fraction", "collisions.restitution", "N1", "N1_stderr", "N1_c", "mu",
        "p_stderr", "collisions", "measured_collisions", "wall_seconds", "phase", "stationary"]
for k in need:
    assert k in rows[0], "no column " + k
for r in rows:
    assert r["phase"] == "done", r["phase"]
    for k in ("N1", "N1_c", "p", "mu", "wall_seconds"):
        assert math.isfinite(float(r[k])), (r["name"], k, r[k])
    # an error is a number where the point's results.h5 trusts it, and NaN
    # (not a small number) where that says the run was too short
    a = h5py.File("%s/points/%s/results.h5" % (d, r["name"]), "r")["averages"]
    for k in ("N1", "p"):
        st = a[k].attrs["stderr_status"]
        st = st.decode() if isinstance(st, bytes) else str(st)
        v = float(r[k + "_stderr"])
        if st == "ok":
            assert math.isfinite(v) and v == float(a[k].attrs["stderr"]), (r["name"], k, v)
        else:
            assert math.isnan(v), (r["name"], k, v, st)
    assert int(r["collisions"]) > 0
t = h5py.File(d + "/table.h5", "r")["table"]
assert t.shape == (4,), t.shape
assert all(math.isfinite(x) for x in t["N1"]), t["N1"]
print("table ok")
EOP
grep -q "table ok" chk && pass "table.csv: 4 rows with finite N1, stderr; table.h5: 4 records" || { fail "table"; cat chk; }

# 4. figures
"$SW" figures "$tmp/s" --out "$tmp/figs" > out4 2>&1 || { fail "figures: exit $?"; cat out4; }
"$py" - "$tmp/figs" > chk 2>&1 <<'EOP'
import os, struct, sys
d = sys.argv[1]
for name in ("fig2a", "fig2b", "fig3", "fig6", "fig9", "relaxation"):
    p = os.path.join(d, name + ".png")
    b = open(p, "rb").read()
    assert len(b) > 5000, (p, len(b))
    assert b[:8] == b"\x89PNG\r\n\x1a\n" and b[12:16] == b"IHDR", p
    w, h = struct.unpack(">II", b[16:24])
    assert (w, h) == (800, 600), (p, w, h)
    c = os.path.join(d, name + ".csv")
    assert os.path.getsize(c) > 20, c
print("png ok")
EOP
grep -q "png ok" chk && pass "6 PNGs of 800x600 with their CSVs" || { fail "figures"; cat chk; }
grep -q "nu_bar" out4 && pass "figures prints nu_bar" || fail "figures printed no nu_bar"

# 5. bad sweep files: exit 2, the key named
bad() {   # bad NAME MESSAGE-REGEX YAML
	printf '%s\n' "$3" > "$tmp/bad.yaml"
	"$SW" run "$tmp/bad.yaml" --out "$tmp/bad-$1" --granflowd "$G" > bo 2> be
	rc=$?
	if [ $rc -eq 2 ] && grep -Eq "$2" be; then pass "bad sweep ($1): exit 2, $(head -c 150 be)"
	else fail "bad sweep ($1): exit $rc, stderr: $(cat be)"; fi
}
bad topkey "unknown key 'axis'" "axis: {particles.count: [2]}"
bad noaxes "axes: needs at least one axis" "set: {run.measure: 1}"
bad step "axes.particles.area_fraction.step: must be > 0" \
	"axes: {particles.area_fraction: {from: 0.1, to: 0.5, step: 0}}"
bad range "axes.particles.area_fraction: a range needs 'to'" \
	"axes: {particles.area_fraction: {from: 0.1, step: 0.1}}"
bad base "base: scene file .*nothere.yaml does not exist" \
	"base: nothere.yaml
axes: {run.seed: [1]}"
bad scenekey "particles.colour" "axes: {particles.colour: [1, 2]}"
bad scenevalue "area_fraction" "axes: {particles.area_fraction: [0.5, 0.95]}"

# 6. a failing point is recorded (64 disks cannot start at nu = 0.85: granflowd exit 2;
# at 0.8 the dense fluid start places them)
cat > "$tmp/failing.yaml" <<EOS
base: $ROOT/etc/granflow/scenes/usf-nu0.50-e0.70.yaml
axes: {particles.area_fraction: [0.85]}
set: {particles.count: 64, run.equilibrate: 10, run.measure: 20}
EOS
"$SW" run "$tmp/failing.yaml" --out "$tmp/f" --jobs 1 --granflowd "$G" > out6 2>&1
rc=$?
"$py" - "$tmp/f/points/nu0.850/status.json" > chk 2>&1 <<'EOP'
import json, sys
s = json.load(open(sys.argv[1]))
assert s["state"] == "failed" and s["exit_status"] == 2, s
assert "cannot place" in s["last_stderr"], s["last_stderr"]
print("status ok")
EOP
[ $rc -eq 1 ] && grep -q "status ok" chk && pass "failed point: run exits 1, status.json has exit 2 and the last stderr line" \
	|| { fail "failed point (run exit $rc)"; cat chk out6; }

# 7. SIGTERM -> checkpoint -> resume with --resume latest
if "$G" --help 2>&1 | grep -q -- "--resume"; then
	cat > "$tmp/long.yaml" <<EOS
base: $ROOT/etc/granflow/scenes/usf-nu0.50-e0.70.yaml
axes: {particles.area_fraction: [0.7]}
set: {particles.count: 1024, run.equilibrate: 100, run.measure: 6000, run.target_error: {},
      snapshots.every_seconds: 1}
EOS
	"$SW" run "$tmp/long.yaml" --out "$tmp/l" --jobs 1 --granflowd "$G" > out7 2>&1 &
	bg=$!
	P="$tmp/l/points/nu0.700"
	for _ in $(seq 1 100); do
		ls "$P"/snapshots/snap-*.h5 >/dev/null 2>&1 && break
		sleep 0.2
	done
	sleep 0.5
	kill -TERM "$bg"; wait "$bg"; rc=$?; bg=
	st=$("$py" -c "import json,sys; print(json.load(open(sys.argv[1]))['state'])" "$P/status.json" 2>&1)
	if [ $rc -eq 3 ] && [ "$st" = interrupted ]; then pass "SIGTERM: exit 3, point interrupted"
	else fail "SIGTERM: exit $rc, state $st"; cat out7; fi
	"$SW" run "$tmp/long.yaml" --out "$tmp/l" --jobs 1 --granflowd "$G" > out8 2>&1
	rc=$?
	res=$("$py" -c "import json,sys; s=json.load(open(sys.argv[1])); print(s['state'], s['resumed'], s['attempts'])" "$P/status.json" 2>&1)
	if [ $rc -eq 0 ] && [ "$res" = "done True 2" ] && grep -q "resuming from" "$P/granflowd.err"; then
		pass "rerun resumed the point from its snapshot and finished it"
	else fail "resume: exit $rc, state/resumed/attempts: $res"; cat out8; tail -n 3 "$P/granflowd.err"; fi

	# 8. a hand extension (granflowd --resume latest --set ..., no runner) counts in
	# the point's cpu_seconds: collect reports the runner's lives plus the hand one's
	"$py" - "$G" "$P" > hand 2>&1 <<'EOP'
import json, os, subprocess, sys
g, p = sys.argv[1:3]
before = json.load(open(p + "/status.json"))["cpu_seconds"]
proc = subprocess.Popen([g, "--state-dir", p, "--resume", "latest", "--set", "run.measure=7000",
                         "--no-progress"], stdout=subprocess.DEVNULL, stderr=open(p + "/hand.err", "w"))
_, status, ru = os.wait4(proc.pid, 0)
print(os.waitstatus_to_exitcode(status), before, ru.ru_utime + ru.ru_stime)
EOP
	read -r hrc before hand < hand
	"$SW" collect "$tmp/l" > out9 2>&1 || { fail "collect after the hand extension"; cat out9; }
	"$py" - "$tmp/l" "$before" "$hand" > chk 2>&1 <<'EOP'
import csv, sys
d, before, hand = sys.argv[1], float(sys.argv[2]), float(sys.argv[3])
row = list(csv.DictReader(open(d + "/table.csv")))[0]
got = float(row["cpu_seconds"])
assert hand > 0.2, "the hand extension took only %g CPU s" % hand
assert int(row["measured_collisions"]) > 6900 * 1024, row["measured_collisions"]   # was 6000
# granflowd counts its CPU up to its last write (a little under wait4's)
assert abs(got - (before + hand)) <= 0.05 + 0.1 * hand, (got, before, hand)
print("cpu ok: %.3f = %.3f by the runner + %.3f by hand" % (got, before, hand))
EOP
	if [ "$hrc" = 0 ] && grep -q "cpu ok" chk; then pass "hand extension: $(cat chk)"
	else fail "hand extension (exit $hrc): $(cat chk)"; tail -n 2 "$P/hand.err"; fi
else
	echo "skip: $G has no --resume (snapshots not built in): resume not tested"
fi

finish
