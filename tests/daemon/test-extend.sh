#!/bin/bash
# test-extend.sh - the service issue (#11): extend a run on --resume, branch
# a run with --from, the live results.h5, the journal's log lines, the
# summary from a running daemon and the unit attributes.
#   usage: test-extend.sh GRANFLOWD GRANFLOWCTL GRANFLOW-PLOT
# N = 256, runs of 100-200 collisions per disk: a few CPU seconds in all.
gfd=$1
ctl=$2
plot=$3
# shellcheck source=tests/testlib.sh
. "$(dirname "${BASH_SOURCE[0]}")/../testlib.sh"
make_tmp extend
at_exit() { kill $(jobs -p) 2>/dev/null; }
py=/usr/bin/python3
# a store whose columns are raw files next to series.h5 (HDF5 external storage)
export HDF5_EXTFILE_PREFIX='${ORIGIN}'
[ -x $py ] || py=python3
small=(--no-progress --set particles.count=256 --set run.equilibrate=50)

# ---- 1. extend: run 100 then extend to 200 == run 200 (same blocks, same digest)
run "$gfd" "${small[@]}" --state-dir "$tmp/long" --set run.measure=200
cp "$tmp/out" "$tmp/long.out"
run "$gfd" "${small[@]}" --state-dir "$tmp/ext" --set run.measure=100
[ "$rc" = 0 ] || fail "the 100-collision run exited $rc: $err"
run "$gfd" "${small[@]}" --state-dir "$tmp/ext" --resume latest --set run.measure=200
cp "$tmp/out" "$tmp/ext.out"
if [ "$rc" != 0 ]; then
	fail "--resume latest --set run.measure=200 exited $rc: $err"
elif ! grep -q "phase done after 64000 collisions" "$tmp/ext.out"; then
	fail "the extended run did not measure to 200 collisions per disk: $(grep phase "$tmp/ext.out")"
elif [ -z "$(digest_of "$tmp/long.out")" ] || [ "$(digest_of "$tmp/ext.out")" != "$(digest_of "$tmp/long.out")" ]; then
	fail "run 100 + extend to 200 gives digest $(digest_of "$tmp/ext.out"), run 200 gives $(digest_of "$tmp/long.out")"
else
	pass "extend: a done run with a larger run.measure goes on; digest equals the uninterrupted run's"
fi
grep -q "extending the run: run.measure changed" <<<"$err" && pass "the extension is logged" ||
	fail "no 'extending the run' log line: $err"
# on top of the snapshot's scene: without --set particles.count=256 the
# snapshot's 256 stays (the built-in default would be 1024)
run "$gfd" --no-progress --state-dir "$tmp/ext" --resume latest --set run.measure=250
if [ "$rc" = 0 ] && grep -q "N = 256" "$tmp/out" && grep -q "phase done after 76800 collisions" "$tmp/out"; then
	pass "--set applies on top of the snapshot's scene, not the built-in default"
else
	fail "--resume latest --set run.measure=250 alone: rc $rc, $(grep -E 'N =|phase' "$tmp/out") $err"
fi
# any other key: refused naming it, with the file's line
run "$gfd" "${small[@]}" --state-dir "$tmp/ext" --resume latest --set collisions.restitution=0.8
[ "$rc" = 2 ] && grep -q "key 'collisions.restitution' differs" <<<"$err" &&
	pass "a changed restitution on --resume: exit 2 naming the key" ||
	fail "changed restitution on --resume: rc $rc, $err"
printf 'run:\n  measure: 300\ncollisions:\n  restitution: 0.8\n' >"$tmp/ext.yaml"
run "$gfd" --no-progress --state-dir "$tmp/ext" --resume latest "$tmp/ext.yaml"
[ "$rc" = 2 ] && grep -q "ext.yaml:4: .*collisions.restitution" <<<"$err" &&
	pass "the refusal names the scene file's line" || fail "scene file refusal: rc $rc, $err"

