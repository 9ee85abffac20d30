"""Command line of granflow-sweep."""

import argparse
import os
import shutil
import sys

from . import runner, slurm, spec

EPILOG_RUN = """\
Each point runs as its own granflowd process in DIR/points/<name>/ (scene.yaml
from granflowd --check first).  Finished points (a `done` marker, or a
results.h5 whose measurement is complete) are skipped; interrupted points resume
with --resume latest from their newest snapshot; failures are recorded in
DIR/points/<name>/status.json (exit status and the last stderr line) and kept
unless --retry-failed.  A point is running while its runner or its granflowd
holds the flock on DIR/points/<name>/runner.lock or lock; it is never started
twice.  SIGINT/SIGTERM pass SIGTERM to every running granflowd (each
checkpoints and exits 0); rerun the same command to continue.  When every point
is done, run ends with collect and figures (--no-finish: not).

With --slurm, the unfinished points that are not queued (squeue and the records
in DIR/slurm/jobs.json) are submitted as array jobs of DIR/sweep.sbatch (written
once, never overwritten: edit it freely), --points-per-task points per task,
chunked to the site's MaxArraySize.  --wait follows the queue with an ETA,
resubmits interrupted points (--retries rounds) and ends with collect and
figures; without --wait a dependent job (--dependency=afterany) does collect and
figures when the arrays end.  docs/sweeps.md has the details.

Exit status: 0 every point done (without --wait: submitted, none failed),
1 some point failed, 2 bad sweep file or arguments, 3 unfinished (interrupted,
or still unfinished after the retries)."""


def exit_code(c):
    if c["failed"]:
        return 1
    if runner.unfinished(c):
        return 3
    return 0


def finish(out):
    """collect + figures; returns the counts of the points."""
    from . import figures, table
    cols, rows = table.collect(out)
    print("collect: wrote %s (%d rows, %d done)" % (os.path.join(out, "table.csv"), len(rows),
                                                   sum(1 for r in rows if r["phase"] == "done")))
    if table.has_replicas(runner.load_plan(out)):
        print("collect: wrote %s (replica means, scatter and in-run errors)"
              % os.path.join(out, "replicas.csv"))
    figdir = os.path.join(out, "figures")
    made, d, zs = figures.make_all(rows, figdir)
    for m in made:
        print("figures: wrote %s.png" % os.path.join(figdir, m))
    if not made:
        print("figures: none (no finished points with nu and e)")
    return runner.counts(runner.load_plan(out))[0]


def cmd_run(a):
    sw = spec.load(a.sweep)
    gd = runner.find_granflowd(a.granflowd)
    out = a.out or os.path.join(os.getcwd(), "sweep-" + sw.name)
    opt = slurm.Options(a) if a.slurm else None     # bad --time etc. before anything
    plan = runner.make_plan(sw, out, gd)
    # resolve (granflowd --check) every unfinished point's scene before anything runs
    runner.resolve_all(plan, a.jobs)
    n = len(plan["points"])
    if a.slurm:
        if a.dry_run:
            slurm.submit(plan, opt, a.retry_failed, dry_run=True)
            return 0
        if a.probe:
            slurm.probe(plan, opt)
        jobs, todo, c = slurm.submit(plan, opt, a.retry_failed)
        if not a.wait:
            live_jobs = slurm.live_view(plan["out"])[3]
            after = sorted(set(jobs) | live_jobs)
            if after and not a.no_finish:
                slurm.submit_finish(plan, opt, after)
            if not after:
                print("nothing queued: %d of %d points done" % (c["done"], n))
            return 1 if c["failed"] and not a.retry_failed else 0
        c, _rounds = slurm.follow(plan, opt, a.retries, a.retry_failed, poll=a.poll,
                                 every=a.progress_every)
    else:
        queued = None
        if slurm.records(plan["out"]) and shutil.which("squeue"):
            queued = slurm.live_view(plan["out"])[0]
        if a.dry_run:
            for pt in plan["points"]:
                print("%4d %-32s %s" % (pt["index"], pt["name"],
                                        runner.point_state(plan["out"], pt, queued)[0]))
            print("%d points, scenes checked in %s; nothing run (dry run)" % (n, plan["out"]))
            return 0
        skip = None
        if queued:
            skip = [i for i in range(n) if i not in queued]
            print("%d point(s) queued in Slurm are left to their tasks" % len(queued))
        jobs = a.jobs or os.cpu_count() or 1
        c = runner.run_local(plan, jobs, a.retry_failed, every=a.progress_every, indices=skip)
    print("sweep %s: done %d/%d, failed %d, unfinished %d -> %s"
          % (plan["name"], c["done"], n, c["failed"], runner.unfinished(c), plan["out"]),
          flush=True)
    if not a.no_finish and (a.slurm or c["done"] == n):
        c = finish(plan["out"])
    return exit_code(c)


