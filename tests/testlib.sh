# testlib.sh - helpers shared by the shell tests (source it after setting $tmp).
# shellcheck shell=bash
#
#   pass MSG / fail MSG   count and print one check ("ok: ..." / "FAIL: ...")
#   run CMD...            run CMD with no stdin; sets $rc, $out (stdout), $err (stderr)
#   jcheck DESC JSON EXPR the reply JSON parses as an object and the python
#                         expression EXPR over it (r; math imported) holds ($py or python3)

fails=0
passes=0
fail() { echo "FAIL: $*"; fails=$((fails + 1)); }
pass() { echo "ok: $*"; passes=$((passes + 1)); }

run() {
	"$@" >"$tmp/out" 2>"$tmp/err" </dev/null
	rc=$?
	out=$(cat "$tmp/out")
	err=$(cat "$tmp/err")
}

jcheck() {
	local o
	if o=$("${py:-python3}" -c '
import json, math, sys
r = json.loads(sys.argv[1])
assert isinstance(r, dict), "not an object"
sys.exit(0 if eval(sys.argv[2]) else 1)' "$2" "$3" 2>&1); then
		pass "$1"
	else
		fail "$1: reply $(printf %.300s "$2") fails $3 $o"
	fi
}