# ---- 1b. extend run.until_time: run to t = 20, extend to t = 40 == run to t = 40
ut=(--set run.measure=100000)
run "$gfd" "${small[@]}" "${ut[@]}" --state-dir "$tmp/utB" --set run.until_time=40
cp "$tmp/out" "$tmp/utB.out"
run "$gfd" "${small[@]}" "${ut[@]}" --state-dir "$tmp/utA" --set run.until_time=20
cp "$tmp/out" "$tmp/utA.out"
run "$gfd" "${small[@]}" "${ut[@]}" --state-dir "$tmp/utA" --resume latest --set run.until_time=40
cp "$tmp/out" "$tmp/utAB.out"
dA=$(digest_of "$tmp/utA.out") dB=$(digest_of "$tmp/utB.out") dAB=$(digest_of "$tmp/utAB.out")
if [ "$rc" != 0 ]; then
	fail "--resume latest --set run.until_time=40 exited $rc: $err"
elif ! grep -q "ended at t = 40[.0-9]*: run.until_time = 40 reached" "$tmp/utAB.out" ||
	! grep -q "ended at t = 20[.0-9]*: run.until_time = 20 reached" "$tmp/utA.out"; then
	fail "the runs did not end at their run.until_time: $(grep -h 'ended at' "$tmp"/ut*.out)"
elif [ -z "$dB" ] || [ "$dA" = "$dB" ] || [ "$dAB" != "$dB" ]; then
	fail "run to t = 20 ($dA) + extend to t = 40 gives digest $dAB, run to t = 40 gives $dB"
else
	pass "extend run.until_time 20 -> 40: digest $dAB equals the run straight to t = 40"
fi

# ---- 2. branch: e = 0.7 snapshot to e = 0.9, same disks at the start
parent=$(ls "$tmp"/long/snapshots/snap-*.h5 | tail -1)
run "$gfd" --no-progress --state-dir "$tmp/br" --from "$parent" --set collisions.restitution=0.9 \
	--set run.equilibrate=10 --set run.measure=20
cp "$tmp/err" "$tmp/br.err"
if [ "$rc" != 0 ]; then
	fail "--from exited $rc: $err"
else
	pass "--from runs"
	$py - "$parent" "$tmp/br" >"$tmp/py" 2>&1 <<'EOF'
import sys, h5py, numpy as np
parent, br = sys.argv[1], sys.argv[2]
with h5py.File(parent, "r") as p, h5py.File(br + "/snapshots/snap-000000000000000.h5", "r") as s:
    for name in ("position_sync",):
        a, b = p["particles/all/" + name][:], s["particles/all/" + name][:]
        assert a.shape == b.shape and np.array_equal(a, b), "positions differ: %g" % abs(a - b).max()
    pid = p["granflow"].attrs["run_id"]
with h5py.File(br + "/results.h5", "r") as r:
    a = r["parameters"].attrs
    assert a["parent_file"].decode().endswith(parent.split("/")[-1]), a["parent_file"]
    assert a["parent_run_id"] == pid, (a["parent_run_id"], pid)
    assert a["parent_collisions"] == 64000, a["parent_collisions"]
    assert a["run_id"] != pid
    assert abs(a["restitution"] - 0.9) < 1e-15
print("ok")
EOF
	grep -q '^ok$' "$tmp/py" && pass "the branch starts from the parent's positions (bitwise); results.h5 names the parent" ||
		fail "branch check: $(cat "$tmp/py")"
fi
# another shear rate: the disks stay, the Lees-Edwards offset is the parent's
run "$gfd" --no-progress --state-dir "$tmp/g2" --from "$parent" --set shear.rate=2 \
	--set run.equilibrate=10 --set run.measure=20
if [ "$rc" != 0 ]; then
	fail "--from with shear.rate=2 exited $rc: $err"
else
	$py - "$parent" "$tmp/g2/snapshots/snap-000000000000000.h5" >"$tmp/py" 2>&1 <<'EOF2'
