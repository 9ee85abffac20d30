"""Unit tests of granflow-sweep's pure helpers (suite sweep; python3 -m unittest).

The package is found through PYTHONPATH (meson sets it to scripts/).  No
granflowd and no Slurm: sweep files, ranges and replicas; Slurm time limits,
the stop-signal margin, packing, chunking, `scontrol show config` and squeue
parsing, the queue view from job records; PointStatus; the flock a running
point holds, seen from another process; the point states; snapshot pruning;
ETA; the replica statistics; the sign-change classification of the figures.
"""

import json
import math
import os
import signal
import statistics
import tempfile
import time
import unittest

import numpy as np

from granflow_sweep import crystal_map, figures, runner, slurm, spec, table
from granflow_sweep.runner import RunError
from granflow_sweep.spec import SweepError


def sweep_file(d, text):
    p = os.path.join(d, "s.yaml")
    with open(p, "w") as f:
        f.write(text)
    return spec.load(p)


class TestSpec(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.d = self.tmp.name

    def tearDown(self):
        self.tmp.cleanup()

    def test_range_includes_to_and_rounds(self):
        self.assertEqual(spec.expand_range("x", {"from": 0.1, "to": 0.3, "step": 0.05}),
                         [0.1, 0.15, 0.2, 0.25, 0.3])
        self.assertEqual(spec.expand_range("x", {"from": 1, "to": 7, "step": 3}), [1, 4, 7])
        with self.assertRaisesRegex(SweepError, "step: must be > 0"):
            spec.expand_range("x", {"from": 0, "to": 1, "step": 0})
        with self.assertRaisesRegex(SweepError, "appears twice"):
            spec.axis_values("x", [0.1, {"from": 0.1, "to": 0.2, "step": 0.1}])

    def test_names(self):
        self.assertEqual(spec.fmt_value(0.7), "0.700")
        self.assertEqual(spec.fmt_value(0.7125), "0.7125")
        self.assertEqual(spec.point_name({"collisions.restitution": 0.7,
                                          "particles.area_fraction": 0.05,
                                          "run.seed": 3}), "e0.700-nu0.050-seed3")

    def test_replicas_count_and_list(self):
        sw = sweep_file(self.d, "axes: {collisions.restitution: [0.7, 0.9]}\nreplicas: 3\n")
        pts = sw.points()
        self.assertEqual(len(pts), 6)
        self.assertEqual([p["values"]["run.seed"] for p in pts], [1, 2, 3, 1, 2, 3])
        self.assertEqual(pts[4]["group"], "e0.900")
        self.assertEqual(pts[4]["name"], "e0.900-seed2")
        self.assertIn("run.seed=2", sw.overrides(pts[4]))
        sw = sweep_file(self.d, "replicas: [11, 5]\n")
        self.assertEqual([p["name"] for p in sw.points()], ["seed11", "seed5"])

    def test_replicas_errors(self):
        for text, msg in (("replicas: 0\n", "1..100000"),
                          ("replicas: [1, 1]\n", "appears twice"),
                          ("replicas: [1.5]\n", "integer"),
                          ("replicas: true\n", "count K"),
                          ("axes: {run.seed: [1, 2]}\nreplicas: 2\n", "also given in axes"),
                          ("set: {run.seed: 1}\nreplicas: 2\n", "also given in set")):
            with self.assertRaisesRegex(SweepError, msg):
                sweep_file(self.d, text)

    def test_snapshots_after_done(self):
        self.assertEqual(sweep_file(self.d, "replicas: 1\n").snapshots_after_done, "last")
        self.assertEqual(sweep_file(self.d, "replicas: 1\nsnapshots_after_done: none\n")
                         .snapshots_after_done, "none")
        with self.assertRaisesRegex(SweepError, "snapshots_after_done: must be one of"):
            sweep_file(self.d, "replicas: 1\nsnapshots_after_done: some\n")


class TestSlurmHelpers(unittest.TestCase):
    def test_parse_time(self):
        cases = {"30": 1800, "5:30": 330, "01:02:03": 3723, "2-0": 172800,
                 "1-02:30": 95400, "1-00:00:10": 86410}
        for t, want in cases.items():
            self.assertEqual(slurm.parse_time(t), want, t)
        self.assertIsNone(slurm.parse_time(None))
        with self.assertRaises(RunError):
            slurm.parse_time("1h")

    def test_signal_margin(self):
        self.assertEqual(slurm.signal_margin(None), 120)
        self.assertEqual(slurm.signal_margin(300), 30)
        self.assertEqual(slurm.signal_margin(3600), 300)
        self.assertEqual(slurm.signal_margin(1200), 120)
        with self.assertRaisesRegex(RunError, "leaves no time to run"):
            slurm.signal_margin(120)      # the issue's --time 00:02:00
        # the smallest accepted limit leaves MIN_RUN seconds even if signalled 60 s early
        t = 1
        while True:
            try:
                m = slurm.signal_margin(t)
                break
            except RunError:
                t += 1
        self.assertEqual(t - m - slurm.SLACK, slurm.MIN_RUN)

    def test_pack_chunk_ranges(self):
        self.assertEqual(slurm.pack([0, 1, 2, 3, 4], 2), [[0, 1], [2, 3], [4]])
        tasks = slurm.pack(list(range(2500)), 1)
        ch = slurm.chunk(tasks, 1001)
        self.assertEqual([len(c) for c in ch], [1001, 1001, 498])
        self.assertEqual(sum(ch, []), tasks)
        self.assertEqual(slurm.compress_ranges([5, 0, 1, 2, 7, 8]), "0-2,5,7-8")

    def test_parse_config_squeue(self):
        conf = slurm.parse_config("Configuration data as of 2026\nMaxArraySize            = 3\n"
                                  "MaxJobCount = 10000\n")
        self.assertEqual(conf["MaxArraySize"], "3")
        q = slurm.parse_squeue("12_0 RUNNING\n12_1 PENDING\n13 COMPLETING\n")
        self.assertEqual(q, {"12_0": "RUNNING", "12_1": "PENDING", "13": "COMPLETING"})

    def test_live_view(self):
        with tempfile.TemporaryDirectory() as out:
            os.makedirs(os.path.join(out, "slurm"))
            runner.write_json(os.path.join(out, "slurm", "t0.json"), [[0, 1], [2, 3], [4]])
            runner.write_json(os.path.join(out, "slurm", "t1.json"), [[5]])
            slurm.add_record(out, {"job": "12", "kind": "array", "tasks_file": "t0.json"})
            slurm.add_record(out, {"job": "13", "kind": "array", "tasks_file": "t1.json"})
            slurm.add_record(out, {"job": "14", "kind": "finish"})
            q = {"12_0": "RUNNING", "12_2": "PENDING", "13_0": "COMPLETED", "14": "PENDING",
                 "99_0": "RUNNING"}
            queued, live, running, jobs = slurm.live_view(out, q)
            self.assertEqual(queued, {0, 1, 4})
            self.assertEqual((live, running, jobs), (2, 1, {"12"}))


class TestRunnerState(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.out = self.tmp.name
        self.pt = {"index": 0, "name": "p0", "values": {}}
        self.pdir = runner.point_dir(self.out, self.pt)
        os.makedirs(self.pdir)

    def tearDown(self):
        self.tmp.cleanup()

    def test_status_roundtrip_keeps_unknown_keys(self):
        st = runner.PointStatus(index=3, name="x", state="failed", exit_status=2,
                                last_stderr="bad", extra={"note": "from a newer tool"})
        st.write(self.pdir)
        with open(os.path.join(self.pdir, "status.json")) as f:
            d = json.load(f)
        self.assertEqual(d["note"], "from a newer tool")
        back = runner.PointStatus.read(self.pdir)
        self.assertEqual(back, st)
        self.assertEqual(runner.PointStatus.read(self.out), runner.PointStatus())

    def _child_holding(self, path):
        r, w = os.pipe()
        pid = os.fork()
        if pid == 0:
            os.close(r)
            runner.acquire_lock(path)
            os.write(w, b"x")
            time.sleep(30)
            os._exit(0)
        os.close(w)
        os.read(r, 1)
        os.close(r)
        return pid

    def test_lock_seen_from_another_process(self):
        lk = os.path.join(self.pdir, "lock")
        self.assertFalse(runner.lock_held(lk))          # no file
        pid = self._child_holding(lk)
        try:
            self.assertTrue(runner.lock_held(lk))
            self.assertIsNone(runner.acquire_lock(lk))
            runner.PointStatus(state="running").write(self.pdir)
            self.assertEqual(runner.point_state(self.out, self.pt)[0], "running")
        finally:
            os.kill(pid, signal.SIGKILL)
            os.waitpid(pid, 0)
        self.assertFalse(runner.lock_held(lk))
        # running in status.json, but nobody holds the locks: interrupted
        self.assertEqual(runner.point_state(self.out, self.pt)[0], "interrupted")
        self.assertEqual(runner.point_state(self.out, self.pt, queued={0})[0], "queued")
        open(os.path.join(self.pdir, "done"), "w").close()
        self.assertEqual(runner.point_state(self.out, self.pt, queued={0})[0], "done")

    def test_own_lock_counts_as_held(self):
        lk = os.path.join(self.pdir, "runner.lock")
        self.assertIsNotNone(runner.acquire_lock(lk))
        try:
            self.assertTrue(runner.point_locked(self.pdir))
        finally:
            runner.release_lock(lk)
        self.assertFalse(runner.point_locked(self.pdir))

    def test_prune_snapshots(self):
        snaps = os.path.join(self.pdir, "snapshots")
        os.makedirs(snaps)
        names = ["snap-%015d.h5" % c for c in (100, 20000, 3000)]
        for n in names:
            with open(os.path.join(snaps, n), "wb") as f:
                f.write(b"x" * 10)
        self.assertEqual(runner.prune_snapshots(self.pdir, "keep"), 0)
        self.assertEqual(runner.prune_snapshots(self.pdir, "last"), 20)
        self.assertEqual(os.listdir(snaps), ["snap-%015d.h5" % 20000])
        self.assertEqual(runner.prune_snapshots(self.pdir, "none"), 10)
        self.assertFalse(os.path.exists(snaps))

    def test_whole_cpu_seconds_counts_hand_lives(self):
        import h5py

        def daemon_says(cpu):
            with h5py.File(os.path.join(self.pdir, "results.h5"), "w") as f:
                f.create_group("parameters").attrs["cpu_seconds"] = cpu
        st = runner.PointStatus(attempts=2, cpu_seconds=10.0, daemon_cpu_seconds=8.0)
        self.assertEqual(runner.whole_cpu_seconds(self.pdir, st), 10.0)   # no results.h5
        daemon_says(8.0)                     # as the runner left it
        self.assertEqual(runner.whole_cpu_seconds(self.pdir, st), 10.0)
        daemon_says(11.5)                    # extended by hand by 3.5 CPU s
        self.assertEqual(runner.whole_cpu_seconds(self.pdir, st), 13.5)
        daemon_says(5.0)                     # resumed by hand from an older snapshot
        self.assertEqual(runner.whole_cpu_seconds(self.pdir, st), 10.0)   # (before session 9)
        # session 9 on: the count of every life, past the older snapshot too
        with h5py.File(os.path.join(self.pdir, "results.h5"), "w") as f:
            g = f.create_group("parameters")
            g.attrs["cpu_seconds"], g.attrs["cpu_seconds_spent"] = 5.0, 12.0
        self.assertEqual(runner.daemon_cpu(self.pdir), 12.0)
        self.assertEqual(runner.whole_cpu_seconds(self.pdir, st), 14.0)
        # a done point's status.json is brought up to date by collect, once
        daemon_says(11.5)
        self.assertEqual(table.point_cpu_seconds(self.pdir, "done", st), 13.5)
        back = runner.PointStatus.read(self.pdir)
        self.assertEqual((back.cpu_seconds, back.daemon_cpu_seconds), (13.5, 11.5))
        self.assertEqual(runner.whole_cpu_seconds(self.pdir, back), 13.5)

    def test_eta_and_progress(self):
        self.assertEqual(runner.eta_seconds(0, 10.0, 2), 0.0)
        self.assertEqual(runner.eta_seconds(5, 10.0, 2), 30.0)      # 3 waves of 2
        self.assertIsNone(runner.eta_seconds(5, None, 2))
        self.assertIsNone(runner.eta_seconds(5, 10.0, 0))           # nothing runs yet
        self.assertEqual(runner.eta_seconds(10, 10.0, 2, rate=0.5), 20.0)
        r = runner.Rate()
        r.add(1, now=100.0)
        r.add(2, now=110.0)
        self.assertAlmostEqual(r.rate(now=120.0), 3 / 20.0)
        c = {s: 0 for s in runner.STATES}
        c.update(done=3, failed=1, queued=2, interrupted=1)
        line = runner.progress_line(c, 7, 65)
        self.assertEqual(line, "done 3/7  running 0  queued 2  failed 1  "
                               "pending 1 (1 to resume)  ETA 0:01:05")


class TestReplicaStats(unittest.TestCase):
    def test_against_statistics(self):
        means = [1.0, 1.4, 0.8, 1.2, float("nan")]
        inrun = [0.1, 0.3, 0.2, 0.25, float("nan")]
        mean, sd, se, med, ratio, rel = table.replica_stats(means, inrun)
        m4 = means[:4]
        self.assertAlmostEqual(mean, statistics.mean(m4))
        self.assertAlmostEqual(sd, statistics.stdev(m4))
        self.assertAlmostEqual(se, statistics.stdev(m4) / 2)
        self.assertAlmostEqual(med, statistics.median(inrun[:4]))
        self.assertAlmostEqual(ratio, statistics.median(inrun[:4]) / statistics.stdev(m4))
        self.assertAlmostEqual(rel, 1 / math.sqrt(6))

    def test_one_replica(self):
        mean, sd, se, med, ratio, rel = table.replica_stats([2.0], [0.1])
        self.assertEqual((mean, med), (2.0, 0.1))
        self.assertTrue(all(math.isnan(x) for x in (sd, se, ratio, rel)))


class TestFigureData(unittest.TestCase):
    def rows(self, means, errs):
        return [{"phase": "done", "nu": 0.5, "e": 0.7, "N1": m, "N1_stderr": s}
                for m, s in zip(means, errs)]

    def test_replica_error_from_scatter(self):
        d = figures.Data(self.rows([0.1, 0.3, 0.2], [0.001, 0.001, 0.001]))
        m, err, n = d.value(0.7, 0.5, "N1")
        self.assertEqual(n, 3)
        self.assertAlmostEqual(m, 0.2)
        self.assertAlmostEqual(err, statistics.stdev([0.1, 0.3, 0.2]) / math.sqrt(3))

    def test_two_runs_use_their_own_errors(self):
        d = figures.Data(self.rows([0.1, 0.3], [0.03, 0.04]))
        self.assertAlmostEqual(d.value(0.7, 0.5, "N1")[1], 0.05 / 2)


class TestZeros(unittest.TestCase):
    nu = np.array([0.5, 0.55, 0.6, 0.65, 0.7])

    def test_resolved(self):
        y = np.array([0.3, 0.2, 0.05, -0.1, -0.3])
        s = np.full(5, 0.01)
        z = figures.classify_zero(self.nu, y, s)
        self.assertEqual(z["kind"], "resolved")
        self.assertAlmostEqual(z["nubar"], 0.6 + 0.05 * 0.05 / 0.15)
        want = 0.05 / 0.15 ** 2 * math.sqrt(0.1 ** 2 * 1e-4 + 0.05 ** 2 * 1e-4)
        self.assertAlmostEqual(z["err"], want)
        self.assertEqual((z["lo"], z["hi"]), (0.6, 0.65))

    def test_within_errors_is_unresolved(self):
        # the e = 0.99 case: within 1 sigma of 0 with three sign changes
        y = np.array([0.01, -0.005, 0.004, -0.002, 0.003])
        s = np.full(5, 0.01)
        z = figures.classify_zero(self.nu, y, s)
        self.assertEqual(z["kind"], "unresolved")
        self.assertEqual(z["changes"], 2)
        self.assertTrue(math.isnan(z["nubar"]))

    def test_two_changes_in_bracket(self):
        y = np.array([0.3, -0.001, 0.001, -0.001, -0.3])
        s = np.full(5, 0.01)
        z = figures.classify_zero(self.nu, y, s)
        self.assertEqual((z["kind"], z["lo"], z["hi"], z["in_bracket"]),
                         ("unresolved", 0.5, 0.7, 2))

    def test_none_and_below(self):
        s = np.full(5, 0.01)
        self.assertEqual(figures.classify_zero(self.nu, np.full(5, 0.2), s)["kind"], "none")
        self.assertEqual(figures.classify_zero(self.nu, np.full(5, -0.2), s)["kind"], "below")


class TestZeroOf(unittest.TestCase):
    def rows(self, seed):
        # e = 0.99-like: N1 = -0.05 (nu - 0.625), replica sd 0.0012, 6 densities x 6 seeds
        rng = np.random.default_rng(seed)
        rows = []
        for nu in (0.58, 0.60, 0.62, 0.64, 0.66):
            for k in range(6):
                y = -0.05 * (nu - 0.625) + 0.0012 * rng.standard_normal()
                rows.append({"phase": "done", "nu": str(nu), "e": "0.99", "seed": str(k),
                             "N1": str(y), "N1_stderr": "0.0012"})
        return figures.Data(rows)

    def test_fit_resolves_what_neighbours_cannot(self):
        # the first realisation whose means change sign twice (the neighbour rule:
        # unresolved); the common slope still fixes the zero
        for seed in range(200):
            d = self.rows(seed)
            nu, m, s = d.series(0.99, "N1")
            if figures.classify_zero(nu, m, s)["kind"] == "unresolved":
                break
        else:
            self.fail("no unresolved realisation")
        z, _ = figures.zero_of(d, 0.99, "N1")
        self.assertEqual((z["kind"], z["method"]), ("resolved", "fit"))
        self.assertLess(abs(z["nubar"] - 0.625), 4 * z["err"])
        self.assertLess(z["err"], 0.02)


class TestFitZero(unittest.TestCase):
    """fit_zero against synthetic lines with a known zero: the reported error must match
    the scatter of the fitted zeros over many realisations (the pull's sd near 1)."""
    nu = np.array([0.70, 0.71, 0.72, 0.73, 0.74])

    def realise(self, rng, f, sd, k=3):
        reps = [list(f(v) + sd * rng.standard_normal(k)) for v in self.nu]
        errs = [[sd] * k for _ in self.nu]
        return reps, errs

    def pulls(self, f, nu0, sd, k=3, n=400, center=None):
        rng = np.random.default_rng(7)
        p, boot = [], []
        for _ in range(n):
            reps, errs = self.realise(rng, f, sd, k)
            z = figures.fit_zero(self.nu, reps, errs, nu0 + 0.004 if center is None else center)
            self.assertTrue(z["ok"], z["reason"])
            p.append((z["nubar"] - nu0) / z["err"])
            boot.append(z["err_boot"] / z["err"])
        return np.array(p), np.array(boot)

    def test_line_pulls(self):
        # N1 = -0.9 (nu - 0.7237), replica sd 0.002 (N = 1024, 15000 collisions per disk)
        p, boot = self.pulls(lambda v: -0.9 * (v - 0.7237), 0.7237, 0.002)
        self.assertLess(abs(p.mean()), 4 * 1 / math.sqrt(len(p)))
        self.assertTrue(0.85 < p.std() < 1.2, p.std())
        # the bootstrap of 3 replicas per point is biased low by sqrt((k-1)/k) ~ 0.82
        self.assertTrue(0.65 < np.median(boot) < 1.05, np.median(boot))

    def test_flat_slope_is_not_a_zero(self):
        rng = np.random.default_rng(3)
        reps, errs = self.realise(rng, lambda v: 0.0005 - 0.001 * (v - 0.72), 0.002)
        z = figures.fit_zero(self.nu, reps, errs, 0.72)
        self.assertFalse(z["ok"])
        self.assertIn("slope", z["reason"])

    def test_curved_uses_a_quadratic(self):
        f = lambda v: -1.5 * (v - 0.715) + 60 * (v - 0.715) ** 2
        rng = np.random.default_rng(5)
        reps, errs = self.realise(rng, f, 0.0002, k=4)
        z = figures.fit_zero(self.nu, reps, errs, 0.715)
        self.assertEqual(z["deg"], 2)
        self.assertLess(abs(z["nubar"] - 0.715), 4 * z["err"])

    def test_in_run_errors_with_one_replica(self):
        rng = np.random.default_rng(11)
        reps, errs = self.realise(rng, lambda v: -0.9 * (v - 0.72), 0.002, k=1)
        z = figures.fit_zero(self.nu, reps, errs, 0.72)
        self.assertEqual(z["errors"], "in-run")
        self.assertTrue(math.isnan(z["err_boot"]))
        # 5 points, sd 0.002, slope -0.9: err = sqrt(var_a) / 0.9 at the centre of the grid
        self.assertAlmostEqual(z["err"], 0.002 / math.sqrt(5) / 0.9, delta=0.0012)


class TestCrystalMap(unittest.TestCase):
    """crystal_map.cells: what counts as crystallized, per cell; pending points group by
    their scene's values."""

    def row(self, seed, phase="done", reason="until_time", state="fluid", onset=float("nan"),
            orient=float("nan"), t=1000.0, nu=0.8, e=0.7, tc=1e-6, n=1024, cpu=100.0):
        return {"N": n, "tc_time": tc, "nu": nu, "e": e, "seed": seed, "phase": phase,
                "stop_reason": reason, "crystal_state": state, "crystal_onset": onset,
                "crystal_orientation": orient, "time": t, "cpu_seconds": cpu,
                "wall_seconds": 2 * cpu}

    def test_cells(self):
        nan = float("nan")
        rows = [self.row(1, reason="crystal", state="crystal", onset=40.0, orient=9.5, t=240.0),
                self.row(2, state="crystal", onset=900.0, orient=-3.0),       # crystal at the end
                self.row(3, state="ordering", onset=999.5),                  # open, not counted
                self.row(4),                                                 # fluid
                self.row(1, phase="pending", reason="", state="", t=nan, e=0.9, cpu=nan),
                self.row(2, phase="pending", reason="", state="", t=nan, e=0.9, cpu=nan,
                         nu=nan)]
        cs = crystal_map.cells(rows)
        self.assertEqual([(c["nu"], c["e"]) for c in cs], [(-1.0, 0.9), (0.8, 0.7), (0.8, 0.9)])
        c = cs[1]
        self.assertEqual((c["seeds"], c["done"], c["crystallized"], c["held"]), (4, 4, 2, 1))
        self.assertEqual((c["fraction"], c["fraction_held"]), (0.5, 0.25))
        self.assertEqual(c["onsets"], "1:40 2:900")
        self.assertEqual(c["orientations"], "1:9.5 2:-3")
        self.assertEqual(c["held_for"], "1:200 2:100")
        self.assertEqual(c["open"], "3:999.5")
        self.assertAlmostEqual(c["onset_mean"], 470.0)
        self.assertAlmostEqual(c["onset_sd"], statistics.stdev([40.0, 900.0]))
        self.assertEqual(c["cpu_seconds_mean"], 100.0)
        p = cs[2]
        self.assertEqual((p["seeds"], p["done"], p["crystallized"]), (1, 0, 0))
        self.assertTrue(math.isnan(p["fraction"]) and math.isnan(p["onset_mean"]))
        self.assertTrue(crystal_map.has_crystal(rows))
        self.assertFalse(crystal_map.has_crystal([{"N": 64, "nu": 0.5, "phase": "done"}]))

    def test_fraction_min(self):
        t, v = [0.0, 1.0, 2.0, 3.0], [0.87, 0.5, 0.7, 0.4]
        self.assertEqual(crystal_map.fraction_min(t, v, 2.5), 0.5)   # before the onset
        self.assertEqual(crystal_map.fraction_min(t, v, 0.5), 0.87)
        self.assertEqual(crystal_map.fraction_min(t, v, float("nan")), 0.4)  # whole run
        self.assertEqual(crystal_map.fraction_min(t, v, 0.0), 0.4)   # nothing before it


if __name__ == "__main__":
    unittest.main()
