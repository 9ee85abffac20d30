#!/bin/bash
# test-ctl.sh GRANFLOWD GRANFLOWCTL - granflowctl's command line (issue 11,
# items 5, 8 and 10): options after the command are options, not request
# words; a wrong flag is one line ending in "see 'granflowctl --help'";
# --version of both programs; "permission denied" (EACCES) told apart from
# "no granflowd listening" (ENOENT, ECONNREFUSED); --instance NAME names
# /run/granflow/NAME/control.sock; granflowd --group-access gives a 0660
# socket that a member of its group may use and others may not;
# `summary RESULTS.h5` prints every average of the file with matching digits
# and its unit, "too short" where the error is NaN, the file's stderr_status
# where that is not "ok", and
# refuses a snapshot or a non-HDF5 file.  Needs h5dump (hdf5-tools); the
# flagged-error cases need python3-h5py; the other-user cases need root
# (setpriv), else they are reported as skipped.
set -u

G=${1:?usage: test-ctl.sh GRANFLOWD GRANFLOWCTL}
C=${2:?usage: test-ctl.sh GRANFLOWD GRANFLOWCTL}
G=$(realpath "$G")
C=$(realpath "$C")
# shellcheck source=tests/testlib.sh
. "$(dirname "${BASH_SOURCE[0]}")/../testlib.sh"
make_tmp ctl
daemon=
at_exit() { [ -n "$daemon" ] && kill "$daemon" 2>/dev/null && wait "$daemon" 2>/dev/null; }
cd "$tmp" || exit 1


# expect_usage DESC ARGS...: exit 2, one stderr line ending in the --help pointer, no stdout
expect_usage() {
	local desc=$1
	shift
	run "$C" "$@"
	if [ "$rc" -ne 2 ]; then
		fail "$desc: expected exit 2, got $rc (stderr: $err)"
	elif [ "$(wc -l <"$tmp/err")" -ne 1 ]; then
		fail "$desc: expected one line on stderr, got: $err"
	elif [[ $err != *"see 'granflowctl --help'" ]]; then
		fail "$desc: the line does not end in see 'granflowctl --help': $err"
	elif [ -n "$out" ]; then
		fail "$desc: printed on stdout: $out"
	else
		pass "$desc: $err"
	fi
}

# --version of both programs
for p in "$G" "$C"; do
	run "$p" --version
	name=$(basename "$p")
	if [ "$rc" -eq 0 ] && [[ $out =~ ^$name\ [0-9]+\.[0-9]+\.[0-9]+ ]]; then
		pass "$name --version: $out"
	else
		fail "$name --version: exit $rc, '$out'"
	fi
done

# wrong flags: one line each
expect_usage "unknown long option" --bogus status
expect_usage "unknown short option" -q status
expect_usage "unknown option after the command" status --bogus
expect_usage "missing option argument" status --timeout
expect_usage "bad --timeout" --timeout 0 status
expect_usage "no command" --human
expect_usage "bad --instance" --instance ../etc status
expect_usage "two socket choices" --instance a --state-dir b status
run "$G" --bogus
if [ "$rc" -eq 2 ] && [ "$(wc -l <"$tmp/err")" -eq 1 ] && [[ $err == *"see 'granflowd --help'" ]]; then
	pass "granflowd --bogus: $err"
else
	fail "granflowd --bogus: exit $rc, stderr: $err"
fi

# nothing listening: ENOENT and ECONNREFUSED say so, exit 3
run "$C" --state-dir "$tmp/none" status
if [ "$rc" -eq 3 ] && [[ $err == *"no granflowd listening on $tmp/none/control.sock (no such file)"* ]]; then
	pass "no socket file: $err"
else
	fail "no socket file: exit $rc, stderr: $err"
fi
run "$C" --instance gf-test-nonexistent status
if [ "$rc" -eq 3 ] && [[ $err == *"/run/granflow/gf-test-nonexistent/control.sock"* ]]; then
	pass "--instance NAME names /run/granflow/NAME/control.sock"
else
	fail "--instance: exit $rc, stderr: $err"
fi
mkdir -p "$tmp/stale"
python3 -c 'import socket, sys; s = socket.socket(socket.AF_UNIX); s.bind(sys.argv[1])' "$tmp/stale/control.sock" 2>/dev/null
if [ -S "$tmp/stale/control.sock" ]; then
	run "$C" --state-dir "$tmp/stale" status
	if [ "$rc" -eq 3 ] && [[ $err == *"(connection refused)"* ]]; then
		pass "a socket nobody listens on: $err"
	else
		fail "stale socket: exit $rc, stderr: $err"
	fi
