#!/bin/bash
# test-install.sh BUILD_DIR VERSION - `meson install` into a temporary DESTDIR
# installs every program (granflowd, granflowctl, granflow-sweep with its
# package, granflow-plot), the unit, the sysusers file, the scenes, the sweep
# files and the man pages; each installed program answers --version with
# the project's VERSION, and the installed granflow-sweep runs from its
# installed package (not from the source tree).
set -u
B=${1:?usage: test-install.sh BUILD_DIR VERSION}
V=${2:?usage: test-install.sh BUILD_DIR VERSION}
# shellcheck source=tests/testlib.sh
. "$(dirname "${BASH_SOURCE[0]}")/../testlib.sh"
make_tmp install

if ! meson install -C "$B" --destdir "$tmp/root" --no-rebuild --quiet >"$tmp/log" 2>&1; then
	fail "meson install failed: $(tail -n 5 "$tmp/log")"
	echo "$passes passed, $fails failed"
	exit 1
fi
prefix=$(meson introspect "$B" --buildoptions | /usr/bin/python3 -c \
	'import json, sys; print(next(o["value"] for o in json.load(sys.stdin) if o["name"] == "prefix"))')
root=$tmp/root$prefix
for f in bin/granflowd bin/granflowctl bin/granflow-sweep bin/granflow-plot \
	lib/systemd/system/granflowd@.service lib/sysusers.d/granflow.conf \
	share/granflow/python/granflow_sweep/cli.py; do
	[ -e "$root/$f" ] && pass "installed $prefix/$f" || fail "not installed: $prefix/$f"
done
for m in man1/granflowd.1 man1/granflowctl.1 man1/granflow-sweep.1 man1/granflow-plot.1 \
	man5/granflow-scene.5; do
	page=$(find "$tmp/root" -path "*/man/$m" | head -n 1)
	if [ -n "$page" ] && grep -q '^\.TH' "$page"; then
		pass "man page $m"
	else
		fail "man page $m not installed (or not a man page)"
	fi
done
for d in scenes sweeps; do
	n=$(find "$tmp/root" -path "*/granflow/$d/*.yaml" | wc -l)
	[ "$n" -gt 0 ] && pass "$n files in granflow/$d" || fail "no granflow/$d/*.yaml installed"
done
grep -q '^u granflow ' "$root/lib/sysusers.d/granflow.conf" && pass "sysusers: user and group granflow" ||
	fail "the sysusers file does not create granflow"

for p in granflowd granflowctl granflow-sweep granflow-plot; do
	out=$(cd "$tmp" && "$root/bin/$p" --version 2>&1)
	if [[ $out == "$p $V"* ]]; then
		pass "$p --version: $out"
	else
		fail "$p --version: '$out', expected '$p $V'"
	fi
done
# the installed granflow-sweep imports its installed package
out=$(cd "$tmp" && "$root/bin/granflow-sweep" status "$tmp/nowhere" 2>&1)
if [[ $out == *"not a sweep directory"* ]]; then
	pass "installed granflow-sweep runs from $prefix/share/granflow/python"
else
	fail "installed granflow-sweep: $out"
fi
finish