def cmd_run_task(a):
    return slurm.run_task_cli(os.path.abspath(a.dir), a.tasks, a.index)


def cmd_run_point(a):
    plan = runner.load_plan(a.dir)
    if not 0 <= a.index < len(plan["points"]):
        raise runner.RunError("point index %d out of range 0..%d"
                              % (a.index, len(plan["points"]) - 1))
    c = runner.run_local(plan, 1, retry_failed=True, indices=[a.index], label="run-point")
    del c
    s = runner.point_state(plan["out"], plan["points"][a.index])[0]
    return 1 if s == "failed" else 0


def cmd_probe_node(a):
    return slurm.probe_node_cli(os.path.abspath(a.dir), a.granflowd)


def cmd_finish(a):
    return exit_code(finish(os.path.abspath(a.dir)))


def cmd_clean(a):
    plan = runner.load_plan(a.dir)
    policy = a.snapshots or plan.get("snapshots_after_done", "last")
    k, freed = runner.clean(plan, policy)
    print("clean %s: snapshots '%s' in done points: %d point(s) pruned, %.1f MB freed"
          % (plan["out"], policy, k, freed / 1e6))
    return 0


def cmd_status(a):
    plan = runner.load_plan(a.dir)
    queued, live, running = None, 0, 0
    if slurm.records(plan["out"]) and shutil.which("squeue"):
        try:
            queued, live, running, _ = slurm.live_view(plan["out"])
        except runner.RunError as e:
            print("note: %s; queued points are shown as pending" % str(e).split(";")[0])
    c, walls = runner.counts(plan, queued)
    n = len(plan["points"])
    mean = sum(walls) / len(walls) if walls else None
    print("sweep %s (%s): %d points" % (plan["name"], plan["sweep_file"], n))
    if a.points or c["failed"]:
        for pt in plan["points"]:
            s, st = runner.point_state(plan["out"], pt, queued)
            if not a.points and s != "failed":
                continue
            extra = ""
            if s == "failed":
                extra = "exit %s: %s" % (st.exit_status, st.last_stderr)
            elif st.wall_seconds:
                extra = "%.1f s" % st.wall_seconds
            print("  %4d %-32s %-11s %s" % (pt["index"], pt["name"], s, extra))
    if queued is not None:
        parallel = running
        how = "%d Slurm task(s) running, %d queued" % (running, live - running)
    else:
        parallel = a.jobs or os.cpu_count() or 1
        how = "%d local job(s)" % parallel
    eta = runner.eta_seconds(runner.unfinished(c), mean, parallel)
    print(runner.progress_line(c, n, eta) + "  (ETA for %s)" % how)
    return 1 if c["failed"] else 0


def cmd_collect(a):
    from . import table
    cols, rows = table.collect(a.dir)
    done = sum(1 for r in rows if r["phase"] == "done")
    print("wrote %s and %s: %d rows (%d done), %d columns"
          % (os.path.join(a.dir, "table.csv"), os.path.join(a.dir, "table.h5"),
             len(rows), done, len(cols)))
    plan = runner.load_plan(a.dir)
    if table.has_replicas(plan):
        rows = table.read_csv(os.path.join(plan["out"], "replicas.csv"))
        print("wrote %s: %d grid point(s) x %d replicas; in-run error / replica scatter:"
              % (os.path.join(plan["out"], "replicas.csv"), len(rows), len(plan["replicas"])))
        names = [c[:-6] for c in rows[0] if c.endswith("_ratio")] if rows else []
        for r in rows:
            print("  %s (%s done): %s" % (r["group"], r["replicas_done"], "  ".join(
                "%s %s" % (q, "%.2f" % float(r[q + "_ratio"])
                           if r[q + "_ratio"] not in ("", "nan") else "?")
                for q in names if q in ("T", "p", "mu", "N1", "N1_k", "N1_c", "gamma_cal",
                                         "f_D"))))
    return 0


