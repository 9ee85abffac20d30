#!/bin/bash
# test-crystal-map.sh GRANFLOWD GRANFLOW_SWEEP CRYSTAL-MAP-QUICK.yaml - the quick
# crystallization map (etc/granflow/sweeps/crystal-map-quick.yaml: N = 256,
# nu in {0.75, 0.8} x e in {0.7, 0.9}, 3 seeds, to t = 200 or until the crystal
# has held 10) through the local pool, then, recounted by brute force from each
# point's results.h5 (not through the package's table code):
#  - crystal_map.csv's counts, fractions, onsets and orientations per cell
#    equal the ones recounted from /observables/crystal and /averages@stop_reason;
#  - the early stop fired exactly where a crystal held: for every point the
#    crystal-state series (/observables/crystal_state, every sample) is scanned
#    for episodes (crystal samples at most 1 strain unit apart); a point stopped
#    with stop_reason "crystal" ends at the first sample whose episode has held
#    >= 10, before t = 200, with @onset that episode's first sample; every other
#    point has no such sample and ran to t >= 200 (stop_reason until_time);
#  - the map has both outcomes (a crystal stop and a run to t = 200), and
#    figures writes crystal_map.png (800 x 600) with its CSV;
#  - one point of each outcome, run again with snapshots and resumed from one
#    before its end, ends with the same digest at the same time for the same
#    reason.
set -u
G=${1:?usage: test-crystal-map.sh GRANFLOWD GRANFLOW_SWEEP CRYSTAL-MAP-QUICK.yaml}
SW=${2:?usage}
MAP=${3:?usage}
G=$(realpath "$G"); SW=$(realpath "$SW"); MAP=$(realpath "$MAP")
py=$(PATH=/usr/bin:/bin command -v python3)
# shellcheck source=tests/testlib.sh
. "$(dirname "${BASH_SOURCE[0]}")/../testlib.sh"
make_tmp cmap
cd "$tmp" || exit 1

"$SW" run "$MAP" --out "$tmp/m" --jobs 1 --granflowd "$G" > run.out 2>&1
rc=$?
if [ $rc -ne 0 ]; then
	echo "FAIL: granflow-sweep run exit $rc"
	cat run.out
	exit 1
fi
echo "ok: the quick map ran (exit 0)"

# a resumed run stops where the uninterrupted one does: one point stopped by the
# crystal rule and one run to run.until_time, run again with snapshots, resumed
# from a snapshot before the end: the same digest and the same end
resumes=0
for pt in nu0.800-e0.900-seed3 nu0.750-e0.700-seed1; do
	sc="$tmp/m/points/$pt/scene.yaml"
	"$G" "$sc" --no-progress --state-dir "$tmp/r-$pt" --set snapshots.every_collisions=100000 \
		--set snapshots.keep=1000 > "full-$pt" 2>&1 || { echo "FAIL: $pt with snapshots"; exit 1; }
	mid=$(ls "$tmp/r-$pt"/snapshots/snap-*.h5 | sed -n 2p)
	"$G" --no-progress --state-dir "$tmp/s-$pt" --resume "$mid" > "res-$pt" 2>&1 ||
		{ echo "FAIL: $pt resumed from $mid"; cat "res-$pt"; exit 1; }
	a=$(grep -E "digest|ended at" "full-$pt"); b=$(grep -E "digest|ended at" "res-$pt")
	c=$(grep -E "digest|ended at" "$tmp/m/points/$pt/granflowd.out")
	if [ -z "$a" ] || [ "$a" != "$b" ] || [ "$a" != "$c" ] || ! grep -q "resumed at" "res-$pt"; then
		echo "FAIL: $pt: the sweep's, the uninterrupted and the resumed runs differ:"
		echo "$c"; echo "$a"; echo "$b"
		exit 1
	fi
	echo "ok: $pt resumed from $(basename "$mid"): $(echo "$b" | tr '\n' ' ')"
	resumes=$((resumes + 1))
done

"$py" - "$tmp/m" "$MAP" <<'EOP'
import csv, glob, math, os, struct, sys
import h5py, yaml

out, mapfile = sys.argv[1], sys.argv[2]
spec = yaml.safe_load(open(mapfile))["set"]
UNTIL, HOLD, GAP = float(spec["run.until_time"]), float(spec["run.stop_after_crystal"]), 1.0
fails = []

def s(x):
    return x.decode() if isinstance(x, bytes) else str(x)

def scan(times, states):
    """Brute force over the series: (the first sample where an episode has held >= HOLD
    or None, the onset of the episode open at the last sample or nan)."""
    onset, last, fired = float("nan"), float("nan"), None
    for t, v in zip(times, states):
        if v == 2:
            if not (t - last <= GAP):
                onset = t
            last = t
            if fired is None and t - onset >= HOLD:
                fired = (t, onset)
        elif not (t - last <= GAP):
            onset = float("nan")
    return fired, onset

