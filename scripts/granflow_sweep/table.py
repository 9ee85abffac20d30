"""collect: one row per point from DIR/points/*/results.h5 -> DIR/table.csv, DIR/table.h5;
with replicas also one row per grid point -> DIR/replicas.csv and /replicas in table.h5;
with the crystal observable the crystal map, one row per (N, t_c, nu, e) -> DIR/crystal_map.csv
(crystal_map.py).

Replicas: K runs of one grid point with different seeds.  For each average q,
from the replicas that are done,

    q_mean           mean of the K replica means
    q_sd             their scatter, the sample standard deviation (ddof 1)
    q_stderr         q_sd / sqrt(K), the standard error of q_mean
    q_inrun_median   median over the replicas of each run's own reported stderr
    q_ratio          q_inrun_median / q_sd: 1 if the in-run error is right (a single
                     run's stderr estimates the scatter of single-run means)
    q_ratio_relerr   1 / sqrt(2 (K - 1)), the relative standard error of q_sd, and so
                     of the ratio, for Gaussian means
"""

import csv
import math
import os

import numpy as np

from . import crystal_map, runner

# averages in this order first, the rest alphabetically after them
ORDER = ["T", "p", "mu", "N1", "N1_k", "N1_c", "f_p", "f_mu", "Z", "theta_av", "gamma_cal",
         "dissipation", "shear_work", "f_D", "collision_frequency"]


def _s(x):
    return x.decode("utf-8", "replace") if isinstance(x, bytes) else x


def point_cpu_seconds(pdir, state, st):
    """Every life's CPU seconds, those started by hand after the runner's last attempt
    included (runner.whole_cpu_seconds); a done point's status.json is brought up to
    date with them (no runner writes it again; a running or interrupted point's is the
    runner's, which folds them in at its next start)."""
    cpu = runner.whole_cpu_seconds(pdir, st)
    d = runner.daemon_cpu(pdir)
    if state == "done" and d is not None and cpu != float(st.cpu_seconds or 0.0):
        st.cpu_seconds, st.daemon_cpu_seconds = cpu, d
        try:
            st.write(pdir)
        except OSError:
            pass        # a read-only sweep directory: the table has it all the same
    return cpu


def read_point(out, pt):
    import h5py
    pdir = runner.point_dir(out, pt)
    state, st = runner.point_state(out, pt)
    row = {"index": pt["index"], "name": pt["name"]}
    row.update(pt["values"])
    row["phase"] = state
    row["exit_status"] = "" if st.exit_status is None else st.exit_status
    row["wall_seconds"] = st.wall_seconds if st.attempts else float("nan")
    row["cpu_seconds"] = point_cpu_seconds(pdir, state, st) if st.attempts else float("nan")
    row["attempts"] = st.attempts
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
                read_crystal(f, row)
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
    if "tc_time" not in row and "crystal" in (sc.get("observables") or []):
        row["tc_time"] = (sc.get("collisions") or {}).get("tc_time", float("nan"))
    return row, avgs


def read_crystal(f, row):
    """The crystal map's columns of one results.h5 (crystal_map.POINT_COLS): the end time,
    why the run ended, t_c from the resolved scene, the /observables/crystal attributes."""
    if "observables/crystal" not in f:
        return
    import yaml
    row["time"] = float(f["parameters"].attrs.get("time", float("nan")))
    if "averages" in f:
        row["stop_reason"] = _s(f["averages"].attrs.get("stop_reason", ""))
    if "parameters/scene" in f:
        try:
            sc = yaml.safe_load(_s(f["parameters/scene"][()])) or {}
            row["tc_time"] = float((sc.get("collisions") or {}).get("tc_time", float("nan")))
        except (yaml.YAMLError, TypeError, ValueError):
            pass
    for k, v in f["observables/crystal"].attrs.items():
        if k in crystal_map.ATTRS:
            row["crystal_" + k] = _s(v) if isinstance(v, bytes) else float(v)
    if "observables/crystalline_fraction/value" in f:
        row["crystal_fraction_min"] = crystal_map.fraction_min(
            f["observables/crystalline_fraction/time"][:],
            f["observables/crystalline_fraction/value"][:], row.get("crystal_onset"))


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
             "cpu_seconds", "measure_wall_seconds", "attempts", "phase", "stationary", "targets_met",
             "exit_status", "verdict"]
    if crystal_map.has_crystal(rows):
        cols += [c for c in crystal_map.POINT_COLS if c not in cols]
    for row, avgs in zip(rows, allavg):
        for n in avg_names:
            m, s = avgs.get(n, (float("nan"), float("nan")))
            row[n], row[n + "_stderr"] = m, s
    write_csv(os.path.join(plan["out"], "table.csv"), cols, rows)
    rcols, rrows = None, None
    if has_replicas(plan):
        rcols, rrows = replica_table(plan, rows, avg_names)
        write_csv(os.path.join(plan["out"], "replicas.csv"), rcols, rrows)
    write_h5(os.path.join(plan["out"], "table.h5"), cols, rows, plan, rcols, rrows)
    if crystal_map.has_crystal(rows):
        crystal_map.write_table(os.path.join(plan["out"], "crystal_map.csv"),
                                crystal_map.cells(rows))
    return cols, rows


