"""crystal_map: which cells of a sweep crystallize (issue 12 item 3, docs/crystal.md).

A cell is one (N, t_c, nu, e); its points are the seeds (replicas) run there.
Per point the table reads results.h5 (collect, table.read_point):
/observables/crystal @state, @onset, @orientation, ..., /averages @stop_reason
and /parameters @time (the end).  A seed *crystallizes* when its run was
stopped by run.stop_after_crystal (the crystal held that long since its onset;
stop_reason "crystal"), or when it ran to its end (run.until_time) with the
last sample crystal inside an open crystal episode (@state crystal, @onset
finite): a crystal sustained at the end that had not yet held so long.  A run
whose last sample reads ordering inside an open episode (a band that dropped
out for less than GF_CRYSTAL_GAP = 1 strain unit, or one that appeared only
just before the end) is not counted; its onset is listed under `open`.

Columns of crystal_map.csv (one row per cell, sorted by N, t_c, nu, e):

    N, tc_time, nu, e     the cell
    seeds                 points of the cell
    done                  of which finished (phase done)
    crystallized          done seeds that crystallize (above)
    fraction              crystallized / done (nan while none is done)
    held                  of which stopped by run.stop_after_crystal
    fraction_held         held / done
    open                  done seeds not counted whose run ended inside an open
                          episode, "seed:onset"
    onset_mean, onset_sd  mean and sample sd (ddof 1; nan below 2) of the onsets
                          of the crystallized seeds, strain units
    onsets                those onsets, by seed ("seed:onset", space separated)
    orientations          their lattice orientations at the end, degrees in
                          (-30, 30] ("seed:angle"; "nan" where the last sample
                          read ordering inside an open episode)
    held_for              t_end - onset of the crystallized seeds ("seed:duration")
    t_end                 the end times of the done seeds ("seed:t")
    fraction_min          the smallest crystalline fraction of each done seed before its
                          onset (whole run if none), "seed:f": whether the run started from
                          (or melted into) a fluid (at nu = 0.8 a sheared fluid reads
                          0.3-0.5, the dense fluid start 0.40, the lattice 0.87); a crystal
                          whose seed never went below ~0.75 is a start that never melted,
                          not one that formed from the fluid
    cpu_seconds_mean      mean granflowd CPU seconds (user + system) per done seed
    wall_seconds_mean     mean wall seconds per done seed
"""

import math
import os

import numpy as np

# results.h5 /observables/crystal attributes copied into table.csv as crystal_<name>
ATTRS = ("state", "onset", "since", "time", "orientation", "band_area_fraction",
         "plug_velocity", "fraction", "psi6", "centre", "width")
# extra per-point columns of a sweep with the crystal observable (table.csv)
POINT_COLS = (["tc_time", "time", "stop_reason", "cpu_seconds"] + ["crystal_" + a for a in ATTRS]
              + ["crystal_fraction_min"])

COLS = ["N", "tc_time", "nu", "e", "seeds", "done", "crystallized", "fraction", "held",
        "fraction_held", "open", "onset_mean", "onset_sd", "onsets", "orientations", "held_for",
        "t_end", "fraction_min",
        "cpu_seconds_mean", "wall_seconds_mean"]


def _f(x):
    try:
        return float(x)
    except (TypeError, ValueError):
        return float("nan")


def fraction_min(times, values, onset):
    """The smallest crystalline fraction (the crystalline_fraction series) before ONSET, or
    over the whole run when ONSET is not finite: whether the lattice start melted (at
    nu = 0.8 a sheared fluid reads about 0.5-0.6, the lattice 0.87)."""
    t = np.asarray(times, dtype=float)
    v = np.asarray(values, dtype=float)
    on = _f(onset)
    if math.isfinite(on) and np.any(t < on):
        v = v[t < on]
    v = v[np.isfinite(v)]
    return float(v.min()) if len(v) else float("nan")


def has_crystal(rows):
    """True if some point has the crystal status (or a pending one will: tc_time is read
    for points whose scene lists the crystal observable)."""
    return any(str(r.get("crystal_state", "")) not in ("", "nan") or "tc_time" in r
               for r in rows)


def crystallized(row):
    """True if the point's run crystallized: held (stop_reason crystal) or crystal at its end."""
    return (row.get("phase") == "done" and math.isfinite(_f(row.get("crystal_onset"))) and
            (row.get("stop_reason") == "crystal" or row.get("crystal_state") == "crystal"))


