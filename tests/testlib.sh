# testlib.sh - helpers shared by the shell tests (source it after setting $tmp).
# shellcheck shell=bash
#
#   pass MSG / fail MSG   count and print one check ("ok: ..." / "FAIL: ...")
#   run CMD...            run CMD with no stdin; sets $rc, $out (stdout), $err (stderr)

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