import sys, h5py, numpy as np
with h5py.File(sys.argv[1], "r") as p, h5py.File(sys.argv[2], "r") as s:
    a, b = p["particles/all/position_sync"][:], s["particles/all/position_sync"][:]
    assert np.abs(a - b).max() < 1e-12, np.abs(a - b).max()
    o1, o2 = p["parameters"].attrs["le_offset"], s["parameters"].attrs["le_offset"]
    assert abs(o1 - o2) < 1e-12, (o1, o2)
    t = s["parameters"].attrs["time"]
    assert 0 <= t < 0.5 + 1e-12, t        # in [0, 1/gamma) with gamma = 2
print("ok")
EOF2
	grep -q '^ok$' "$tmp/py" && pass "a branch with another shear rate keeps the disks and the Lees-Edwards offset" ||
		fail "branch to shear.rate=2: $(cat "$tmp/py")"
fi
run "$gfd" --no-progress --state-dir "$tmp/br2" --from "$parent" --set particles.count=512
[ "$rc" = 2 ] && grep -q "particles.count = 512 differs from the snapshot's 256" <<<"$err" &&
	pass "a branch with another N: exit 2 naming particles.count" || fail "--from with N = 512: rc $rc, $err"
run "$gfd" --no-progress --state-dir "$tmp/br" --from "$parent"
[ "$rc" = 2 ] && grep -q "already holds a run" <<<"$err" &&
	pass "a branch into a directory that holds a run: exit 2" || fail "--from into a used directory: rc $rc, $err"

# ---- 3, 5, 6. a live run: results.h5 while it runs, the summary from the daemon, log lines
# (no periodic snapshots: the results.h5 before the checkpoint is the start's)
"$gfd" "${small[@]}" --state-dir "$tmp/live" --set run.measure=0 --log-every 0.2 \
	--set snapshots.every_collisions=0 --set snapshots.every_seconds=0 \
	>"$tmp/live.out" 2>"$tmp/live.err" &
pid=$!
for _ in $(seq 100); do [ -S "$tmp/live/control.sock" ] && [ -f "$tmp/live/results.h5" ] && break; sleep 0.1; done
$py - "$tmp/live/results.h5" >"$tmp/py" 2>&1 <<'EOF'
import sys, h5py
with h5py.File(sys.argv[1], "r") as f:
    assert f["averages"].attrs["phase"] in (b"equilibrating", b"measuring"), f["averages"].attrs["phase"]
    assert "T" in f["observables"] and "value" in f["observables/T"], list(f["observables"])
print("ok")
EOF
if grep -q '^ok$' "$tmp/py" && [ -z "$(ls "$tmp/live/snapshots" 2>/dev/null)" ]; then
	pass "results.h5 is there from the start, before any snapshot"
else
	fail "no live results.h5 at the start: $(cat "$tmp/py"; ls "$tmp/live" "$tmp/live/snapshots" 2>&1)"
fi
sleep 1
"$ctl" --state-dir "$tmp/live" checkpoint >/dev/null
kill -USR1 $pid; sleep 0.5
(cd / && $py - "$tmp/live/results.h5" >"$tmp/py" 2>&1 <<'EOF'
import sys, h5py
with h5py.File(sys.argv[1], "r") as f:
    assert f["averages"].attrs["phase"] == b"measuring", f["averages"].attrs["phase"]
    import math
    v = f["observables/T/value"][:]   # the store's raw file, found from any directory
    assert len(v) > 10 and len(f["observables/T/time"][:]) == len(v), len(v)
    assert all(math.isfinite(x) and x > 0 for x in v), v[:5]
    assert f["averages/N1"].attrs["unit"] == b"1"
    assert f["averages/T"].attrs["unit"] == b"sigma^2 gamma^2"
print("ok")
EOF
)
grep -q '^ok$' "$tmp/py" && pass "a live results.h5: readable with h5py from another directory, its series over the store's raw files" ||
	fail "live results.h5: $(cat "$tmp/py")"
