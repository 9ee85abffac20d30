# testlib.sh - helpers shared by the shell tests (source it first, then make_tmp NAME).
# shellcheck shell=bash
#
#   make_tmp NAME         $tmp := a new directory ${TMPDIR:-/tmp}/granflow-NAME.XXXXXX,
#                         removed at exit (KEEP=1 keeps it and says where); at exit,
#                         before that, every pid in $pids is killed (kill -9) and the
#                         test's own at_exit function runs if it defines one
#   finish                print "N passed, N failed"; the status is 0 if none failed
#   pass MSG / fail MSG   count and print one check ("ok: ..." / "FAIL: ...")
#   run CMD...            run CMD with no stdin; sets $rc, $out (stdout), $err (stderr)
#   dump_h5 FILE          every dataset and attribute of FILE at full precision,
#                         wall-clock objects, the run id and cpu_seconds left out (to compare runs);
#                         external files (the series store's) found beside FILE
#   digest_of OUT         the last "  digest 0x..." of granflowd's stdout OUT
#   same_as_ref NAME DIR OUT  pass if OUT's digest is $ref and DIR/results.h5,
#                         DIR/series.h5 dump as $tmp/ref.results, $tmp/ref.store
#   field JSON KEY        print member KEY of the JSON object ($py or python3)
#   jcheck DESC JSON EXPR the reply JSON parses as an object and the python
#                         expression EXPR over it (r; math imported) holds ($py or python3)

fails=0
passes=0
pids=()
fail() { echo "FAIL: $*"; fails=$((fails + 1)); }
pass() { echo "ok: $*"; passes=$((passes + 1)); }
finish() { echo "$passes passed, $fails failed"; [ "$fails" -eq 0 ]; }

testlib_exit() {
	local p
	for p in "${pids[@]}"; do kill -9 "$p" 2>/dev/null; done
	if declare -F at_exit >/dev/null; then at_exit; fi
	[ -n "${tmp:-}" ] || return 0
	if [ "${KEEP:-0}" = 1 ]; then echo "kept $tmp"; else rm -rf "$tmp"; fi
}

make_tmp() {
	tmp=$(mktemp -d "${TMPDIR:-/tmp}/granflow-$1.XXXXXX") || { echo "FAIL: mktemp -d failed"; exit 1; }
	trap testlib_exit EXIT
}

run() {
	"$@" >"$tmp/out" 2>"$tmp/err" </dev/null
	rc=$?
	out=$(cat "$tmp/out")
	err=$(cat "$tmp/err")
}

dump_h5() {
	HDF5_EXTFILE_PREFIX='${ORIGIN}' h5dump -m %.17g "$1" | sed 1d | awk '
		skip == 0 && /(DATASET|ATTRIBUTE|GROUP) "([^"]*wall[^"]*|run_id|cpu_seconds[a-z_]*)"/ { skip = 1; depth = 0 }
		skip == 1 { depth += gsub(/{/, "{"); depth -= gsub(/}/, "}"); if (depth <= 0) skip = 0; next }
		{ print }'
}

digest_of() { sed -n 's/^  digest \(0x[0-9a-f]*\)$/\1/p' "$1" | tail -n 1; }

same_as_ref() {
	local d
	d=$(digest_of "$3")
	[ "$d" = "$ref" ] || { fail "$1: digest '$d' differs from $ref: $(tail -n 2 "$2.err" 2>/dev/null)"; return; }
	dump_h5 "$2/results.h5" >"$tmp/cmp.results"
	cmp -s "$tmp/ref.results" "$tmp/cmp.results" ||
		{ fail "$1: results.h5 differs: $(diff "$tmp/ref.results" "$tmp/cmp.results" | head -n 6)"; return; }
	dump_h5 "$2/series.h5" >"$tmp/cmp.store"
	cmp -s "$tmp/ref.store" "$tmp/cmp.store" ||
		{ fail "$1: series.h5 differs: $(diff "$tmp/ref.store" "$tmp/cmp.store" | head -n 6)"; return; }
	pass "$1: digest $d, results.h5 and series.h5 equal the uninterrupted run's"
}

field() { "${py:-python3}" -c 'import json,sys; print(json.loads(sys.argv[1])[sys.argv[2]])' "$1" "$2"; }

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
