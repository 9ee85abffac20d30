"""collect: one row per point from DIR/points/*/results.h5 -> DIR/table.csv, DIR/table.h5."""

import csv
import math
import os

import numpy as np

from . import runner

# averages in this order first, the rest alphabetically after them
ORDER = ["T", "p", "mu", "N1", "N1_k", "N1_c", "f_p", "f_mu", "Z", "theta_av", "gamma_cal",
         "dissipation", "shear_work", "f_D", "collision_frequency"]


def _s(x):
    return x.decode("utf-8", "replace") if isinstance(x, bytes) else x


def read_point(out, pt):
    import h5py
    pdir = runner.point_dir(out, pt)
    state, st = runner.point_state(out, pt)
    row = {"index": pt["index"], "name": pt["name"]}
    row.update(pt["values"])
    row["phase"] = state
    row["exit_status"] = st.get("exit_status", "")
    row["wall_seconds"] = st.get("wall_seconds", float("nan"))
    row["attempts"] = st.get("attempts", 0)
    avgs = {}
    path = os.path.join(pdir, "results.h5")
    if os.path.exists(path):
        try:
            with h5py.File(path, "r") as f:
                par = f["parameters"].attrs if "parameters" in f else {}
                row["nu"] = float(par.get("area_fraction", float("nan")))
                row["e"] = float(par.get("restitution", float("nan")))
                row["collisions"] = int(par.get("collisions", 0))
                if "averages" in f:
                    a = f["averages"].attrs
                    row["measured_collisions"] = int(a.get("measured_collisions", 0))
                    row["measured_time"] = float(a.get("measured_time", float("nan")))
                    row["stationary"] = int(a.get("stationary", -1))
                    row["targets_met"] = int(a.get("targets_met", -1))
                    row["verdict"] = _s(a.get("verdict", ""))
                    for name, g in f["averages"].items():
                        avgs[name] = (float(g.attrs.get("mean", float("nan"))),
                                      float(g.attrs.get("stderr", float("nan"))))
                if "error_vs_runtime/wall_seconds" in f:
                    w = f["error_vs_runtime/wall_seconds"][:]
                    if len(w):
                        row["measure_wall_seconds"] = float(w[-1])
        except (OSError, KeyError) as e:
            row["verdict"] = "unreadable results.h5: %s" % e
    sc = runner.scene_of(pdir)
    row["N"] = (sc.get("particles") or {}).get("count", "")
    row["seed"] = (sc.get("run") or {}).get("seed", "")
    if "nu" not in row:
        row["nu"] = (sc.get("particles") or {}).get("area_fraction", float("nan"))
        row["e"] = (sc.get("collisions") or {}).get("restitution", float("nan"))
    return row, avgs


def collect(out):
    plan = runner.load_plan(out)
    rows, allavg = [], []
    names = set()
    for pt in plan["points"]:
        row, avgs = read_point(plan["out"], pt)
        names |= set(avgs)
        rows.append(row)
        allavg.append(avgs)
    avg_names = [n for n in ORDER if n in names] + sorted(names - set(ORDER))
    axes = list(plan["axes"])
    cols = ["index", "name"] + axes + [c for c in ("nu", "e", "N", "seed") if c not in axes]
    for n in avg_names:
        cols += [n, n + "_stderr"]
    cols += ["collisions", "measured_collisions", "measured_time", "wall_seconds",
             "measure_wall_seconds", "attempts", "phase", "stationary", "targets_met",
             "exit_status", "verdict"]
    for row, avgs in zip(rows, allavg):
        for n in avg_names:
            m, s = avgs.get(n, (float("nan"), float("nan")))
            row[n], row[n + "_stderr"] = m, s
    write_csv(os.path.join(plan["out"], "table.csv"), cols, rows)
    write_h5(os.path.join(plan["out"], "table.h5"), cols, rows, plan)
    return cols, rows


def fmtcell(v):
    if v is None:
        return ""
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        return repr(v)
    return str(v)


def write_csv(path, cols, rows):
    tmp = path + ".tmp"
    with open(tmp, "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(cols)
        for r in rows:
            w.writerow([fmtcell(r.get(c, "")) for c in cols])
    os.replace(tmp, path)


def _column(cols_vals):
    """numpy array for one column: float if every value is a number or missing, else string."""
    vals = cols_vals
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) or v in ("", None)
           for v in vals):
        if all(isinstance(v, int) and not isinstance(v, bool) for v in vals):
            return np.array(vals, dtype="<i8")
        return np.array([float("nan") if v in ("", None) else float(v) for v in vals],
                        dtype="<f8")
    s = [("" if v is None else str(v)).encode("utf-8") for v in vals]
    width = max([1] + [len(x) for x in s])
    return np.array(s, dtype="S%d" % width)


def write_h5(path, cols, rows, plan):
    """/table: a compound dataset, one record per point, fields named as the CSV columns;
    @columns lists them in order; @axes the sweep's axes."""
    import h5py
    arrays = [_column([r.get(c, "") for r in rows]) for c in cols]
    dt = np.dtype([(c, a.dtype) for c, a in zip(cols, arrays)])
    rec = np.zeros(len(rows), dtype=dt)
    for c, a in zip(cols, arrays):
        rec[c] = a
    tmp = path + ".tmp"
    with h5py.File(tmp, "w") as f:
        d = f.create_dataset("table", data=rec)
        d.attrs["columns"] = np.array([c.encode() for c in cols])
        d.attrs["axes"] = np.array([a.encode() for a in plan["axes"]] or [b""])
        d.attrs["sweep"] = plan["name"].encode()
        d.attrs["sweep_file"] = plan["sweep_file"].encode()
    os.replace(tmp, path)


def read_csv(path):
    with open(path, newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))