def _key(r):
    """(N, t_c, nu, e) of a row; -1 for a value that is missing (so that such rows group)."""
    def num(x, nd):
        v = _f(x)
        return round(v, nd) if math.isfinite(v) else -1.0
    return (int(num(r.get("N"), 0)), num(r.get("tc_time"), 12), num(r.get("nu"), 9),
            num(r.get("e"), 9))


def _seed(r):
    s = r.get("seed", r.get("run.seed", ""))
    return str(s)


def _g(v):
    return "nan" if not math.isfinite(v) else "%.4g" % v


def cells(rows):
    """The crystal map: a list of dicts with the COLS keys, sorted by (N, t_c, nu, e)."""
    groups = {}
    for r in rows:
        groups.setdefault(_key(r), []).append(r)
    out = []
    for key in sorted(groups):
        rs = groups[key]
        done = [r for r in rs if r.get("phase") == "done"]
        cry = [r for r in done if crystallized(r)]
        held = [r for r in done if r.get("stop_reason") == "crystal"]
        onsets = [_f(r.get("crystal_onset")) for r in cry]
        n = len(done)
        c = {"N": key[0], "tc_time": key[1], "nu": key[2], "e": key[3], "seeds": len(rs),
             "done": n, "crystallized": len(cry), "held": len(held),
             "fraction": len(cry) / n if n else float("nan"),
             "fraction_held": len(held) / n if n else float("nan"),
             "onset_mean": float(np.mean(onsets)) if onsets else float("nan"),
             "onset_sd": float(np.std(onsets, ddof=1)) if len(onsets) >= 2 else float("nan"),
             "onsets": " ".join("%s:%s" % (_seed(r), _g(_f(r.get("crystal_onset")))) for r in cry),
             "orientations": " ".join("%s:%s" % (_seed(r), _g(_f(r.get("crystal_orientation"))))
                                      for r in cry),
             "open": " ".join("%s:%s" % (_seed(r), _g(_f(r.get("crystal_onset"))))
                              for r in done if not crystallized(r)
                              and math.isfinite(_f(r.get("crystal_onset")))),
             "held_for": " ".join("%s:%s" % (_seed(r), _g(_f(r.get("time")) -
                                                           _f(r.get("crystal_onset"))))
                                  for r in cry),
             "fraction_min": " ".join("%s:%s" % (_seed(r), _g(_f(r.get("crystal_fraction_min"))))
                                      for r in done),
             "t_end": " ".join("%s:%s" % (_seed(r), _g(_f(r.get("time")))) for r in done)}
        cpu = [_f(r.get("cpu_seconds")) for r in done]
        cpu = [x for x in cpu if math.isfinite(x) and x > 0]
        wall = [x for x in (_f(r.get("wall_seconds")) for r in done) if math.isfinite(x)]
        c["cpu_seconds_mean"] = float(np.mean(cpu)) if cpu else float("nan")
        c["wall_seconds_mean"] = float(np.mean(wall)) if wall else float("nan")
        out.append(c)
    return out


def write_table(path, cs):
    from . import table
    table.write_csv(path, COLS, cs)


