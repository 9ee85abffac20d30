"""Sweep files: loading, validation and the list of state points.

A sweep file is YAML:

    base: ../scenes/usf-nu0.50-e0.70.yaml   # scene file (relative to this file)
                                            # or an inline scene mapping; optional
    axes:                                   # dotted scene key -> values
      collisions.restitution: [0.5, 0.7]
      particles.area_fraction: {from: 0.1, to: 0.8, step: 0.05}
    replicas: 4                             # optional: seeds 1..4 per grid point,
                                            # or a list of seeds [11, 12, 13]
    snapshots_after_done: last              # keep | last | none (default last)
    set:                                    # extra overrides, dotted keys
      particles.count: 256
      run.measure: 300
      run.target_error: {N1: 0.005}

Each state point is the base plus one value per axis (the Cartesian product,
first axis slowest).  With `replicas`, every grid point is run once per seed
(run.seed set to each seed; the seed is the last, fastest axis, and the
points of one grid point form a replica group).  Errors are raised as SweepError with the file and the
key in the message.
"""

import itertools
import math
import os
import re

import yaml

TOP_KEYS = ("name", "description", "base", "axes", "set", "replicas", "snapshots_after_done")
SNAPSHOT_POLICIES = ("keep", "last", "none")
REPLICA_KEY = "run.seed"

# short names for the point directory
ABBREV = {
    "particles.area_fraction": "nu",
    "collisions.restitution": "e",
    "particles.count": "N",
    "run.seed": "seed",
    "collisions.tc_time": "tc",
    "shear.rate": "gamma",
    "run.measure": "measure",
    "run.equilibrate": "equil",
    "particles.init": "init",
}

KEY_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*$")


class SweepError(Exception):
    pass


def _num(x):
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _clean(v):
    """Round a float from a range to 12 significant digits (0.15000000000000002 -> 0.15)."""
    if isinstance(v, float):
        if v == 0 or not math.isfinite(v):
            return v
        return float("%.12g" % v)
    return v


def expand_range(where, r):
    unknown = set(r) - {"from", "to", "step"}
    if unknown:
        raise SweepError("%s: unknown key '%s' in a range (allowed: from, to, step)"
                         % (where, sorted(unknown)[0]))
    for k in ("from", "to", "step"):
        if k not in r:
            raise SweepError("%s: a range needs '%s' (a range is {from: A, to: B, step: S})"
                             % (where, k))
        if not _num(r[k]):
            raise SweepError("%s.%s: must be a number, not %r" % (where, k, r[k]))
    a, b, s = r["from"], r["to"], r["step"]
    if s <= 0:
        raise SweepError("%s.step: must be > 0, not %r" % (where, s))
    if b < a:
        raise SweepError("%s: 'to' (%r) is below 'from' (%r)" % (where, b, a))
    n = int(math.floor((b - a) / s + 1e-9)) + 1
    if n > 100000:
        raise SweepError("%s: %d values; at most 100000" % (where, n))
    allint = all(isinstance(x, int) for x in (a, b, s))
    return [a + i * s if allint else _clean(a + i * s) for i in range(n)]


def axis_values(where, spec):
    if isinstance(spec, dict):
        vals = expand_range(where, spec)
    elif isinstance(spec, list):
        if not spec:
            raise SweepError("%s: the list of values is empty" % where)
        vals = []
        for j, item in enumerate(spec):
            if isinstance(item, dict):
                vals.extend(expand_range("%s[%d]" % (where, j), item))
            elif isinstance(item, (list,)) or item is None:
                raise SweepError("%s[%d]: a value must be a scalar or a range, not %r"
                                 % (where, j, item))
            else:
                vals.append(item)
    elif spec is None:
        raise SweepError("%s: no values (give a list or {from, to, step})" % where)
    else:
        vals = [spec]
    seen = set()
    for v in vals:
        key = repr(v)
        if key in seen:
            raise SweepError("%s: value %r appears twice" % (where, v))
        seen.add(key)
    return vals


