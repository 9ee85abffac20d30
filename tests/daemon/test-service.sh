#!/bin/bash
# test-service.sh GRANFLOWD GRANFLOWCTL UNIT - granflowd as a service:
# the control protocol (every command, errors, over-long and binary input,
# 200 concurrent clients, the 256-client limit, a client that never reads,
# socket mode 0600, SO_PEERCRED), granflowctl (--human, exit 1/2/3),
# checkpoint, SIGUSR1, a second daemon on a live socket, and exact
# continuation compared with one uninterrupted run: (a) `stop` then
# --resume latest, (b) SIGTERM then resume, (c) ten or more kill -9 at random
# moments, each followed by --resume latest.  Finally systemd-analyze verify
# on the unit with ExecStart pointing at the built binary.
# Needs python3 and h5dump.
set -u

G=${1:?usage: test-service.sh GRANFLOWD GRANFLOWCTL UNIT}
C=${2:?usage: test-service.sh GRANFLOWD GRANFLOWCTL UNIT}
UNIT=${3:?usage: test-service.sh GRANFLOWD GRANFLOWCTL UNIT}
G=$(realpath "$G")
C=$(realpath "$C")
UNIT=$(realpath "$UNIT")
for p in python3 h5dump; do
	command -v $p >/dev/null || { echo "FAIL: $p is needed"; exit 1; }
done
# the system's python3 if there is one: it starts faster than a pyenv shim
py=$(PATH=/usr/bin:/bin command -v python3 || command -v python3)
# shellcheck source=tests/testlib.sh
. "$(dirname "${BASH_SOURCE[0]}")/../testlib.sh"
make_tmp svc
cd "$tmp" || exit 1
SECONDS=0

# wait_socket SOCK PID: until granflowctl status answers (10 s)
wait_socket() {
	for _ in $(seq 200); do
		"$C" --socket "$1" status >/dev/null 2>&1 && return 0
		kill -0 "$2" 2>/dev/null || return 1
		sleep 0.05
	done
	return 1
}

# field JSON KEY

# raw SOCK PYTHON...: run a small python client with s = connected socket
raw() {
	local sock=$1
	shift
	"$py" - "$sock" <<EOF
import json, os, random, socket, sys, time
def connect():
    s = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    s.connect(sys.argv[1])  # blocking: waits while the listen queue is full
    s.settimeout(20)
    return s
def lines(s, n):
    buf = b""
    out = []
    while len(out) < n:
        try:
            d = s.recv(65536)
        except ConnectionResetError:
            d = b""
        if not d:
            break
        buf += d
        while b"\n" in buf and len(out) < n:
            l, buf = buf.split(b"\n", 1)
            out.append(json.loads(l))
    return out
$*
EOF
}

# ------------------------------------------------------------ protocol
# Open-ended (measure 0) so it is still running for every check; stopped below.
sock="$tmp/run/ctl/control.sock"
"$G" --no-progress --state-dir "$tmp/p" --socket "$sock" \
	--set particles.count=512 --set run.equilibrate=50 --set run.measure=0 \
	--set observables=[temperature,shear_rate,stress,collision_angles] \
	--set snapshots.every_collisions=0 >"$tmp/p.out" 2>"$tmp/p.err" &
dpid=$!
pids+=("$dpid")
if ! wait_socket "$sock" "$dpid"; then
	fail "granflowd did not answer on $sock: $(cat "$tmp/p.err")"
	echo "$passes passed, $fails failed"
	exit 1
fi
pass "granflowd answers on its socket"

mode=$(stat -c %a "$sock")
[ "$mode" = 600 ] && pass "socket mode 0600" || fail "socket mode is $mode, expected 600"
dmode=$(stat -c %a "$tmp/run/ctl")
[ "$dmode" = 700 ] && pass "socket directory made 0700" || fail "socket directory mode $dmode, expected 700"