fi

# a short finished run for summary, and an open-ended one to talk to
run "$G" --no-progress --state-dir "$tmp/done" --set particles.count=256 \
	--set run.equilibrate=50 --set run.measure=400
[ "$rc" -eq 0 ] || fail "short run exited $rc: $err"

"$G" --no-progress --group-access --state-dir "$tmp/live" --set particles.count=256 \
	--set run.measure=0 --set snapshots.every_collisions=0 >"$tmp/live.out" 2>"$tmp/live.err" &
daemon=$!
for _ in $(seq 100); do
	[ -S "$tmp/live/control.sock" ] && "$C" --state-dir "$tmp/live" status >/dev/null 2>&1 && break
	sleep 0.1
done

# options after the command
run "$C" status --state-dir "$tmp/live" --human
if [ "$rc" -eq 0 ] && grep -q '^phase: ' "$tmp/out" && grep -q '^protocol: ' "$tmp/out"; then
	pass "status --state-dir DIR --human: options after the command, readable output"
else
	fail "status --human after the command: exit $rc, out: $out, err: $err"
fi
run "$C" --state-dir "$tmp/live" series T limit=2 --human
if [ "$rc" -eq 0 ] && [ "$(grep -vc '^#' "$tmp/out")" -eq 2 ]; then
	pass "series T limit=2 --human: two rows"
else
	fail "series T limit=2 --human: exit $rc, out: $out, err: $err"
fi
run "$C" --state-dir "$tmp/live" -- get T --human
if [ "$rc" -eq 1 ] && [[ $out$err == *error* ]]; then
	pass "after '--', --human is a request word (the daemon refuses 'get T --human')"
else
	fail "'-- get T --human': expected the daemon's error (exit 1), got $rc: $out $err"
fi

# the socket with --group-access, and clients of other users
mode=$(stat -c %a "$tmp/live/control.sock" 2>/dev/null)
if [ "$mode" = 660 ]; then
	pass "--group-access: socket mode 0660"
else
	fail "--group-access: socket mode $mode, expected 660"
fi
if [ "$(id -u)" -eq 0 ] && command -v setpriv >/dev/null; then
	chmod 755 "$tmp" "$tmp/live"
	gid=$(id -g)
	as_other() { setpriv --reuid=65534 --regid=65534 "$@"; }
	run as_other --groups="$gid" "$C" --state-dir "$tmp/live" get T
	if [ "$rc" -eq 0 ] && [[ $out == *'"name":"T"'* ]]; then
		pass "another user in granflowd's group (supplementary) is answered"
	else
		fail "group member: exit $rc, $out $err"
	fi
	run as_other --clear-groups "$C" --state-dir "$tmp/live" get T
	if [ "$rc" -eq 3 ] && [[ $err == *"permission denied on $tmp/live/control.sock"* ]] &&
		[[ $err != *"no granflowd listening"* ]]; then
		pass "another user outside the group: permission denied ($err)"
	else
		fail "non-member: exit $rc, stderr: $err"
	fi
	chmod 700 "$tmp/live"
	run as_other --groups="$gid" "$C" --state-dir "$tmp/live" get T
	if [ "$rc" -eq 3 ] && [[ $err == *"permission denied"* ]]; then
		pass "a directory closed to the user: permission denied"
	else
		fail "closed directory: exit $rc, stderr: $err"
	fi
	chmod 755 "$tmp/live"
else
	echo "skip: not root (or no setpriv): the other-user cases need a second uid"
fi
"$C" --state-dir "$tmp/live" stop >/dev/null 2>&1
wait "$daemon"
daemon=

# summary of a results file
R=$tmp/done/results.h5
run "$C" summary "$R"
if [ "$rc" -ne 0 ]; then
	fail "summary exited $rc: $err"