run "$py" "$plot" series "$tmp/live/results.h5" -o "$tmp/live-series.png"
[ "$rc" = 0 ] && [ -s "$tmp/live-series.png" ] && pass "granflow-plot series works on a live results.h5" ||
	fail "granflow-plot on a live results.h5: rc $rc, $err"
run "$py" "$plot" series "$(ls "$tmp"/live/snapshots/snap-*.h5 | tail -1)" -o "$tmp/x.png"
[ "$rc" != 0 ] && grep -q "is a snapshot, not a results file" <<<"$err" &&
	pass "granflow-plot handed a snapshot says so" || fail "granflow-plot on a snapshot: rc $rc, $err"
run "$ctl" --state-dir "$tmp/live" summary
if [ "$rc" = 0 ] && grep -q "(running)" "$tmp/out" && grep -qE '^  N1 +[0-9.]+ ± ' "$tmp/out" &&
	grep -q "sigma^2 gamma^2" "$tmp/out" && grep -q "drift z" "$tmp/out"; then
	pass "granflowctl summary without a file asks the running daemon"
else
	fail "summary from the daemon: rc $rc, $out $err"
fi
run "$ctl" --state-dir "$tmp/live" help
grep -q '"units":{' "$tmp/out" && grep -q '"N1":"1"' "$tmp/out" && pass "help gives the units" ||
	fail "help has no units: $out"
run "$ctl" --state-dir "$tmp/live" observables
grep -q '"unit":"sigma^2 gamma^2"' "$tmp/out" && grep -q '"drift_z":' "$tmp/out" && grep -q '"slow_mode":' "$tmp/out" &&
	pass "observables gives unit, drift_z and the slow mode" || fail "observables: $out"
"$ctl" --state-dir "$tmp/live" stop >/dev/null
wait $pid
st=$?
[ $st = 0 ] || fail "the live run exited $st"
grep -q "granflowd: start: pid $pid, granflow .*N = 256, nu = 0.5, e = 0.7, shear rate = 1, socket .*state directory .*fresh run" "$tmp/live.err" &&
	pass "the start line" || fail "no start line: $(head -3 "$tmp/live.err")"
grep -qE "granflowd: status: [0-9]+ collisions, .* collisions/s, measuring, t = .*, T = .*, N1 = .*ETA" "$tmp/live.err" &&
	pass "periodic status lines (--log-every)" || fail "no periodic line: $(cat "$tmp/live.err")"
grep -q "granflowd: SIGUSR1 snapshot" "$tmp/live.err" && grep -q "granflowd: checkpoint: snapshot" "$tmp/live.err" &&
	pass "one line per snapshot" || fail "snapshot lines missing"
grep -q "granflowd: end: exit status 0, measuring" "$tmp/live.err" && pass "the end line" ||
	fail "no end line: $(tail -3 "$tmp/live.err")"
grep -q "branched from .*snap-000000000064000.h5 (run [0-9a-f]*, 64000 collisions)" "$tmp/br.err" &&
	pass "the start line of a branch names its parent" || fail "branch start line: $(cat "$tmp/br.err")"
# the final results.h5: the series copied in, with units
$py - "$tmp/live/results.h5" >"$tmp/py" 2>&1 <<'EOF'
import sys, h5py
with h5py.File(sys.argv[1], "r") as f:
    assert isinstance(f.get("observables/T", getlink=True), h5py.HardLink)
    t = f["observables/T/time"]
    assert len(t) > 10 and t.attrs["unit"] == b"1/gamma"
    assert f["error_vs_runtime/sim_time"].attrs["unit"] == b"1/gamma"
    assert "slow_tau_time" in f["averages"].attrs
print("ok")
EOF
grep -q '^ok$' "$tmp/py" && pass "the final results.h5 holds the series (copied) with unit attributes" ||
	fail "final results.h5: $(cat "$tmp/py")"