cells = {}
n_stop = n_until = 0
for pdir in sorted(glob.glob(os.path.join(out, "points", "*"))):
    name = os.path.basename(pdir)
    with h5py.File(os.path.join(pdir, "results.h5"), "r") as f:
        c = f["observables/crystal"].attrs
        reason = s(f["averages"].attrs["stop_reason"])
        t_end = float(f["parameters"].attrs["time"])
        nu = float(f["parameters"].attrs["area_fraction"])
        e = float(f["parameters"].attrs["restitution"])
        times = f["observables/crystal_state/time"][:]
        states = f["observables/crystal_state/value"][:]
        state, onset, orient = s(c["state"]), float(c["onset"]), float(c["orientation"])
    seed = name.rsplit("seed", 1)[1]
    fired, open_onset = scan(times, states)
    if reason == "crystal":
        n_stop += 1
        if fired is None:
            fails.append("%s: stopped by the crystal rule but no episode held %g" % (name, HOLD))
        elif not (abs(fired[0] - times[-1]) < 1e-12 and abs(fired[0] - t_end) < 1e-9
                  and abs(fired[1] - onset) < 1e-12 and t_end < UNTIL):
            fails.append("%s: stop at t = %r (onset %r), the series says the first held "
                         "sample is t = %r (onset %r)" % (name, t_end, onset, fired[0], fired[1]))
        if state != "crystal" or not (-30 < orient <= 30):
            fails.append("%s: stopped on a crystal but state %s, orientation %r"
                         % (name, state, orient))
    else:
        n_until += 1
        if fired is not None:
            fails.append("%s: an episode held %g at t = %r but the run went on (%s)"
                         % (name, HOLD, fired[0], reason))
        if reason != "until_time" or t_end < UNTIL:
            fails.append("%s: ended at t = %r by %s, not run.until_time = %g"
                         % (name, t_end, reason, UNTIL))
    if not (math.isnan(onset) and math.isnan(open_onset) or abs(onset - open_onset) < 1e-12):
        fails.append("%s: @onset %r, the series' open episode began at %r" % (name, onset, open_onset))
    cry = math.isfinite(onset) and (reason == "crystal" or state == "crystal")
    cell = cells.setdefault((round(nu, 9), round(e, 9)), {"done": 0, "cry": 0, "held": 0,
                                                          "onsets": [], "orient": []})
    cell["done"] += 1
    cell["cry"] += cry
    cell["held"] += reason == "crystal"
    if cry:
        cell["onsets"].append((seed, onset))
        cell["orient"].append((seed, orient))

rows = list(csv.DictReader(open(os.path.join(out, "crystal_map.csv"))))
if len(rows) != len(cells) or len(rows) != 4:
    fails.append("crystal_map.csv has %d rows, the points %d cells (4 expected)"
                 % (len(rows), len(cells)))
for r in rows:
    k = (round(float(r["nu"]), 9), round(float(r["e"]), 9))
    b = cells.get(k)
    if b is None:
        fails.append("crystal_map.csv cell %r has no points" % (k,))
        continue
    frac = b["cry"] / b["done"]
    got = (int(r["done"]), int(r["crystallized"]), int(r["held"]), float(r["fraction"]))
    if got != (b["done"], b["cry"], b["held"], frac):
        fails.append("cell %r: table says done, crystallized, held, fraction = %r, the "
                     "results.h5 files %r" % (k, got, (b["done"], b["cry"], b["held"], frac)))
    ons = [(x.split(":")[0], float(x.split(":")[1])) for x in r["onsets"].split()]
    if [a for a, _ in ons] != [a for a, _ in b["onsets"]] or any(
            abs(x - y) > 1e-3 * max(1, abs(y)) for (_, x), (_, y) in zip(ons, b["onsets"])):
        fails.append("cell %r: onsets %r, results.h5 %r" % (k, r["onsets"], b["onsets"]))
    if b["onsets"]:
        m = sum(y for _, y in b["onsets"]) / len(b["onsets"])
        if abs(float(r["onset_mean"]) - m) > 1e-9 * max(1, m):
            fails.append("cell %r: onset_mean %s, recounted %r" % (k, r["onset_mean"], m))
    ors = [float(x.split(":")[1]) for x in r["orientations"].split()]
    if len(ors) != len(b["orient"]) or any(abs(x - y) > 1e-3 * max(1, abs(y))
                                           for x, (_, y) in zip(ors, b["orient"])):
        fails.append("cell %r: orientations %r, results.h5 %r" % (k, r["orientations"], b["orient"]))
    print("cell nu = %g, e = %g: %d/%d crystallized (%d held), onsets %s"
          % (k[0], k[1], b["cry"], b["done"], b["held"], r["onsets"] or "-"))
if n_stop == 0 or n_until == 0:
    fails.append("the quick map should have both outcomes: %d crystal stops, %d runs to t = %g"
                 % (n_stop, n_until, UNTIL))

png = os.path.join(out, "figures", "crystal_map.png")
if not os.path.exists(png) or not os.path.exists(os.path.join(out, "figures", "crystal_map.csv")):
    fails.append("figures/crystal_map.png or .csv missing")
else:
    head = open(png, "rb").read(24)
    w, h = struct.unpack(">II", head[16:24])
    if head[:8] != b"\x89PNG\r\n\x1a\n" or (w, h) != (800, 600):
        fails.append("crystal_map.png is not an 800 x 600 PNG (%r x %r)" % (w, h))
for x in fails:
    print("FAIL:", x)
print("ok: %d crystal stops, %d runs to t = %g checked against their series" % (n_stop, n_until, UNTIL)
      if not fails else "%d failure(s)" % len(fails))
sys.exit(1 if fails else 0)
EOP