else
	ok=1
	for k in T gamma_cal p mu N1 N1_k N1_c theta_av; do
		line=$(grep -E "^  $k " "$tmp/out")
		mean=$(h5dump -m %.17g -a "/averages/$k/mean" "$R" | sed -n 's/^ *(0): //p')
		se=$(h5dump -m %.17g -a "/averages/$k/stderr" "$R" | sed -n 's/^ *(0): //p')
		# the error to 2 significant digits, the mean to the same decimal place
		want=$(python3 - "$mean" "$se" <<-'EOF'
			import math, sys
			m, s = float(sys.argv[1]), float(sys.argv[2])
			place = math.floor(math.log10(s)) - 1
			if round(s / 10 ** place) >= 100:
			    place += 1
			d = max(0, -place)
			print("%.*f ± %.*f" % (d, m, d, s))
		EOF
		)
		if [[ $line != *"$want"* ]]; then
			fail "summary: $k: expected '$want' (mean $mean, stderr $se), got '$line'"
			ok=0
		fi
	done
	grep -qE '^  T .*sigma\^2 gamma\^2' "$tmp/out" || { fail "summary: no unit for T"; ok=0; }
	grep -qE '^  theta_av .*degree' "$tmp/out" || { fail "summary: no unit for theta_av"; ok=0; }
	grep -q '^stationary: ' "$tmp/out" || { fail "summary: no stationary line"; ok=0; }
	grep -q 'phase done' "$tmp/out" || { fail "summary: no phase"; ok=0; }
	grep -q 'drift z' "$tmp/out" || { fail "summary: no drift column"; ok=0; }
	[ "$ok" = 1 ] && pass "summary: mean ± error with matching digits, units, drift, phase"
fi
run "$C" --state-dir "$tmp/done" summary
[ "$rc" -eq 0 ] && grep -q '^  N1 ' "$tmp/out" && pass "summary with --state-dir reads DIR/results.h5" ||
	fail "summary --state-dir: exit $rc, $err"

snap=$(ls "$tmp/done/snapshots/"snap-*.h5 | tail -n 1)
run "$C" summary "$snap"
if [ "$rc" -eq 1 ] && [[ $err == *"it is a snapshot"* ]]; then
	pass "summary of a snapshot: $err"
else
	fail "summary of a snapshot: exit $rc, stderr: $err"
fi
echo "not hdf5" >"$tmp/text.h5"
run "$C" summary "$tmp/text.h5"
[ "$rc" -eq 1 ] && [[ $err == *"not an HDF5 file"* ]] && pass "summary of a text file: $err" ||
	fail "summary of a text file: exit $rc, stderr: $err"
run "$C" summary "$tmp/missing.h5"
[ "$rc" -eq 1 ] && [[ $err == *"No such file"* ]] && pass "summary of a missing file: $err" ||
	fail "summary of a missing file: exit $rc, stderr: $err"
expect_usage "summary with two files" summary "$R" "$R"

# NaN and flagged errors, effective samples and a unit attribute of the file's own
if /usr/bin/python3 -c 'import h5py' 2>/dev/null; then
	cp "$R" "$tmp/flagged.h5"
	/usr/bin/python3 - "$tmp/flagged.h5" <<-'EOF'
		import sys, h5py, numpy as np
		with h5py.File(sys.argv[1], "a") as f:
		    a = f["averages"]
		    a["T"].attrs["stderr"] = np.nan
		    a["N1"].attrs["stderr_status"] = np.bytes_(b"too short")
		    a["N1_k"].attrs["stderr_status"] = np.bytes_(b"too few blocks")
		    # trusted errors print as numbers (the run itself may be too short)
		    for k in ("N1_c", "gamma_cal"):
		        a[k].attrs["stderr_status"] = np.bytes_(b"ok")
		        a[k].attrs["stderr"] = 0.00123
		    a["p"].attrs["n_eff"] = 321.0
		    a["mu"].attrs["unit"] = "rho_p sigma^2 gamma (from the file)"
	EOF
	run "$C" summary "$tmp/flagged.h5"
	if [ "$rc" -eq 0 ] && grep -qE '^  T +[-0-9.e+]+ ± too short' "$tmp/out" &&
		grep -qE '^  N1 +[-0-9.e+]+ ± too short' "$tmp/out" &&
		grep -qE '^  N1_k +[-0-9.e+]+ ± too few blocks' "$tmp/out" &&
		grep -qE '^  N1_c +[-0-9.]+ ± [0-9.]+ ' "$tmp/out" &&
		grep -qE '^  p .* 321 ' "$tmp/out" && grep -q 'n_eff' "$tmp/out" &&
		grep -qE '^  mu .*\(from the file\)' "$tmp/out" &&
		! grep -qE '^  gamma_cal .*too short' "$tmp/out"; then
		pass "summary: a NaN error prints 'too short', a stderr_status other than ok in its place; n_eff and the file's unit shown"
	else
		fail "summary of flagged errors: exit $rc: $out $err"
	fi
else
	echo "skip: /usr/bin/python3 without h5py: flagged-error cases not run"
fi

finish