def fmt_value(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        s = "%.3f" % v
        if float(s) != v:
            s = "%.6g" % v
            if float(s) != v:
                s = repr(v)
        return s
    return re.sub(r"[^A-Za-z0-9._+-]", "_", str(v))


def point_name(values):
    parts = []
    for k, v in values.items():
        short = ABBREV.get(k, k.split(".")[-1])
        parts.append(short + fmt_value(v))
    return "-".join(parts)


def yaml_flow(v):
    """A value as one line of YAML for granflowd --set."""
    if isinstance(v, str):
        return v
    s = yaml.safe_dump(v, default_flow_style=True, width=1 << 20).strip()
    if s.endswith("\n..."):
        s = s[:-4].strip()
    if s.endswith("..."):
        s = s[:-3].strip()
    return s


class Sweep:
    def __init__(self, path, data, text):
        self.path = os.path.abspath(path)
        self.text = text
        self.name = data.get("name") or os.path.splitext(os.path.basename(path))[0]
        self.description = data.get("description", "")
        self.base_file = None      # absolute path of a base scene file
        self.base_inline = None    # inline scene mapping
        self.axes = {}             # key -> list of values (ordered)
        self.set = {}              # key -> value
        self.replicas = None       # list of seeds, or None
        self.snapshots_after_done = "last"
        self._parse(data)

    def _where(self, key):
        return "%s: %s" % (self.path, key)

    def _parse(self, d):
        if not isinstance(d, dict):
            raise SweepError("%s: a sweep file must be a YAML mapping with base, axes, set"
                             % self.path)
        for k in d:
            if k not in TOP_KEYS:
                raise SweepError("%s: unknown key '%s' (allowed: %s)"
                                 % (self.path, k, ", ".join(TOP_KEYS)))
        if not isinstance(self.name, str) or not re.match(r"^[A-Za-z0-9._+-]+$", self.name):
            raise SweepError("%s: name must use only A-Z a-z 0-9 . _ - +" % self._where("name"))
        base = d.get("base")
        if isinstance(base, str):
            p = base if os.path.isabs(base) else os.path.join(os.path.dirname(self.path), base)
            p = os.path.normpath(p)
            if not os.path.isfile(p):
                raise SweepError("%s: scene file %s does not exist" % (self._where("base"), p))
            self.base_file = p
        elif isinstance(base, dict):
            self.base_inline = base
        elif base is not None:
            raise SweepError("%s: must be a scene file path or an inline scene mapping"
                             % self._where("base"))
        axes = d.get("axes")
        if axes is None and "replicas" in d:
            axes = {}
        elif not isinstance(axes, dict) or not axes:
            raise SweepError("%s: needs at least one axis: a mapping of dotted scene keys "
                             "to lists or ranges (or give replicas)" % self._where("axes"))
        for k, spec in axes.items():
            if not isinstance(k, str) or not KEY_RE.match(k):
                raise SweepError("%s: '%s' is not a dotted scene key" % (self._where("axes"), k))
            self.axes[k] = axis_values("%s.%s" % (self._where("axes"), k), spec)
        st = d.get("set") or {}
        if not isinstance(st, dict):
            raise SweepError("%s: must be a mapping of dotted scene keys to values"
                             % self._where("set"))
        for k, v in st.items():
            if not isinstance(k, str) or not KEY_RE.match(k):
                raise SweepError("%s: '%s' is not a dotted scene key" % (self._where("set"), k))
            if k in self.axes:
                raise SweepError("%s.%s: is also an axis" % (self._where("set"), k))
            self.set[k] = v
        self._parse_replicas(d)
        pol = d.get("snapshots_after_done", "last")
        if pol not in SNAPSHOT_POLICIES:
            raise SweepError("%s: must be one of %s, not %r"
                             % (self._where("snapshots_after_done"),
                                ", ".join(SNAPSHOT_POLICIES), pol))
        self.snapshots_after_done = pol

    def _parse_replicas(self, d):
        if "replicas" not in d:
            return
        r = d["replicas"]
        where = self._where("replicas")
        if isinstance(r, bool) or not (isinstance(r, (int, list))):
            raise SweepError("%s: must be a count K (seeds 1..K) or a list of seeds, not %r"
                             % (where, r))
        if isinstance(r, int):
            if not 1 <= r <= 100000:
                raise SweepError("%s: must be 1..100000 replicas, not %d" % (where, r))
            seeds = list(range(1, r + 1))
        else:
            if not r:
                raise SweepError("%s: the list of seeds is empty" % where)
            for x in r:
                if isinstance(x, bool) or not isinstance(x, int) or x < 0:
                    raise SweepError("%s: a seed must be an integer >= 0, not %r" % (where, x))
            if len(set(r)) != len(r):
                raise SweepError("%s: a seed appears twice" % where)
            seeds = list(r)
        for k, what in ((REPLICA_KEY, self.axes), (REPLICA_KEY, self.set)):
            if k in what:
                raise SweepError("%s: %s is also given in %s; use one of them"
                                 % (where, k, "axes" if what is self.axes else "set"))
        self.replicas = seeds

    def all_axes(self):
        """The axes with the replica seeds as the last axis (run.seed)."""
        ax = dict(self.axes)
        if self.replicas is not None:
            ax[REPLICA_KEY] = list(self.replicas)
        return ax

    def points(self):
        axes = self.all_axes()
        keys = list(axes)
        pts = []
        names = {}
        for i, combo in enumerate(itertools.product(*(axes[k] for k in keys))):
            values = dict(zip(keys, combo))
            name = point_name(values)
            if name in names:
                raise SweepError("%s: points %d and %d get the same directory name %s"
                                 % (self.path, names[name], i, name))
            names[name] = i
            pt = {"index": i, "name": name, "values": values}
            if self.replicas is not None:
                grid = {k: v for k, v in values.items() if k != REPLICA_KEY}
                pt["group"] = point_name(grid)
            pts.append(pt)
        return pts

    def overrides(self, point):
        """The --set arguments of one point, in order: set first, then the axes."""
        out = []
        if "name" not in self.set and "name" not in self.axes:
            out.append("name=" + re.sub(r"[^A-Za-z0-9._+-]", "_",
                                        "%s-%s" % (self.name, point["name"])))
        for k, v in self.set.items():
            out.append("%s=%s" % (k, yaml_flow(v)))
        for k, v in point["values"].items():
            out.append("%s=%s" % (k, yaml_flow(v)))
        return out


def load(path):
    try:
        with open(path, encoding="utf-8") as f:
            text = f.read()
    except OSError as e:
        raise SweepError("%s: cannot read: %s" % (path, e.strerror))
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        line = " line %d" % (mark.line + 1) if mark else ""
        raise SweepError("%s:%s: not valid YAML: %s" % (path, line,
                                                         getattr(e, "problem", e)))
    return Sweep(path, data, text)