def has_replicas(plan):
    return bool(plan.get("replicas"))


def replica_stats(means, inrun):
    """Replica summary of one average: the finite MEANS of K runs and their own reported
    standard errors INRUN -> (mean, sd, stderr, inrun_median, ratio, ratio_relerr);
    NaN where K is too small (sd needs K >= 2)."""
    nan = float("nan")
    m = np.array([x for x in means if math.isfinite(x)], dtype=float)
    e = np.array([x for x in inrun if math.isfinite(x)], dtype=float)
    k = len(m)
    if k == 0:
        return nan, nan, nan, nan, nan, nan
    mean = float(m.mean())
    med = float(np.median(e)) if len(e) else nan
    if k < 2:
        return mean, nan, nan, med, nan, nan
    sd = float(m.std(ddof=1))
    ratio = med / sd if sd > 0 and math.isfinite(med) else nan
    return mean, sd, sd / math.sqrt(k), med, ratio, 1.0 / math.sqrt(2.0 * (k - 1))


def replica_table(plan, rows, avg_names):
    grid_axes = [k for k in plan["axes"] if k != "run.seed"]
    groups = {}
    for pt, row in zip(plan["points"], rows):
        g = groups.setdefault(pt.get("group", pt["name"]), {"rows": [], "first": row})
        g["rows"].append(row)
    cols = ["group"] + grid_axes + [c for c in ("nu", "e", "N") if c not in grid_axes]
    cols += ["replicas", "replicas_done", "seeds"]
    for n in avg_names:
        cols += [n + "_mean", n + "_stderr", n + "_sd", n + "_inrun_median", n + "_ratio",
                 n + "_ratio_relerr"]
    out = []
    for name, g in groups.items():
        first = g["first"]
        done = [r for r in g["rows"] if r["phase"] == "done"]
        r = {"group": name, "replicas": len(g["rows"]), "replicas_done": len(done),
             "seeds": " ".join(str(x.get("run.seed", x.get("seed", ""))) for x in done)}
        for c in grid_axes + ["nu", "e", "N"]:
            r[c] = first.get(c, "")
        for n in avg_names:
            st = replica_stats([x.get(n, float("nan")) for x in done],
                               [x.get(n + "_stderr", float("nan")) for x in done])
            for suffix, v in zip(("_mean", "_sd", "_stderr", "_inrun_median", "_ratio",
                                  "_ratio_relerr"), st):
                r[n + suffix] = v
        out.append(r)
    return cols, out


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


def _records(cols, rows):
    arrays = [_column([r.get(c, "") for r in rows]) for c in cols]
    dt = np.dtype([(c, a.dtype) for c, a in zip(cols, arrays)])
    rec = np.zeros(len(rows), dtype=dt)
    for c, a in zip(cols, arrays):
        rec[c] = a
    return rec


def write_h5(path, cols, rows, plan, rcols=None, rrows=None):
    """/table: a compound dataset, one record per point, fields named as the CSV columns;
    @columns lists them in order; @axes the sweep's axes.  /replicas likewise (the
    columns of replicas.csv) when the sweep has replicas."""
    import h5py
    rec = _records(cols, rows)
    tmp = path + ".tmp"
    with h5py.File(tmp, "w") as f:
        if rcols:
            r = f.create_dataset("replicas", data=_records(rcols, rrows))
            r.attrs["columns"] = np.array([c.encode() for c in rcols])
        d = f.create_dataset("table", data=rec)
        d.attrs["columns"] = np.array([c.encode() for c in cols])
        d.attrs["axes"] = np.array([a.encode() for a in plan["axes"]] or [b""])
        d.attrs["sweep"] = plan["name"].encode()
        d.attrs["sweep_file"] = plan["sweep_file"].encode()
    os.replace(tmp, path)


def read_csv(path):
    with open(path, newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))