r=$("$C" --socket "$sock" status)
jcheck "status" "$r" 'r["protocol"] == 1 and r["scene"] and r["phase"] in ("equilibrating", "measuring") and isinstance(r["collisions"], int) and isinstance(r["time"], float) and "collisions_per_second" in r and "eta_seconds" in r and "last_snapshot" in r and r["digest"].startswith("0x") and len(r["digest"]) == 18'
sleep 0.3
r=$("$C" --socket "$sock" get T)
jcheck "get T" "$r" 'r["name"] == "T" and r["value"] > 0 and r["time"] > 0 and r["collisions"] > 0'
r=$("$C" --socket "$sock" get gamma_cal)
jcheck "get gamma_cal" "$r" 'r["name"] == "gamma_cal" and isinstance(r["value"], float) and r["time"] > 0'
r=$("$C" --socket "$sock" series T limit=7)
jcheck "series T limit=7" "$r" 'r["name"] == "T" and len(r["t"]) == len(r["value"]) == 7 and r["t"] == sorted(r["t"])'
since=$(field "$r" t | "$py" -c 'import sys, ast; print(ast.literal_eval(sys.stdin.read())[3])')
r=$("$C" --socket "$sock" series T since="$since")
jcheck "series T since=$since" "$r" "len(r['t']) >= 3 and min(r['t']) > $since and len(r['t']) == len(r['value'])"
r=$("$C" --socket "$sock" series gamma_cal)
jcheck "series gamma_cal (default limit)" "$r" 'r["name"] == "gamma_cal" and 0 < len(r["t"]) <= 1000'
sleep 0.5
r=$("$C" --socket "$sock" observables)
jcheck "observables" "$r" 'all(k in r["observables"] for k in ("T", "N1", "p", "mu", "gamma_cal")) and all({"mean", "stderr", "stderr_reason", "blocks", "n_eff", "still_needed"} <= set(v) for v in r["observables"].values()) and r["stationary"] in (True, False, None) and isinstance(r["verdict"], str)'
r=$("$C" --socket "$sock" crystal)
jcheck "crystal" "$r" 'r["status"] == "not measured" and "note" in r'
r=$("$C" --socket "$sock" help)
jcheck "help" "$r" 'r["protocol"] == 1 and {c["name"] for c in r["commands"]} >= {"status", "get", "series", "observables", "crystal", "checkpoint", "stop", "help"} and all(c["doc"] for c in r["commands"])'

# errors: reply {"error"}, granflowctl exits 1, the run goes on
for req in "bogus" "get" "get X" "get T extra" "series" "series T limit=0" "series T limit=100001" \
	"series T since=abc" "series T frob=1" "status now" "a b c d e f g h i j"; do
	# shellcheck disable=SC2086 # the request is words on purpose
	r=$("$C" --socket "$sock" $req)
	rc=$?
	if [ "$rc" -ne 1 ]; then
		fail "'$req': granflowctl exit $rc, expected 1 (reply $r)"
	else
		jcheck "'$req' gets an error" "$r" '"error" in r and len(r) == 1'
	fi
done