$py - "$parent" >"$tmp/py" 2>&1 <<'EOF'
import sys, h5py
with h5py.File(sys.argv[1], "r") as f:
    assert f["particles/all/position"].attrs["unit"] == b"L", f["particles/all/position"].attrs.get("unit")
    assert f["particles/all/position_sync"].attrs["unit"] == b"L"
print("ok")
EOF
grep -q '^ok$' "$tmp/py" && pass "snapshot datasets carry unit attributes" || fail "snapshot units: $(cat "$tmp/py")"

# ---- CPU seconds across lives: a hand resume from an older snapshot than
# the newest.  /parameters@cpu_seconds is the CPU that made the state it
# reports (the resumed snapshot's count plus this life's); cpu_seconds_spent
# is every life's in the directory, the work past that snapshot included
# (what a sweep point's cpu_seconds adds up, docs/files.md).
cpu=(--no-progress --set particles.count=1024 --set run.equilibrate=100 --set run.measure=1500
     --set snapshots.every_collisions=409600 --set snapshots.keep=10)
run "$gfd" "${cpu[@]}" --state-dir "$tmp/cpu"
[ "$rc" = 0 ] || fail "the CPU run exited $rc: $err"
old=$(ls "$tmp/cpu/snapshots"/snap-*.h5 | head -n 1)
$py - "$tmp/cpu" "$old" >"$tmp/cpu.before" 2>&1 <<'EOF'
import sys, glob, h5py
d, old = sys.argv[1], sys.argv[2]
snaps = [h5py.File(p, "r")["granflow"].attrs for p in sorted(glob.glob(d + "/snapshots/snap-*.h5"))]
r = h5py.File(d + "/results.h5", "r")["parameters"].attrs
# a life from a fresh start: both counts are its CPU
assert all(abs(a["cpu_seconds_spent"] - a["cpu_seconds"]) < 1e-3 for a in snaps), "spent != cpu in life 1"
assert abs(r["cpu_seconds_spent"] - r["cpu_seconds"]) < 1e-3
print(h5py.File(old, "r")["granflow"].attrs["cpu_seconds"], max(a["cpu_seconds_spent"] for a in snaps))
EOF
read -r c_old c_all <"$tmp/cpu.before" || true
/usr/bin/time -f "%U %S" -o "$tmp/cpu.time" "$gfd" "${cpu[@]}" --state-dir "$tmp/cpu" --resume "$old" \
	>"$tmp/out" 2>"$tmp/err" </dev/null
rc=$?
$py - "$tmp/cpu/results.h5" "$c_old" "$c_all" "$(cat "$tmp/cpu.time")" >"$tmp/py" 2>&1 <<'EOF'
import sys, h5py
a = h5py.File(sys.argv[1], "r")["parameters"].attrs
c_old, c_all = float(sys.argv[2]), float(sys.argv[3])
u, s = map(float, sys.argv[4].split())
life = u + s
cpu, spent = a["cpu_seconds"], a["cpu_seconds_spent"]
assert c_all - c_old > 0.2, "too little CPU past the older snapshot to tell (%g)" % (c_all - c_old)
# this life's CPU as the process counted it (time(1) adds its start and exit)
assert abs(cpu - c_old - life) < 0.05 + 0.05 * life, "cpu_seconds %g != %g + this life %g" % (cpu, c_old, life)
# every life: the first one's whole count, plus this one's
assert abs((spent - cpu) - (c_all - c_old)) < 0.01, "spent %g - cpu %g != %g - %g" % (spent, cpu, c_all, c_old)
print("ok: cpu_seconds %.3f = %.3f (the snapshot) + %.3f (this life); spent %.3f = %.3f (life 1) + this life"
      % (cpu, c_old, cpu - c_old, spent, c_all))
EOF
[ "$rc" = 0 ] && grep -q '^ok' "$tmp/py" &&
	pass "a hand resume from an older snapshot: $(sed 's/^ok: //' "$tmp/py")" ||
	fail "CPU seconds of a resume from an older snapshot: rc $rc, $(cat "$tmp/cpu.before" "$tmp/py") $err"

finish