def cmd_figures(a):
    from . import figures, table
    rows = []
    for dr in a.dir:    # several sweeps (e.g. the nubar-*.yaml grids) make one set of figures
        rows += table.collect(dr)[1]
    out = a.out or os.path.join(a.dir[0], "figures")
    made, d, zs = figures.make_all(rows, out, a.e, a.partial)
    if d.skipped:
        print("note: %d unfinished point(s) left out%s" % (
            d.skipped, "" if a.partial else " (--partial uses interrupted ones)"))
    for m in made:
        print("wrote %s.png and %s.csv" % (os.path.join(out, m), os.path.join(out, m)))
    for q in ("N1", "N1_c"):
        for e, (z, (lo, hi)) in sorted(zs.get(q, {}).items()):
            if z["kind"] == "resolved":
                print("  %-5s = 0 at e = %-5g: nu_bar = %.4f +- %.4f (between %g and %g)"
                      % (q, e, z["nubar"], z["err"], z["lo"], z["hi"]))
            elif z["kind"] == "unresolved":
                print("  %-5s = 0 at e = %-5g: unresolved: somewhere in nu = %g..%g "
                      "(%d sign change(s) of the means within 2 stderr of 0)"
                      % (q, e, z["lo"], z["hi"], z["changes"]))
            elif z["kind"] == "below":
                print("  %-5s = 0 at e = %-5g: negative already at nu = %g" % (q, e, lo))
            else:
                print("  %-5s = 0 at e = %-5g: no + to - sign change in nu = %g..%g"
                      % (q, e, lo, hi))
    if not made:
        print("no figure: no finished points with nu and e", file=sys.stderr)
        return 1
    return 0