# one connection: NUL, bad UTF-8, CR LF, empty line, then status, all answered in order
out=$(raw "$sock" '
s = connect()
s.sendall(b"sta\x00tus\n" + b"\xff\xfe status\n" + b"\xc0\xaf\n" + b"help\r\n" + b"\n" + "caf\u00e9\n".encode() + b"status\n")
r = lines(s, 7)
assert len(r) == 7, r
assert "NUL" in r[0]["error"], r[0]
assert "UTF-8" in r[1]["error"] and "UTF-8" in r[2]["error"], r[1:3]
assert r[3]["protocol"] == 1 and "commands" in r[3], r[3]
assert "error" in r[4] and "error" in r[5], r[4:6]
assert r[6]["protocol"] == 1 and "phase" in r[6], r[6]
print("fine")' 2>&1)
[ "$out" = fine ] && pass "NUL, invalid UTF-8, CRLF, empty and unknown lines on one connection" ||
	fail "binary requests: $out"

# a 5000-byte line: error, connection closed; a 4096-byte one (with its \n) is fine
out=$(raw "$sock" '
s = connect()
s.sendall(b"x" * 5000 + b"\nstatus\n")
r = lines(s, 5)
assert len(r) == 1 and r[0] == {"error": "request longer than 4096 bytes"}, r
s = connect()
s.sendall(b"status" + b" " * 4089 + b"\n")
r = lines(s, 1)
assert r and r[0]["protocol"] == 1, r
s = connect()
s.sendall(b"status" + b" " * 4090 + b"\n")
r = lines(s, 1)
assert r and "longer" in r[0]["error"], r
print("fine")' 2>&1)
[ "$out" = fine ] && pass "5000-byte line refused and connection closed; 4096 bytes with newline accepted" ||
	fail "long lines: $out"
kill -0 "$dpid" 2>/dev/null && pass "daemon alive after long lines" || fail "daemon died after long lines"

# 200 concurrent clients, each sending status; all answered
out=$(raw "$sock" '
socks = [connect() for _ in range(200)]
for s in socks:
    s.sendall(b"status\n")
ok = sum(1 for s in socks if lines(s, 1)[0].get("protocol") == 1)
print(ok)' 2>&1)
[ "$out" = 200 ] && pass "200 concurrent clients all answered" || fail "200 concurrent clients: $out"

# more than 256 clients: the extra ones get an error and are closed
sleep 0.3
out=$(raw "$sock" '
socks = [connect() for _ in range(262)]
time.sleep(0.5)
for s in socks:
    try:
        s.sendall(b"status\n")
    except OSError:
        pass
good = bad = 0
for s in socks:
    try:
        r = lines(s, 1)
    except OSError:
        r = []
    if r and r[0].get("protocol") == 1:
        good += 1
    elif r and "too many clients" in r[0].get("error", ""):
        bad += 1
print(good, bad)' 2>&1)
[ "$out" = "256 6" ] && pass "256 clients served, 6 more refused with an error" ||
	fail "client limit: expected '256 6' (served, refused), got $out"

# random bytes from a seeded generator: answered or dropped, the run goes on
sleep 0.3   # the 262 clients above must be gone, or this one is refused
out=$(raw "$sock" '
random.seed(2385)
s = connect()
try:
    s.sendall(bytes(random.getrandbits(8) for _ in range(100000)))
    s.shutdown(socket.SHUT_WR)
    n = 0
    while True:
        d = s.recv(65536)
        if not d:
            break
        n += d.count(b"\n")
except OSError as e:
    n = type(e).__name__
print("fine", n)' 2>&1)
case $out in fine*) pass "random bytes client ($out replies)" ;; *) fail "random bytes: $out" ;; esac

# a client that never reads: dropped once its backlog is full; the run goes on
c0=$(field "$("$C" --socket "$sock" status)" collisions)
out=$(raw "$sock" '
s = connect()
s.settimeout(10)
sent = 0
try:
    for _ in range(20000):
        s.sendall(b"series T limit=100000\n")
        sent += 1
except OSError as e:
    print("dropped after", sent, type(e).__name__)
else:
    print("never dropped")' 2>&1)
c1=$(field "$("$C" --socket "$sock" status)" collisions)
case $out in
dropped*) pass "a client that never reads is dropped ($out)" ;;
*) fail "a client that never reads: $out" ;;
esac
[ "$c1" -gt "$c0" ] && pass "the run went on meanwhile ($c0 -> $c1 collisions)" ||
	fail "the run stalled behind a non-reading client ($c0 -> $c1)"
grep -q "does not read" "$tmp/p.err" && pass "the drop is logged" || fail "no log line for the dropped client"

# SO_PEERCRED: another uid is refused even when the socket mode lets it in
if [ "$(id -u)" = 0 ] && command -v setpriv >/dev/null && [ "${py#/usr/}" != "$py" ]; then
	chmod 711 "$tmp" "$tmp/run" "$tmp/run/ctl"
	chmod 666 "$sock"
	out=$(setpriv --reuid=65534 --regid=65534 --clear-groups "$py" -c '
import socket, sys
s = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
s.settimeout(10)
s.connect(sys.argv[1])
try:
    s.sendall(b"status\n")
    print(repr(s.recv(100)))
except OSError as e:
    print(type(e).__name__)' "$sock" 2>&1)
	chmod 600 "$sock"
	chmod 700 "$tmp" "$tmp/run" "$tmp/run/ctl"
	sleep 0.2
	if { [ "$out" = "b''" ] || [ "$out" = ConnectionResetError ] || [ "$out" = BrokenPipeError ]; } &&
		grep -q "refusing client uid 65534" "$tmp/p.err"; then
		pass "uid 65534 refused and logged"
	else
		fail "SO_PEERCRED: uid 65534 got '$out'; log: $(grep refusing "$tmp/p.err")"
	fi
else
	echo "skip: SO_PEERCRED check needs root, setpriv and a python3 under /usr"
fi

# granflowctl
out=$("$C" --socket "$sock" --human status)
rc=$?
if [ "$rc" -eq 0 ] && grep -q '^phase: *\(equilibrating\|measuring\)$' <<<"$out" && grep -q '^collisions: *[0-9]' <<<"$out"; then
	pass "granflowctl --human status"
else
	fail "granflowctl --human status (exit $rc): $out"
fi
out=$("$C" --socket "$sock" --human observables)
grep -qE '^  N1 +[-0-9.e()]+ ± [0-9a-z.()e+ -]+ +1 +[0-9]+ ' <<<"$out" && grep -q 'drift z' <<<"$out" &&
	pass "granflowctl --human observables: the summary's table (mean ± error, unit, drift z)" ||
	fail "granflowctl --human observables: $out"
out=$("$C" --socket "$sock" --human series T limit=3)
[ "$(grep -c '^  [0-9]' <<<"$out")" = 3 ] && pass "granflowctl --human series: two columns" ||
	fail "granflowctl --human series: $out"
"$C" --socket "$sock" --human bogus >/dev/null 2>"$tmp/ctl.err"
rc=$?
[ "$rc" = 1 ] && grep -q unknown "$tmp/ctl.err" && pass "granflowctl --human error reply: exit 1, message on stderr" ||
	fail "granflowctl --human bogus: exit $rc, $(cat "$tmp/ctl.err")"
"$C" --socket "$tmp/nope.sock" status 2>"$tmp/ctl.err"
rc=$?
[ "$rc" = 3 ] && grep -q "no granflowd listening on $tmp/nope.sock (no such file)" "$tmp/ctl.err" &&
	pass "granflowctl against a missing socket exits 3" || fail "missing socket: exit $rc, $(cat "$tmp/ctl.err")"
"$py" -c 'import socket,sys; s=socket.socket(socket.AF_UNIX); s.bind(sys.argv[1])' "$tmp/dead.sock"
"$C" --socket "$tmp/dead.sock" status 2>"$tmp/ctl.err"
rc=$?
[ "$rc" = 3 ] && grep -q "connection refused" "$tmp/ctl.err" && pass "granflowctl against a dead socket exits 3" ||
	fail "dead socket: exit $rc, $(cat "$tmp/ctl.err")"
"$C" >/dev/null 2>&1
rc=$?
[ "$rc" = 2 ] && pass "granflowctl without a command exits 2" || fail "granflowctl without a command: exit $rc"
"$C" --timeout x status >/dev/null 2>&1
rc=$?
[ "$rc" = 2 ] && pass "granflowctl --timeout x exits 2" || fail "granflowctl --timeout x: exit $rc"
"$C" --help | grep -q -- "--human" && pass "granflowctl --help" || fail "granflowctl --help"

# a second daemon on the same (live) socket is refused with exit 2
"$G" --no-progress --state-dir "$tmp/p2" --socket "$sock" >/dev/null 2>"$tmp/p2.err"
rc=$?
[ "$rc" = 2 ] && grep -q "another granflowd is listening" "$tmp/p2.err" &&
	pass "a second daemon on a live socket: exit 2" || fail "second daemon: exit $rc, $(cat "$tmp/p2.err")"
kill -0 "$dpid" 2>/dev/null && "$C" --socket "$sock" status >/dev/null &&
	pass "the first daemon still serves its socket" || fail "the first daemon lost its socket"

# checkpoint and SIGUSR1
r=$("$C" --socket "$sock" checkpoint)
jcheck "checkpoint reply" "$r" '"snapshot" in r'
snap=$(field "$r" snapshot 2>/dev/null)
[ -n "$snap" ] && [ -f "$snap" ] && pass "checkpoint wrote $snap" || fail "checkpoint path '$snap' does not exist"
r=$("$C" --socket "$sock" status)
[ "$(field "$r" last_snapshot)" = "$snap" ] && pass "status names the last snapshot" ||
	fail "status last_snapshot is not $snap: $r"
n0=$(ls "$tmp/p/snapshots" | grep -c '^snap-.*\.h5$')
kill -USR1 "$dpid"
for _ in $(seq 100); do
	[ "$(ls "$tmp/p/snapshots" | grep -c '^snap-.*\.h5$')" -gt "$n0" ] && break
	sleep 0.05
done
n1=$(ls "$tmp/p/snapshots" | grep -c '^snap-.*\.h5$')
[ "$n1" -gt "$n0" ] && kill -0 "$dpid" 2>/dev/null && pass "SIGUSR1 writes a snapshot and the run goes on" ||
	fail "SIGUSR1: $n0 -> $n1 snapshots"

# stop: reply, exit 0, socket removed, the final results.h5 (a live one is there from the start)
touch "$tmp/before-stop"
r=$("$C" --socket "$sock" stop)
jcheck "stop reply" "$r" 'r.get("stopping") is True and "snapshot" in r'
wait "$dpid"
rc=$?
[ "$rc" = 0 ] && pass "stop: granflowd exits 0" || fail "stop: granflowd exit $rc: $(tail -n 3 "$tmp/p.err")"
[ ! -e "$sock" ] && pass "the socket is removed at exit" || fail "the socket $sock is left behind"
[ "$tmp/p/results.h5" -nt "$tmp/before-stop" ] && pass "stop wrote results.h5" || fail "stop did not write results.h5"

# a scene without shear_rate: get gamma_cal is an error; --resume with a different scene: exit 2
"$G" --no-progress --state-dir "$tmp/q" --set particles.count=256 --set run.measure=0 \
	--set observables=[temperature] --set snapshots.every_collisions=0 >/dev/null 2>"$tmp/q.err" &
qpid=$!
pids+=("$qpid")
if wait_socket "$tmp/q/control.sock" "$qpid"; then
	r=$("$C" --state-dir "$tmp/q" get gamma_cal)
	jcheck "get gamma_cal when not measured" "$r" '"does not measure" in r["error"]'
	"$C" --state-dir "$tmp/q" stop >/dev/null
	wait "$qpid"
	"$G" --no-progress --state-dir "$tmp/q" --resume latest --set particles.count=512 >/dev/null 2>"$tmp/q2.err"
	rc=$?
	[ "$rc" = 2 ] && grep -q "differs" "$tmp/q2.err" && pass "--resume with a different scene: exit 2 ($(cat "$tmp/q2.err"))" ||
		fail "--resume with a different scene: exit $rc, $(cat "$tmp/q2.err")"
else
	fail "second scene did not start: $(cat "$tmp/q.err")"
fi
# sd_notify: READY=1 once the socket answers, STATUS=, WATCHDOG=1 with
# WATCHDOG_USEC set, STOPPING=1 on stop (a fake NOTIFY_SOCKET)
if ldd "$G" 2>/dev/null | grep -q libsystemd; then
	"$py" -c '
import socket, sys, time
s = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
s.bind(sys.argv[1])
s.settimeout(0.2)
end = time.time() + 30
with open(sys.argv[2], "w") as f:
    while time.time() < end:
        try:
            m = s.recv(4096).decode()
        except socket.timeout:
            continue
        f.write(m.replace("\n", " ") + "\n")
        f.flush()
        if "STOPPING=1" in m:
            break' "$tmp/notify.sock" "$tmp/notify.log" &
	npid=$!
	pids+=("$npid")
	sleep 0.3
	NOTIFY_SOCKET="$tmp/notify.sock" WATCHDOG_USEC=400000 "$G" --no-progress --state-dir "$tmp/n" \
		--set particles.count=256 --set run.measure=0 --set snapshots.every_collisions=0 \
		>/dev/null 2>"$tmp/n.err" &
	ndpid=$!
	pids+=("$ndpid")
	if wait_socket "$tmp/n/control.sock" "$ndpid"; then
		sleep 0.5
		"$C" --state-dir "$tmp/n" stop >/dev/null
		wait "$ndpid"
		wait "$npid"
		for m in READY=1 STATUS= WATCHDOG=1 STOPPING=1; do
			grep -q "^$m" "$tmp/notify.log" || fail "sd_notify: no $m (got: $(sort -u "$tmp/notify.log" | head -n 5))"
		done
		[ "$(head -n 1 "$tmp/notify.log")" = READY=1 ] && pass "sd_notify: READY=1 first, then STATUS, WATCHDOG=1, STOPPING=1 ($(grep -m1 '^STATUS=' "$tmp/notify.log"))" ||
			fail "sd_notify: first message is $(head -n 1 "$tmp/notify.log")"
	else
		fail "sd_notify daemon did not start: $(cat "$tmp/n.err")"
	fi
else
	echo "skip: granflowd is built without libsystemd (sd_notify compiled out)"
fi
echo "protocol part: ${SECONDS}s"

# ------------------------------------------------------------ exact continuation
# The same scene four times: once uninterrupted, then interrupted three ways.
scene=(--no-progress --set particles.count=512 --set run.equilibrate=300 --set run.measure=4700
	--set snapshots.every_collisions=20000 --set snapshots.keep=3 --set run.seed=2385)

"$G" "${scene[@]}" --state-dir "$tmp/ref" >"$tmp/ref.out" 2>"$tmp/ref.err"
rc=$?
ref=$(digest_of "$tmp/ref.out")
if [ "$rc" != 0 ] || [ -z "$ref" ]; then
	fail "uninterrupted run: exit $rc, digest '$ref': $(tail -n 3 "$tmp/ref.err")"
fi
dump_h5 "$tmp/ref/results.h5" >"$tmp/ref.dump"
echo "uninterrupted run: digest $ref, ${SECONDS}s"

# compare NAME DIR OUT: digest and results equal to the uninterrupted run
compare() {
	local d
	d=$(digest_of "$3")
	if [ "$d" != "$ref" ]; then
		fail "$1: digest $d differs from the uninterrupted run's $ref"
		return
	fi
	dump_h5 "$2/results.h5" >"$tmp/cmp.dump"
	if [ ! -s "$tmp/cmp.dump" ] || ! cmp -s "$tmp/ref.dump" "$tmp/cmp.dump"; then
		fail "$1: results.h5 differs: $(diff "$tmp/ref.dump" "$tmp/cmp.dump" | head -n 8)"
		return
	fi
	pass "$1: digest $d and results.h5 equal the uninterrupted run's"
}

# wait_collisions SOCK PID N: until the run has N collisions
wait_collisions() {
	local r
	for _ in $(seq 400); do
		r=$("$C" --socket "$1" status 2>/dev/null) &&
			[ "$(field "$r" collisions)" -ge "$3" ] && return 0
		kill -0 "$2" 2>/dev/null || return 1
		sleep 0.025
	done
	return 1
}

# (a) granflowctl stop mid-run, then --resume latest
"$G" "${scene[@]}" --state-dir "$tmp/a" >"$tmp/a1.out" 2>"$tmp/a1.err" &
apid=$!
pids+=("$apid")
if wait_collisions "$tmp/a/control.sock" "$apid" 900000; then
	r=$("$C" --state-dir "$tmp/a" stop)
	wait "$apid"
	rc=$?
	[ "$rc" = 0 ] || fail "(a) stop: exit $rc"
	# damage the newest (the stop's) snapshot: latest must skip it and resume
	# from the one before, still exactly
	newest=$(ls "$tmp/a/snapshots"/snap-*.h5 | tail -n 1)
	truncate -s 4000 "$newest"
	"$G" --no-progress --state-dir "$tmp/a" --resume latest >"$tmp/a2.out" 2>"$tmp/a2.err"
	rc=$?
	grep -q "skipping damaged snapshot $newest" "$tmp/a2.err" && pass "(a) the damaged newest snapshot is skipped and logged" ||
		fail "(a) no 'skipping damaged snapshot $newest' in: $(cat "$tmp/a2.err")"
	grep -q "resuming from $tmp/a/snapshots/snap-" "$tmp/a2.err" || fail "(a) did not resume: $(cat "$tmp/a2.err")"
	[ "$rc" = 0 ] && compare "(a) stop + resume" "$tmp/a" "$tmp/a2.out" || fail "(a) resume: exit $rc"
else
	fail "(a) the run did not reach 900000 collisions: $(tail -n 3 "$tmp/a1.err")"
fi

# (b) SIGTERM mid-run, then resume (scene file given too: same scene, so accepted)
"$G" "${scene[@]}" --state-dir "$tmp/b" >"$tmp/b1.out" 2>"$tmp/b1.err" &
bpid=$!
pids+=("$bpid")
if wait_collisions "$tmp/b/control.sock" "$bpid" 1300000; then
	kill -TERM "$bpid"
	wait "$bpid"
	rc=$?
	[ "$rc" = 0 ] && grep -q "stopped by SIGTERM" "$tmp/b1.err" && pass "(b) SIGTERM: exit 0" ||
		fail "(b) SIGTERM: exit $rc, $(tail -n 3 "$tmp/b1.err")"
	"$G" "${scene[@]}" --state-dir "$tmp/b" --resume latest >"$tmp/b2.out" 2>"$tmp/b2.err"
	rc=$?
	[ "$rc" = 0 ] && compare "(b) SIGTERM + resume" "$tmp/b" "$tmp/b2.out" ||
		fail "(b) resume: exit $rc, $(tail -n 3 "$tmp/b2.err")"
else
	fail "(b) the run did not reach 1300000 collisions: $(tail -n 3 "$tmp/b1.err")"
fi

# (c) kill -9 at random moments after snapshots exist, --resume latest each time
RANDOM=2385
kills=0
lives=0
rc=1
while [ "$lives" -lt 60 ]; do
	lives=$((lives + 1))
	"$G" --no-progress --state-dir "$tmp/c" --resume latest "${scene[@]:1}" >"$tmp/c.out" 2>>"$tmp/c.err" &
	cpid=$!
	pids+=("$cpid")
	if [ "$kills" -lt 12 ]; then
		# after the first snapshot exists, a random moment in 0.05 .. 0.35 s
		for _ in $(seq 200); do
			ls "$tmp/c/snapshots" 2>/dev/null | grep -q '^snap-.*\.h5$' && break
			sleep 0.02
		done
		sleep "0.$(printf %02d $((5 + RANDOM % 30)))"
		if kill -9 "$cpid" 2>/dev/null; then
			wait "$cpid" 2>/dev/null
			kills=$((kills + 1))
			continue
		fi
	fi
	wait "$cpid"
	rc=$?
	break
done
if [ "$kills" -lt 10 ]; then
	fail "(c) only $kills kill -9 before the run finished (need 10)"
elif [ "$rc" != 0 ]; then
	fail "(c) the last life exited $rc: $(tail -n 5 "$tmp/c.err")"
else
	compare "(c) $kills x kill -9 + resume latest" "$tmp/c" "$tmp/c.out"
fi
grep -c "resuming from" "$tmp/c.err" | sed 's/^/(c) resumed from a snapshot this many times: /'
grep -i "skip" "$tmp/c.err" | head -n 3
echo "continuation part: ${SECONDS}s"

# ------------------------------------------------------------ the unit
if command -v systemd-analyze >/dev/null; then
	mkdir -p "$tmp/unit"
	sed "s|^ExecStart=/[^ ]*granflowd|ExecStart=$G|" "$UNIT" >"$tmp/unit/granflowd@test.service"
	out=$(systemd-analyze verify "$tmp/unit/granflowd@test.service" 2>&1)
	rc=$?
	if [ "$rc" = 0 ] && [ -z "$out" ]; then
		pass "systemd-analyze verify granflowd@.service"
	else
		fail "systemd-analyze verify (exit $rc): $out"
	fi
	for k in Type=notify Restart=on-failure "--resume latest" StateDirectory= RuntimeDirectory= \
		TimeoutStopSec= WatchdogSec= "RestartPreventExitStatus=2" ProtectSystem=strict \
		User=granflow Group=granflow StateDirectoryMode=0750 RuntimeDirectoryMode=0750 \
		UMask=0027 --group-access; do
		grep -q -- "$k" "$UNIT" || fail "the unit lacks $k"
	done
else
	echo "skip: systemd-analyze is not installed (package systemd), the unit is not verified"
fi

echo "total ${SECONDS}s"
finish