def figure(rows, out):
    """figures/crystal_map.png (+ crystal_map.csv): one panel per (N, t_c), nu down, e
    across; the colour is the fraction of done seeds that crystallize, the text the
    count, the mean onset and the orientations.  None if no point has the crystal status."""
    if not has_crystal(rows):
        return None
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from . import figures

    cs = cells(rows)
    write_table(os.path.join(out, "crystal_map.csv"), cs)
    panels = sorted({(c["N"], c["tc_time"]) for c in cs})
    nus = sorted({c["nu"] for c in cs}, reverse=True)
    es = sorted({c["e"] for c in cs})
    nr, nc = figures.grid_shape(len(panels))
    fig, axs = plt.subplots(nr, nc, figsize=figures.SIZE, dpi=figures.DPI, squeeze=False)
    flat = list(axs.ravel())
    for a in flat[len(panels):]:
        a.set_visible(False)
    cmap = plt.get_cmap("Blues")
    cmap.set_bad("0.85")
    fsize = 7 if len(panels) > 2 else 8
    for ax, (n, tc) in zip(flat, panels):
        grid = np.full((len(nus), len(es)), np.nan)
        for c in cs:
            if (c["N"], c["tc_time"]) != (n, tc):
                continue
            i, j = nus.index(c["nu"]), es.index(c["e"])
            grid[i, j] = c["fraction"]
            if c["done"] == 0:
                txt = "0/%d done" % c["seeds"]
            else:
                txt = "%d/%d" % (c["crystallized"], c["done"])
                if c["done"] < c["seeds"]:
                    txt += " (of %d)" % c["seeds"]
                if c["crystallized"]:
                    txt += "\nonset %.3g" % c["onset_mean"]
                    if math.isfinite(c["onset_sd"]):
                        txt += "±%.2g" % c["onset_sd"]
                    fm = [_f(p.split(":")[1]) for p in c["fraction_min"].split()]
                    fm = [x for x in fm if math.isfinite(x)]
                    if fm:
                        txt += "\nf_min %.2f-%.2f" % (min(fm), max(fm))
                    if c["held"] < c["crystallized"]:
                        txt += "\n(%d held)" % c["held"]
                    ang = [p.split(":")[1] for p in c["orientations"].split()]
                    txt += "\n" + " ".join(("%.0f°" % (float(a) + 0.0)).replace("-0°", "0°")
                                           if a != "nan" else "?" for a in ang)
            dark = math.isfinite(grid[i, j]) and grid[i, j] > 0.6
            ax.text(j, i, txt, ha="center", va="center", fontsize=fsize,
                    color="white" if dark else "black")
        im = ax.imshow(np.ma.masked_invalid(grid), cmap=cmap, vmin=0, vmax=1, aspect="auto",
                       origin="upper")
        ax.set_xticks(range(len(es)))
        ax.set_xticklabels(["%g" % e for e in es], fontsize=8)
        ax.set_yticks(range(len(nus)))
        ax.set_yticklabels(["%g" % v for v in nus], fontsize=8)
        k = panels.index((n, tc))
        if k // nc == nr - 1 or k + nc >= len(panels):
            ax.set_xlabel("e", fontsize=8)
        if k % nc == 0:
            ax.set_ylabel("ν", fontsize=8)
        ax.set_title("N = %d, t_c = %g" % (n, tc), fontsize=9)
    fig.suptitle("Crystallization map: fraction of seeds ending in a crystal (crystallized/done,\n"
                 "mean onset ± sd, orientations, smallest crystalline fraction before the onset)",
                 fontsize=9)
    fig.subplots_adjust(left=0.08, right=0.86, bottom=0.08, top=0.9, hspace=0.3, wspace=0.15)
    cax = fig.add_axes([0.89, 0.2, 0.025, 0.6])
    fig.colorbar(im, cax=cax, label="fraction crystallized")
    figures.save(fig, os.path.join(out, "crystal_map.png"))
    return "crystal_map"


def main(argv=None):
    """One map from several sweeps (each a product of its axes, so the cells a claim needs
    may sit in different sweep directories): reads DIR/table.csv of each (run `granflow-sweep
    collect DIR` first; a finished `run` has), writes OUT/crystal_map.csv and
    OUT/crystal_map.png.
        PYTHONPATH=scripts /usr/bin/python3 -m granflow_sweep.crystal_map --out OUT DIR [DIR ...]"""
    import argparse
    import csv
    p = argparse.ArgumentParser(prog="python3 -m granflow_sweep.crystal_map",
                                description=main.__doc__.split("\n")[0])
    p.add_argument("--out", required=True, help="directory for crystal_map.csv and .png")
    p.add_argument("dirs", nargs="+", metavar="DIR", help="sweep directories (with table.csv)")
    a = p.parse_args(argv)
    rows = []
    for d in a.dirs:
        path = os.path.join(d, "table.csv")
        if not os.path.isfile(path):
            p.error("%s: no table.csv (run `granflow-sweep collect %s` first)" % (d, d))
        with open(path, newline="") as f:
            rows += list(csv.DictReader(f))
    os.makedirs(a.out, exist_ok=True)
    if figure(rows, a.out) is None:
        p.error("no point of %s has the crystal status" % " ".join(a.dirs))
    for c in cells(rows):
        print("N=%d t_c=%g nu=%g e=%g: %d/%d crystallized (%d held)  onsets %s  orientations %s"
              % (c["N"], c["tc_time"], c["nu"], c["e"], c["crystallized"], c["done"], c["held"],
                 c["onsets"] or "-", c["orientations"] or "-"))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
