"""Command line of granflow-sweep."""

import argparse
import math
import os
import shlex
import sys

from . import runner, spec

EPILOG_RUN = """\
Each point runs as its own granflowd process in DIR/points/<name>/ (scene.yaml
from granflowd --check first).  Finished points (a `done` marker, or a
results.h5 whose measurement is complete) are skipped; interrupted points resume
with --resume latest from their newest snapshot; failures are recorded in
DIR/points/<name>/status.json (exit status and the last stderr line) and kept
unless --retry-failed.  SIGINT/SIGTERM pass SIGTERM to every running granflowd
(each checkpoints and exits 0); rerun the same command to continue.

With --slurm, DIR/sweep.sbatch is written (one array task per point, running
`granflow-sweep run-point DIR i`, #SBATCH --signal=B:TERM@120 so granflowd
checkpoints before the time limit) and submitted with sbatch; rerunning the
command later submits only the unfinished points.

Exit status: 0 all points done (or submitted), 1 some point failed,
2 bad sweep file or arguments, 3 interrupted."""


def cmd_run(a):
    sw = spec.load(a.sweep)
    gd = runner.find_granflowd(a.granflowd)
    out = a.out or os.path.join(os.getcwd(), "sweep-" + sw.name)
    plan = runner.make_plan(sw, out, gd)
    if a.slurm:
        plan["cmdline"] = " ".join(shlex.quote(x) for x in
                                   ["granflow-sweep"] + sys.argv[1:])
        # resolve every scene now, so bad input shows up before anything is queued
        for pt in plan["points"]:
            if runner.point_state(plan["out"], pt)[0] != "done":
                runner.resolve_scene(plan, pt)
        runner.submit_slurm(plan, a.partition, a.time, a.array_max, a.retry_failed)
        return 0
    # resolve (granflowd --check) every unfinished point's scene before starting anything
    for pt in plan["points"]:
        if runner.point_state(plan["out"], pt)[0] != "done":
            runner.resolve_scene(plan, pt)
    if a.dry_run:
        for pt in plan["points"]:
            print("%4d %-32s %s" % (pt["index"], pt["name"],
                                    runner.point_state(plan["out"], pt)[0]))
        print("%d points, scenes checked in %s" % (len(plan["points"]), plan["out"]))
        return 0
    jobs = a.jobs or os.cpu_count() or 1
    c = runner.run_local(plan, jobs, a.retry_failed, every=a.progress_every)
    n = len(plan["points"])
    print("sweep %s: done %d/%d, failed %d, unfinished %d -> %s"
          % (plan["name"], c["done"], n, c["failed"],
             c["pending"] + c["interrupted"] + c["running"], plan["out"]), flush=True)
    if c["failed"]:
        return 1
    if c["done"] < n:
        return 3
    return 0


def cmd_run_point(a):
    return runner.run_point_cli(a.dir, a.index)


def cmd_status(a):
    plan = runner.load_plan(a.dir)
    c, walls = runner.counts(plan)
    n = len(plan["points"])
    mean = sum(walls) / len(walls) if walls else None
    print("sweep %s (%s): %d points" % (plan["name"], plan["sweep_file"], n))
    if a.points or c["failed"]:
        for pt in plan["points"]:
            s, st = runner.point_state(plan["out"], pt)
            if not a.points and s != "failed":
                continue
            extra = ""
            if s == "failed":
                extra = "exit %s: %s" % (st.get("exit_status"), st.get("last_stderr", ""))
            elif st.get("wall_seconds"):
                extra = "%.1f s" % st["wall_seconds"]
            print("  %4d %-32s %-11s %s" % (pt["index"], pt["name"], s, extra))
    print(runner.progress_line(c, n, mean, a.jobs or os.cpu_count() or 1))
    return 1 if c["failed"] else 0


def cmd_collect(a):
    from . import table
    cols, rows = table.collect(a.dir)
    done = sum(1 for r in rows if r["phase"] == "done")
    print("wrote %s and %s: %d rows (%d done), %d columns"
          % (os.path.join(a.dir, "table.csv"), os.path.join(a.dir, "table.h5"),
             len(rows), done, len(cols)))
    return 0


def cmd_figures(a):
    from . import figures, table
    cols, rows = table.collect(a.dir)
    out = a.out or os.path.join(a.dir, "figures")
    made, d, zs = figures.make_all(rows, out, a.e, a.partial)
    if d.skipped:
        print("note: %d unfinished point(s) left out%s" % (
            d.skipped, "" if a.partial else " (--partial uses interrupted ones)"))
    for m in made:
        print("wrote %s.png and %s.csv" % (os.path.join(out, m), os.path.join(out, m)))
    for q in ("N1", "N1_c"):
        for e, (cr, (lo, hi)) in sorted(zs.get(q, {}).items()):
            if cr:
                nb, err, n1, n2 = cr[0]
                more = "" if len(cr) == 1 else " (%d sign changes; first shown)" % len(cr)
                print("  %-5s = 0 at e = %-5g: nu_bar = %.4f +- %.4f (between %g and %g)%s"
                      % (q, e, nb, err, n1, n2, more))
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
                   help="write the plan and every scene.yaml, list the points, run nothing")
    r.add_argument("--slurm", action="store_true",
                   help="write DIR/sweep.sbatch and submit it with sbatch instead of running here")
    r.add_argument("--partition", metavar="P", help="Slurm partition (#SBATCH --partition)")
    r.add_argument("--time", metavar="HH:MM:SS", help="Slurm time limit per point (#SBATCH --time)")
    r.add_argument("--array-max", type=int, metavar="K",
                   help="at most K array tasks at once (--array=...%%K)")
    r.set_defaults(func=cmd_run)

    rp = sub.add_parser("run-point", help="run point i of a prepared sweep (one Slurm task)",
                        description="Run point INDEX of the sweep in DIR: skip it if done, resume "
                                    "it if interrupted, record a failure in status.json.  "
                                    "SIGTERM is passed to granflowd (checkpoint, exit 0).  Used "
                                    "by DIR/sweep.sbatch; exit status: granflowd's (0 also for a "
                                    "checkpointed stop).")
    rp.add_argument("dir", metavar="DIR")
    rp.add_argument("index", type=int, metavar="INDEX")
    rp.set_defaults(func=cmd_run_point)

    s = sub.add_parser("status", help="done/running/failed/pending counts and ETA",
                       description="Print the state of every point of the sweep in DIR "
                                   "(counts, failures with their last stderr line, ETA from the "
                                   "mean wall time of finished points).  Exit 1 if a point failed.")
    s.add_argument("dir", metavar="DIR")
    s.add_argument("--points", action="store_true", help="one line per point")
    s.add_argument("--jobs", type=int, metavar="N", help="parallel jobs for the ETA")
    s.set_defaults(func=cmd_status)

    c = sub.add_parser("collect", help="DIR/table.csv and DIR/table.h5, one row per point",
                       description="Write DIR/table.csv and DIR/table.h5 (compound dataset "
                                   "/table): one row per point with every axis value, nu, e, N, "
                                   "seed, every average's mean and stderr (<name>, "
                                   "<name>_stderr), collisions, measured_collisions, "
                                   "wall_seconds, phase and the stationary flag.")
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
    f.add_argument("dir", metavar="DIR")
    f.add_argument("--out", metavar="FIGDIR", help="default DIR/figures")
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