def parser():
    p = argparse.ArgumentParser(
        prog="granflow-sweep",
        description="Sweeps of granflowd state points (a grid of scene keys), on this machine "
                    "or as a Slurm array job, their table and the figures of Alam & Luding, "
                    "Phys. Fluids 15, 2298 (2003).  See README.md, section Sweeps.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="Sweep files: etc/granflow/sweeps/*.yaml.  `granflow-sweep COMMAND --help` "
               "for each command.")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True

    r = sub.add_parser("run", help="run (or submit) every unfinished point of a sweep",
                       description="Run every unfinished point of SWEEP.yaml, each as its own "
                                   "granflowd process.", epilog=EPILOG_RUN,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    r.add_argument("sweep", metavar="SWEEP.yaml")
    r.add_argument("--out", metavar="DIR", help="sweep directory (default ./sweep-<name>)")
    r.add_argument("--jobs", "-j", type=int, metavar="N",
                   help="points run at once (default: the number of cores)")
    r.add_argument("--granflowd", metavar="PATH",
                   help="granflowd to run (default $GRANFLOWD, else build/src/daemon/granflowd "
                        "of this tree, else granflowd in PATH)")
    r.add_argument("--retry-failed", action="store_true",
                   help="run failed points again (default: keep their failure)")
    r.add_argument("--progress-every", type=float, default=10.0, metavar="SECONDS",
                   help="seconds between progress lines (default 10)")
    r.add_argument("--dry-run", action="store_true",
                   help="write the plan and every scene.yaml, list the points (with --slurm: "
                        "the sbatch commands), run and submit nothing")
    r.add_argument("--no-finish", action="store_true",
                   help="do not end with collect + figures (nor submit the dependent job)")
    g = r.add_argument_group("Slurm")
    g.add_argument("--slurm", action="store_true",
                   help="submit the points as Slurm array jobs instead of running them here")
    g.add_argument("--wait", action="store_true",
                   help="follow the queue, resubmit interrupted points, end with collect + "
                        "figures; the exit status says whether every point finished")
    g.add_argument("--retries", type=int, default=3, metavar="R",
                   help="with --wait: rounds of resubmitting interrupted points (default 3)")
    g.add_argument("--poll", type=float, default=10.0, metavar="SECONDS",
                   help="with --wait: seconds between squeue calls (default 10)")
    g.add_argument("--probe", action="store_true",
                   help="first run a one-task job that checks python, granflowd and DIR "
                        "on a compute node (sbatch --wait)")
    g.add_argument("--points-per-task", type=int, default=1, metavar="K",
                   help="points run by one array task (default 1)")
    g.add_argument("--cpus-per-task", type=int, default=1, metavar="C",
                   help="cores per task; a task runs C of its points at once (default 1)")
    g.add_argument("--partition", metavar="P", help="sbatch --partition")
    g.add_argument("--time", metavar="TIME",
                   help="sbatch --time per task (the stop signal comes max(30, min(300, "
                        "TIME/10)) s before; refused if that leaves under a minute)")
    g.add_argument("--array-max", type=int, metavar="K",
                   help="at most K tasks of each array at once (--array=...%%K)")
    g.add_argument("--account", metavar="A", help="sbatch --account")
    g.add_argument("--qos", metavar="Q", help="sbatch --qos")
    g.add_argument("--mem", metavar="M", help="sbatch --mem for array tasks (e.g. 2G)")
    g.add_argument("--constraint", metavar="C", help="sbatch --constraint")
    g.add_argument("--mail-type", metavar="T", help="sbatch --mail-type (e.g. END,FAIL)")
    g.add_argument("--sbatch-arg", action="append", metavar="ARG",
                   help="pass ARG to every sbatch (repeatable), e.g. --sbatch-arg=--exclusive")
    r.set_defaults(func=cmd_run)

    rt = sub.add_parser("run-task", help="run the points of one array task (in sweep.sbatch)",
                        description="Run the points tasks[INDEX] of the task list TASKS "
                                    "(DIR/slurm/tasks-*.json), SLURM_CPUS_PER_TASK at a time; "
                                    "SIGTERM is passed to every granflowd (checkpoint, exit 0). "
                                    "Exit 1 if one of them failed.")
    rt.add_argument("dir", metavar="DIR")
    rt.add_argument("tasks", metavar="TASKS")
    rt.add_argument("index", type=int, metavar="INDEX")
    rt.set_defaults(func=cmd_run_task)

    rp = sub.add_parser("run-point", help="run point INDEX of a prepared sweep here",
                        description="Run point INDEX of the sweep in DIR: skip it if done, resume "
                                    "it if interrupted, record a failure in status.json.  "
                                    "Exit 1 if it failed.")
    rp.add_argument("dir", metavar="DIR")
    rp.add_argument("index", type=int, metavar="INDEX")
    rp.set_defaults(func=cmd_run_point)

    pn = sub.add_parser("probe-node", help="check python, granflowd, DIR on this node (--probe)")
    pn.add_argument("dir", metavar="DIR")
    pn.add_argument("granflowd", metavar="GRANFLOWD")
    pn.set_defaults(func=cmd_probe_node)

    fi = sub.add_parser("finish", help="collect + figures (the dependent job)",
                        description="collect and figures into DIR/figures; exit 0 if every "
                                    "point is done, 1 if one failed, 3 if some are unfinished.")
    fi.add_argument("dir", metavar="DIR")
    fi.set_defaults(func=cmd_finish)

    cl = sub.add_parser("clean", help="prune the snapshots of finished points",
                        description="Keep all, the newest or no snapshots of every done point "
                                    "(default: the sweep's snapshots_after_done, else last).")
    cl.add_argument("dir", metavar="DIR")
    cl.add_argument("--snapshots", choices=("keep", "last", "none"))
    cl.set_defaults(func=cmd_clean)

    s = sub.add_parser("status", help="done/running/failed/pending counts and ETA",
                       description="Print the state of every point of the sweep in DIR "
                                   "(counts, failures with their last stderr line, ETA from the "
                                   "mean wall time of finished points).  Exit 1 if a point failed.")
    s.add_argument("dir", metavar="DIR")
    s.add_argument("--points", action="store_true", help="one line per point")
    s.add_argument("--jobs", type=int, metavar="N", help="parallel jobs for the ETA")
    s.set_defaults(func=cmd_status)

    c = sub.add_parser("collect", help="DIR/table.csv and DIR/table.h5, one row per point "
                       "(and DIR/replicas.csv)",
                       description="Write DIR/table.csv and DIR/table.h5 (compound dataset "
                                   "/table): one row per point with every axis value, nu, e, N, "
                                   "seed, every average's mean and stderr (<name>, "
                                   "<name>_stderr), collisions, measured_collisions, "
                                   "wall_seconds, phase and the stationary flag.  With "
                                   "replicas also DIR/replicas.csv: per grid point and "
                                   "average the replica mean, its standard error from the "
                                   "scatter, the median in-run error and their ratio.")
    c.add_argument("dir", metavar="DIR")
    c.set_defaults(func=cmd_collect)

    f = sub.add_parser("figures", help="the paper's figures from a sweep (PNG + CSV)",
                       description="Collect DIR and draw, as 800x600 PNGs with the CSV behind "
                                   "each: fig2a (N1 vs nu per e, dilute limits 1.0448(1-e^2)), "
                                   "fig2b (N1, N1_k, N1_c at one e), fig3 (zeros of N1 and N1_c "
                                   "in the (nu, e) plane), fig6 (f_p, f_mu with kinetic theory), "
                                   "fig9 (theta_av, -45 deg, N1 = 0 marked) and relaxation "
                                   "(eq. 15's alpha*tau).  Figures the data cannot support "
                                   "are left out.")
    f.add_argument("dir", metavar="DIR", nargs="+",
                   help="sweep directory; several: their points in one set of figures")
    f.add_argument("--out", metavar="FIGDIR", help="default DIR/figures (the first DIR)")
    f.add_argument("--e", type=float, help="restitution for fig2b and fig6 (default: nearest 0.7)")
    f.add_argument("--partial", action="store_true",
                   help="also use interrupted points' partial results")
    f.set_defaults(func=cmd_figures)
    return p


def main(argv=None):
    a = parser().parse_args(argv)
    try:
        return a.func(a)
    except spec.SweepError as e:
        print("granflow-sweep: %s" % e, file=sys.stderr)
        return 2
    except runner.RunError as e:
        print("granflow-sweep: %s" % e, file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 3
