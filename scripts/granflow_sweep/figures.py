"""figures: the paper's Figs. 2a, 2b, 3, 6, 9 and the section-IV relaxation parameter.

Every figure is a PNG of 800 x 600 pixels (8 x 6 inches at 100 dpi, Agg backend)
with the table behind it as a CSV of the same name beside it.

Replicas (points that differ only in run.seed or another axis besides nu and e)
are combined: mean of the n replica means; its standard error from their
scatter, sd/sqrt(n), when n >= 3, else from the runs' own errors,
sqrt(sum s_i^2)/n.

Sign changes (Fig. 3, the arrows of Fig. 9)
-------------------------------------------
For one e, the points are sorted by nu.  Where y (N1 or N1_c) goes from
y1 > 0 at nu1 to y2 < 0 at the next density nu2, the zero is found by linear
interpolation,

    nubar = nu1 + y1 (nu2 - nu1) / (y1 - y2),

and its error follows from the two points' standard errors s1, s2 (independent
runs, so no covariance; the nu values are exact):

    d nubar / d y1 = -(nu2 - nu1) y2 / (y1 - y2)^2
    d nubar / d y2 =  (nu2 - nu1) y1 / (y1 - y2)^2
    s_nubar = (nu2 - nu1) / (y1 - y2)^2 * sqrt(y2^2 s1^2 + y1^2 s2^2).

This is first-order propagation: it is meaningful while |y1 - y2| is large
compared with s1 and s2.  So a zero is drawn as a point nubar +- s_nubar only
where the sign change is resolved (classify_zero): the points whose mean is
more than 2 standard errors from 0 are ordered (every significantly positive
one below every significantly negative one), there is at least one of each,
and the means change sign exactly once between the last significant positive
point and the first significant negative one (the bracket).  Otherwise it is
"unresolved": drawn as the bracket (a bar from nu_lo to nu_hi, open marker)
with a note; e.g. N1 within 2 sigma of 0 over a range of densities.  "none":
no sign change up to the densest point (a red arrow); "below": negative
already at the most dilute point.

Relaxation models (paper section IV)
------------------------------------
Eq. (15), the upper- and lower-convected Maxwell models, in the paper's units
(gamma = 1, so alpha*tau is the relaxation time in units of 1/gamma):

    N1 = -2 (alpha tau) / (1 + (alpha tau)^2) * (mu / p).

With R = N1 p / mu (all three measured), x = alpha tau solves
R x^2 + 2 x + R = 0.  Real solutions exist only for |R| <= 1; the two roots are
x and 1/x.  The branch that vanishes with N1 (the short-relaxation branch) is

    alpha tau = -R / (1 + sqrt(1 - R^2))        (~ -N1 p / (2 mu) for small R),

so alpha tau changes sign exactly where N1 does (negative where N1 > 0 with
the compressive sign convention).  Its error: d(alpha tau)/dR =
-1 / (s (1 + s)), s = sqrt(1 - R^2), and s_R^2 = (p/mu)^2 s_N1^2 + (N1/mu)^2 s_p^2
+ (N1 p/mu^2)^2 s_mu^2 (correlations between N1, p and mu of one run ignored).
Eq. (16), Jeffreys' co-rotational model, N1 = -2 (tau1 - tau2)/(1 + tau1^2) (mu/p),
has two unknowns; only the combination (tau1 - tau2)/(1 + tau1^2) = -R/2 is
fixed by N1, mu and p (written to the CSV).  For comparison the figure shows the
Jin-Slemrod relaxation model (eq. 12 with tau1 = 0.3211 mu/p, tau2 = 0.58775 mu/p),
which predicts R = 4 tau1 / (2 (1 + tau1^2) + tau2 (1 + tau1 - tau2)) > 0 from the
measured mu/p alone.
"""

import csv
import math
import os

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

SIZE = (8, 6)
DPI = 100
REPLICA_SCATTER_MIN = 3   # replicas from which their scatter gives the error
DILUTE = 1.0448           # N1 = 1.0448 (1 - e^2), Goldhirsch & Sela (paper eq. 10)


# Henderson's g and the appendix's elastic f_mu: theory.py (beside Grad's inelastic theory)
from . import crystal_map, theory  # noqa: E402
from .theory import fmu_elastic as fmu_theory, g_henderson  # noqa: E402


def fp_theory(nu, e):
    return nu * (1 + (1 + e) * nu * g_henderson(nu))


def _f(x):
    try:
        return float(x)
    except (TypeError, ValueError):
        return float("nan")


class Data:
    """Rows of table.csv (phase done) combined over replicas, keyed by (e, nu)."""

    def __init__(self, rows, partial=False):
        keep = [r for r in rows if r.get("phase") == "done"
                or (partial and r.get("phase") == "interrupted" and r.get("N1") not in ("", "nan"))]
        self.skipped = len(rows) - len(keep)
        groups = {}
        for r in keep:
            nu, e = _f(r.get("nu")), _f(r.get("e"))
            if not (math.isfinite(nu) and math.isfinite(e)):
                continue
            groups.setdefault((round(e, 9), round(nu, 9)), []).append(r)
        self.groups = groups
        self.es = sorted({k[0] for k in groups})

    def has(self, q):
        return any(math.isfinite(_f(r.get(q))) for g in self.groups.values() for r in g)

    def value(self, e, nu, q):
        rs = self.groups.get((e, nu), [])
        m = [_f(r.get(q)) for r in rs]
        s = [_f(r.get(q + "_stderr")) for r in rs]
        ok = [(a, b) for a, b in zip(m, s) if math.isfinite(a)]
        if not ok:
            return float("nan"), float("nan"), 0
        n = len(ok)
        mean = sum(a for a, _ in ok) / n
        if n >= REPLICA_SCATTER_MIN:
            # the scatter of independent replicas: right even where a run's own error
            # is not (slow modes, issue 9)
            err = math.sqrt(sum((a - mean) ** 2 for a, _ in ok) / (n - 1) / n)
        else:
            err = math.sqrt(sum(b * b for _, b in ok)) / n
        return mean, err, n

    def replicas(self, e, nu, q):
        """The replica means of q at (e, nu) and their in-run errors (NaN where untrusted)."""
        rs = self.groups.get((e, nu), [])
        m = [_f(r.get(q)) for r in rs]
        s = [_f(r.get(q + "_stderr")) for r in rs]
        return [a for a in m if math.isfinite(a)], [b for a, b in zip(m, s) if math.isfinite(a)]

    def stationary(self, e, nu):
        """False if any replica at (e, nu) was reported not steady."""
        return all(str(r.get("stationary", "1")) not in ("0",) for r in self.groups.get((e, nu), []))

    def series(self, e, q):
        nus = sorted(k[1] for k in self.groups if k[0] == e)
        out = [(nu,) + self.value(e, nu, q)[:2] for nu in nus]
        out = [t for t in out if math.isfinite(t[1])]
        if not out:
            return np.array([]), np.array([]), np.array([])
        a = np.array(out, dtype=float)
        return a[:, 0], a[:, 1], a[:, 2]


def classify_zero(nu, y, s, k=2.0):
    """The + to - zero of y(nu) (nu increasing): a dict with kind (resolved, unresolved,
    none, below), nubar and its stderr (resolved only, else NaN), the bracket lo..hi,
    the number of + to - changes of the means in all (changes) and in the bracket."""
    nan = float("nan")
    nu, y, s = (np.asarray(a, dtype=float) for a in (nu, y, s))
    s = np.where(np.isfinite(s), s, 0.0)
    allcr = crossings(nu, y, s)
    res = {"kind": "none", "nubar": nan, "err": nan, "lo": nan, "hi": nan,
           "changes": len(allcr), "in_bracket": 0}
    if len(nu) == 0:
        return res
    pos = nu[y > k * s]
    neg = nu[y < -k * s]
    if len(pos) and len(neg) and pos.max() < neg.min():
        lo, hi = pos.max(), neg.min()
        inb = [c for c in allcr if c[2] >= lo and c[3] <= hi]
        sel = (nu >= lo) & (nu <= hi)
        ups = sum(1 for a, b in zip(y[sel][:-1], y[sel][1:]) if a < 0 < b)
        res.update(lo=lo, hi=hi, in_bracket=len(inb))
        if len(inb) == 1 and ups == 0:
            res.update(kind="resolved", nubar=inb[0][0], err=inb[0][1])
        else:
            res["kind"] = "unresolved"
        return res
    if len(pos) and len(neg):           # not ordered: a non-monotonic or noisy curve
        res.update(kind="unresolved", lo=neg.min(), hi=pos.max())
        return res
    if len(neg):                        # no significant positive point
        hi = neg.min()
        if hi <= nu.min() and not allcr:
            res.update(kind="below", lo=nu.min(), hi=nu.min())
        else:
            res.update(kind="unresolved", lo=nu.min(), hi=hi)
        return res
    # no significant negative point
    lo = pos.max() if len(pos) else nu.min()
    if allcr or (len(pos) < len(nu) and y[-1] <= 0):
        res.update(kind="unresolved", lo=lo, hi=nu.max())
    else:
        res.update(kind="none", lo=nu.max(), hi=nu.max())
    return res


FIT_HALF = 0.035      # densities within this of the first estimate enter the zero's fit
FIT_MIN_POINTS = 3       # a fit needs this many densities
FIT_NEAREST = 5          # and takes at least this many nearest ones when there are
FIT_SLOPE_SIGMAS = 3.0   # the fitted slope must differ from 0 by this many of its errors
QUAD_CHI2 = 2.0          # linear chi^2/dof above this (with >= 5 points): try a quadratic
BOOT = 2000              # bootstrap resamples of the replicas (a check of the error)


def _wls(x, y, w, deg):
    """Weighted least squares y ~ sum_k c_k x^k (k = 0..deg): coefficients, their
    covariance (from the weights alone) and chi^2."""
    X = np.vander(x, deg + 1, increasing=True)
    A = X.T @ (X * w[:, None])
    cov = np.linalg.inv(A)
    c = cov @ (X.T @ (w * y))
    r = y - X @ c
    return c, cov, float(np.sum(w * r * r))


def _root(c, x0=0.0):
    """The root of the polynomial c (increasing powers) nearest x0; NaN if none is real."""
    if len(c) == 2:
        return -c[0] / c[1] if c[1] != 0 else float("nan")
    a, b, cc = c[2], c[1], c[0]
    disc = b * b - 4 * a * cc
    if disc < 0 or a == 0:
        return float("nan")
    r = [(-b + sq) / (2 * a) for sq in (math.sqrt(disc), -math.sqrt(disc))]
    return min(r, key=lambda t: abs(t - x0))


def fit_zero(nu, reps, errs, center, boot=BOOT):
    """nu_bar from a weighted least-squares fit of y(nu) near its + to - zero.

    nu: the densities; reps[i]: the replica means at nu[i] (one value per seed);
    errs[i]: their in-run standard errors; center: the first estimate of the zero (the
    interpolated sign change).  The points within FIT_HALF of center are used, at least
    the FIT_NEAREST nearest (a coarse grid, or a shallow N1 as at e = 0.99), at least
    FIT_MIN_POINTS in all.  The variance of a point's mean is the replica scatter
    pooled over the fitted points (V / n_i; near the zero the scatter hardly changes
    with nu, and pooling gives V sum(n_i - 1) degrees of freedom instead of n_i - 1
    each) when they have 4 or more degrees of freedom, else the in-run errors
    (sum err^2 / n_i^2).  The fit is linear in nu; with 5 or more points and a linear
    chi^2/dof above QUAD_CHI2 a quadratic is used instead.  nu_bar is the root nearest
    center, its error the first-order propagation of the coefficients' covariance
    (for the line y = a + b x: var = (var_a + 2 x cov_ab + x^2 var_b) / b^2 at the
    root x), times sqrt(chi^2/dof) when that is above 1.  The zero counts only if the
    slope at the root is negative by more than FIT_SLOPE_SIGMAS of its error and the
    root lies within the fitted densities.  A bootstrap over the replicas (each
    point's seeds resampled with replacement, the fit repeated `boot` times, seed 0)
    gives a second error, err_boot (NaN with fewer than 3 replicas per point).
    Returns a dict (ok, nubar, err, err_boot, slope, slope_err, deg, points, lo, hi,
    chi2_dof, errors: 'scatter' or 'in-run', reason) or None when nothing can be
    fitted."""
    nu = np.asarray(nu, dtype=float)
    if not len(nu) or not math.isfinite(center):
        return None
    order = np.argsort(np.abs(nu - center))
    sel = [i for i in order if abs(nu[i] - center) <= FIT_HALF + 1e-12]
    if len(sel) < FIT_NEAREST:
        sel = list(order[:FIT_NEAREST])
    sel = sorted(sel, key=lambda i: nu[i])
    if len(sel) < FIT_MIN_POINTS:
        return None
    R = [np.asarray([v for v in reps[i] if math.isfinite(v)], dtype=float) for i in sel]
    E = [np.asarray([v for v, m in zip(errs[i], reps[i]) if math.isfinite(m)], dtype=float)
         for i in sel]
    if any(len(r) == 0 for r in R):
        return None
    n = np.array([len(r) for r in R], dtype=float)
    x = nu[sel] - center
    m = np.array([r.mean() for r in R])
    dof = float(np.sum(n - 1))
    if dof >= 4:
        V = sum(float(np.sum((r - r.mean()) ** 2)) for r in R) / dof
        var = V / n
        how = "scatter"
    else:
        var = np.array([float(np.sum(e ** 2)) / len(e) ** 2 if len(e) and np.all(np.isfinite(e))
                        else float("nan") for e in E])
        how = "in-run"
    if not np.all(np.isfinite(var)) or np.any(var <= 0):
        return None
    w = 1.0 / var

    def solve(ym, deg):
        c, cov, chi2 = _wls(x, ym, w, deg)
        return c, cov, chi2, _root(c)

    deg = 1
    c, cov, chi2, r = solve(m, 1)
    k = len(sel)
    if k >= 5 and chi2 / (k - 2) > QUAD_CHI2:
        c2, cov2, chi22, r2 = solve(m, 2)
        if math.isfinite(r2):
            deg, c, cov, chi2, r = 2, c2, cov2, chi22, r2
    ndof = k - (deg + 1)
    chi2_dof = chi2 / ndof if ndof > 0 else float("nan")
    infl = math.sqrt(chi2_dof) if math.isfinite(chi2_dof) and chi2_dof > 1 else 1.0
    res = {"ok": False, "nubar": float("nan"), "err": float("nan"), "err_boot": float("nan"),
           "slope": float("nan"), "slope_err": float("nan"), "deg": deg, "points": k,
           "lo": float(nu[sel[0]]), "hi": float(nu[sel[-1]]), "chi2_dof": chi2_dof,
           "errors": how, "reason": ""}
    if not math.isfinite(r):
        res["reason"] = "the fit has no real root"
        return res
    g = np.array([r ** j for j in range(deg + 1)])           # d y / d c at the root
    dpoly = np.array([j * r ** (j - 1) if j else 0.0 for j in range(deg + 1)])
    slope = float(dpoly @ c)
    slope_err = float(math.sqrt(dpoly @ cov @ dpoly)) * infl
    res.update(slope=slope, slope_err=slope_err)
    if slope == 0:
        res["reason"] = "zero slope"
        return res
    err = math.sqrt(float(g @ cov @ g)) / abs(slope) * infl
    res.update(nubar=center + r, err=err)
    if not (slope < 0 and -slope > FIT_SLOPE_SIGMAS * slope_err):
        res["reason"] = "slope %.3g +- %.3g not significantly negative" % (slope, slope_err)
    elif not (x[0] <= r <= x[-1]):
        res["reason"] = "root outside the fitted densities %g..%g" % (res["lo"], res["hi"])
    else:
        res["ok"] = True
    if boot and np.all(n >= 3):
        rng = np.random.default_rng(0)
        mb = np.array([rr[rng.integers(0, len(rr), (boot, len(rr)))].mean(axis=1) for rr in R])
        X = np.vander(x, deg + 1, increasing=True)
        cb = cov @ (X.T @ (w[:, None] * mb))              # (deg + 1, boot): every refit at once
        if deg == 1:
            with np.errstate(divide="ignore", invalid="ignore"):
                roots = -cb[0] / cb[1]
        else:
            roots = np.array([_root(cb[:, j], r) for j in range(boot)])
        roots = roots[np.isfinite(roots)]
        if len(roots) > boot // 2:
            res["err_boot"] = float(np.std(roots, ddof=1))
    return res


def crossings(nu, y, s):
    """Every + to - sign change between neighbours in nu: (nubar, err, nu1, nu2)."""
    res = []
    for i in range(len(nu) - 1):
        y1, y2 = y[i], y[i + 1]
        if y1 > 0 and y2 < 0:
            d = nu[i + 1] - nu[i]
            D = y1 - y2
            nb = nu[i] + y1 * d / D
            s1 = s[i] if math.isfinite(s[i]) else 0.0
            s2 = s[i + 1] if math.isfinite(s[i + 1]) else 0.0
            err = d / D ** 2 * math.sqrt(y2 ** 2 * s1 ** 2 + y1 ** 2 * s2 ** 2)
            res.append((nb, err, nu[i], nu[i + 1]))
    return res


def write_csv(path, header, rows):
    with open(path, "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(header)
        for r in rows:
            w.writerow([("%.10g" % v) if isinstance(v, float) else v for v in r])


def new_fig(ncols=1):
    fig, ax = plt.subplots(1, ncols, figsize=SIZE, dpi=DPI)
    return fig, ax


def save(fig, path):
    fig.savefig(path, dpi=DPI)
    plt.close(fig)


def colors(n):
    cmap = plt.get_cmap("viridis")
    return [cmap(0.9 * i / max(1, n - 1)) for i in range(n)]


def pick_e(d, want):
    if not d.es:
        return None
    if want is None:
        want = 0.7
    return min(d.es, key=lambda e: abs(e - want))


def legend_right(fig, ax, **kw):
    """A legend right of the axes, outside the data."""
    h, l = ax.get_legend_handles_labels()
    if h:
        ax.legend(h, l, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0,
                  fontsize=kw.get("fontsize", 9), frameon=False)


def fit_limits(vals, pad=0.05, floor=None, ceil=None):
    v = np.asarray([x for x in vals if math.isfinite(x)], dtype=float)
    if not len(v):
        return None
    lo, hi = v.min(), v.max()
    w = hi - lo if hi > lo else max(abs(hi), 1e-3)
    lo, hi = lo - pad * w, hi + pad * w
    if floor is not None:
        lo = max(lo, floor)
    if ceil is not None:
        hi = min(hi, ceil)
    return lo, hi


def grid_shape(n):
    cols = 1 if n == 1 else 2 if n <= 4 else 3 if n <= 9 else 4
    return int(math.ceil(n / cols)), cols


def small_multiples(n, title, sharey=True):
    rows, cols = grid_shape(n)
    fig, axs = plt.subplots(rows, cols, figsize=SIZE, dpi=DPI, sharex=True, sharey=sharey,
                            squeeze=False)
    flat = list(axs.ravel())
    for a in flat[n:]:
        a.set_visible(False)
    fig.suptitle(title, fontsize=11)
    return fig, flat[:n], rows, cols


def label_outer(axes, rows, cols, xlabel, ylabel):
    n = len(axes)
    for i, a in enumerate(axes):
        r, c = divmod(i, cols)
        a.tick_params(labelsize=7)
        if c == 0:
            a.set_ylabel(ylabel, fontsize=8)
        if r == rows - 1 or i + cols >= n:
            a.set_xlabel(xlabel, fontsize=8)
            a.xaxis.set_tick_params(labelbottom=True)


# ---------------------------------------------------------------- figures

def fig2a(d, out):
    es = [e for e in d.es if len(d.series(e, "N1")[0]) >= 1]
    if not es:
        return None
    fig = plt.figure(figsize=SIZE, dpi=DPI)
    ax = fig.add_axes([0.09, 0.10, 0.50, 0.80])
    dense = fig.add_axes([0.66, 0.10, 0.20, 0.80])
    rows = []
    unsteady = False
    allnu, dense_nu, dense_y = [], [], []
    for e, c in zip(es, colors(len(es))):
        nu, m, s = d.series(e, "N1")
        allnu += list(nu)
        ax.errorbar(nu, m, yerr=s, fmt="o-", ms=3, lw=1, capsize=2, color=c, label="e = %g" % e)
        lim = DILUTE * (1 - e * e)
        stat = [d.stationary(e, x) for x in nu]
        bad = np.array([not x for x in stat], dtype=bool)
        if bad.any():
            unsteady = True
            for a_ in (ax, dense):
                a_.plot(nu[bad], m[bad], "o", ms=8, mfc="none", mec="r", zorder=6)
        sel = nu >= 0.55
        if sel.any():
            dense.errorbar(nu[sel], m[sel], yerr=s[sel], fmt="o-", ms=3, lw=1, capsize=2,
                           color=c)
            dense_nu += list(nu[sel])
            dense_y += list(m[sel] - s[sel]) + list(m[sel] + s[sel])
        for a, b, cc, st in zip(nu, m, s, stat):
            rows.append([e, a, b, cc, lim, int(st)])
    xl = fit_limits(allnu, floor=0.0)
    ax.set_xlim(*xl)
    for e, c in zip(es, colors(len(es))):   # the dilute limits as arrows on the left axis
        ax.plot([xl[0]], [DILUTE * (1 - e * e)], marker=">", ms=9, color=c, clip_on=False,
                zorder=5)
    ax.axhline(0, color="k", lw=0.8)
    ax.set_xlabel(r"area fraction $\nu$")
    ax.set_ylabel(r"$\mathcal{N}_1$")
    ax.set_title(r"Fig. 2a: $\mathcal{N}_1(\nu)$; $\blacktriangleright$: dilute limit "
                 r"$1.0448(1-e^2)$", fontsize=10)
    if dense_nu:
        dense.axhline(0, color="k", lw=0.8)
        dense.set_xlim(*fit_limits(dense_nu))
        dense.set_ylim(*fit_limits(dense_y + [0.0]))
        dense.set_title(r"dense: $\nu \geq 0.55$", fontsize=9)
        dense.set_xlabel(r"$\nu$")
        dense.tick_params(labelsize=8)
    else:
        dense.set_visible(False)
    if unsteady:
        ax.plot([], [], "o", ms=8, mfc="none", mec="r", label="not steady (drift)")
    h, l = ax.get_legend_handles_labels()
    fig.legend(h, l, loc="upper left", bbox_to_anchor=(0.87, 0.90), fontsize=8, frameon=False)
    save(fig, os.path.join(out, "fig2a.png"))
    write_csv(os.path.join(out, "fig2a.csv"),
              ["e", "nu", "N1", "N1_stderr", "N1_dilute_limit", "stationary"], rows)
    return "fig2a"


def fig2b(d, out, want_e=None):
    e = pick_e(d, want_e)
    if e is None or not d.has("N1_k"):
        return None
    fig, ax = new_fig()
    fig.subplots_adjust(right=0.80)
    table = {}
    for q, mk, lab in (("N1", "o-", r"$\mathcal{N}_1$"), ("N1_k", "s--", r"$\mathcal{N}_1^k$"),
                       ("N1_c", "^-.", r"$\mathcal{N}_1^c$")):
        nu, m, s = d.series(e, q)
        ax.errorbar(nu, m, yerr=s, fmt=mk, ms=4, capsize=2, label=lab)
        for a, b, c in zip(nu, m, s):
            table.setdefault(a, {})[q] = (b, c)
    ax.axhline(0, color="k", lw=0.8)
    ax.set_xlim(*fit_limits(list(table)))
    ax.set_xlabel(r"area fraction $\nu$")
    ax.set_ylabel("first normal stress difference")
    ax.set_title(r"Fig. 2b: total, kinetic and collisional $\mathcal{N}_1$ at e = %g" % e,
                 fontsize=11)
    legend_right(fig, ax)
    save(fig, os.path.join(out, "fig2b.png"))
    rows = []
    for nu in sorted(table):
        r = [e, nu]
        for q in ("N1", "N1_k", "N1_c"):
            r += list(table[nu].get(q, (float("nan"), float("nan"))))
        rows.append(r)
    write_csv(os.path.join(out, "fig2b.csv"),
              ["e", "nu", "N1", "N1_stderr", "N1_k", "N1_k_stderr", "N1_c", "N1_c_stderr"], rows)
    return "fig2b"


def zero_of(d, e, q):
    """classify_zero of q(nu) at e, refined by fit_zero where a sign change is seen.

    The first estimate is the interpolated + to - change of the means (the resolved
    one, else the first in the bracket, else the first anywhere).  Where the fit
    accepts its zero (significant negative slope, root inside the fitted densities),
    the result is `resolved` with the fit's nubar and err (method `fit`; the fit's
    err_boot, points, chi2_dof, deg and errors kept): this resolves zeros that the
    neighbour rule cannot, e.g. several densities each within 2 sigma of 0 on a
    significant common slope.  Otherwise classify_zero's result stands (method
    `interpolation` when resolved)."""
    nu, m, s = d.series(e, q)
    if len(nu) < 2:
        return None
    z = classify_zero(nu, m, s)
    z.update(method="interpolation" if z["kind"] == "resolved" else "", fit=None)
    if z["kind"] in ("resolved", "unresolved"):
        cr = crossings(nu, m, s)
        inb = [c for c in cr if math.isfinite(z["lo"]) and c[2] >= z["lo"] and c[3] <= z["hi"]]
        center = z["nubar"] if z["kind"] == "resolved" else (inb or cr or [(float("nan"),)])[0][0]
        reps = [d.replicas(e, v, q) for v in nu]
        fz = fit_zero(nu, [r[0] for r in reps], [r[1] for r in reps], center)
        z["fit"] = fz
        if fz and fz["ok"]:
            z.update(kind="resolved", nubar=fz["nubar"], err=fz["err"], method="fit")
    return z, (nu.min(), nu.max())


def zeros(d):
    """{q: {e: (zero_of dict, (nu min, nu max))}} for q in N1, N1_c."""
    res = {}
    for q in ("N1", "N1_c"):
        res[q] = {}
        for e in d.es:
            z = zero_of(d, e, q)
            if z:
                res[q][e] = z
    return res


def split_by_count(rows):
    """{N: rows} (N as in table.csv's N column; '' when unknown)."""
    out = {}
    for r in rows:
        n = _f(r.get("N"))
        out.setdefault(int(n) if math.isfinite(n) else "", []).append(r)
    return out


def main_count(by_n):
    """The N with the most (e, nu) grid points (ties: the larger N)."""
    def key(n):
        g = {(r.get("e"), r.get("nu")) for r in by_n[n]}
        return (len(g), n if isinstance(n, int) else -1)
    return max(by_n, key=key)


# The paper's nu_bar (N1 = 0; Alam & Luding 2003, section III.A and Fig. 3): 0.725 at
# e = 0.7, 0.67 at e = 0.9, ~0.62 as e -> 1 (drawn at e = 1).
PAPER_NUBAR = ((0.7, 0.725), (0.9, 0.67), (1.0, 0.62))
N_MARKERS = ("s", "D", "v", "p", "h")


def fig3(d, out, zs, by_n=None):
    """Zeros of N1 and N1_c in the (nu, e) plane.  zs: zeros() of the main system size;
    by_n: {N: zeros()} of other sizes (drawn as extra N1 markers, shifted in e so the
    bars do not overlap).  The paper's values are marked as red stars."""
    rows = []
    fig, ax = new_fig()
    fig.subplots_adjust(right=0.70, bottom=0.16)
    xs, ys = [], []
    notes = set()
    main_n = (by_n or {}).get("_main", "")
    sets = [(main_n, zs, True)] + [(n, z, False) for n, z in sorted(
        ((k, v) for k, v in (by_n or {}).items() if k != "_main"), key=lambda t: str(t[0]))]
    for si, (nval, zsn, is_main) in enumerate(sets):
        for q, mk, ls, lab in (("N1_c", "o", "-", r"$\mathcal{N}_1^c$"),
                               ("N1", "^", "--", r"$\mathcal{N}_1$")):
            if not is_main and q != "N1":
                for e, (z, (lo, hi)) in sorted(zsn.get(q, {}).items()):
                    rows.append(_fig3_row(q, nval, e, z, lo, hi))
                continue
            res, unres, none = [], [], []
            for e, (z, (lo, hi)) in sorted(zsn.get(q, {}).items()):
                rows.append(_fig3_row(q, nval, e, z, lo, hi))
                ys.append(e)
                if z["kind"] == "resolved":
                    res.append((z["nubar"], e, z["err"]))
                    xs += [z["nubar"] - z["err"], z["nubar"] + z["err"]]
                elif z["kind"] == "unresolved":
                    unres.append(((z["lo"] + z["hi"]) / 2, e, (z["hi"] - z["lo"]) / 2))
                    xs += [z["lo"], z["hi"]]
                else:
                    x = hi if z["kind"] == "none" else lo
                    none.append((z["kind"], x, e))
                    xs += [x - 0.02, x + 0.02]
            nlab = (", N = %s" % nval) if nval != "" and len(sets) > 1 else ""
            if not is_main:
                if res:
                    a = np.array(res)
                    mk2 = N_MARKERS[(si - 1) % len(N_MARKERS)]
                    ax.errorbar(a[:, 0], a[:, 1] + 0.008 * (si if si % 2 else -si), xerr=a[:, 2],
                                fmt=mk2, ms=5, capsize=2, color="C%d" % (si - 1), mfc="w",
                                lw=1, label="zero of %s%s" % (lab, nlab))
                continue
            if res:
                a = np.array(res)
                ax.errorbar(a[:, 0], a[:, 1], xerr=a[:, 2], fmt=mk + ls, ms=7, capsize=3,
                            color="k", mfc="k" if q == "N1_c" else "w", lw=1,
                            label="zero of %s%s" % (lab, nlab))
            if unres:
                a = np.array(unres)
                ax.errorbar(a[:, 0], a[:, 1], xerr=a[:, 2], fmt=mk, ms=7, capsize=5,
                            color="0.45", mfc="w", elinewidth=2.5, alpha=0.9,
                            label="%s: unresolved, bracket" % lab)
                notes.add("unresolved")
            for kind, x, e in none:
                if kind == "none":
                    ax.annotate("", xy=(x + 0.015, e), xytext=(x, e),
                                arrowprops=dict(arrowstyle="->", color="r"))
                    ax.plot([x], [e], marker=mk, mfc="none", mec="r", ms=7)
                    notes.add("none")
                else:
                    ax.annotate("", xy=(x - 0.015, e), xytext=(x, e),
                                arrowprops=dict(arrowstyle="->", color="b"))
                    notes.add("below")
    if not rows:
        plt.close(fig)
        return None
    pe = [(e, nb) for e, nb in PAPER_NUBAR]
    ax.plot([nb for _, nb in pe], [e for e, _ in pe], "*", color="r", ms=12, mfc="none",
            mew=1.3, zorder=5, label="paper: zero of %s\n(0.725, 0.67; 0.62 as e$\\to$1)"
            % r"$\mathcal{N}_1$")
    ax.annotate(r"e$\to$1", xy=(0.62, 1.0), xytext=(6, -3), textcoords="offset points",
                fontsize=8, color="r")
    xs += [nb for _, nb in pe]
    ys += [e for e, _ in pe]
    ax.set_xlim(*fit_limits(xs, pad=0.06))
    ax.set_ylim(*fit_limits(ys, pad=0.08))
    ax.set_xlabel(r"area fraction $\nu$")
    ax.set_ylabel("coefficient of restitution e")
    ax.text(0.02, 0.02, r"$\mathcal{N}_1 > 0$", fontsize=12, transform=ax.transAxes)
    ax.text(0.98, 0.02, r"$\mathcal{N}_1 < 0$", fontsize=12, transform=ax.transAxes,
            ha="right")
    ax.set_title(r"Fig. 3: sign change of $\mathcal{N}_1$ in the ($\nu$, e) plane", fontsize=11)
    if "none" in notes:
        ax.plot([], [], ">", color="r", mfc="none", label="no sign change\nup to the densest point")
    if "below" in notes:
        ax.plot([], [], "<", color="b", label="negative already\nat the most dilute point")
    legend_right(fig, ax, fontsize=8)
    fig.text(0.02, 0.02, r"$\bar\nu$ $\pm$ 1 standard error: weighted linear fit of the replica "
             "means near the zero (fig3.csv: method, points, chi2/dof, bootstrap error)."
             + ("\nUnresolved: the means are within 2 standard errors of 0 between the bracket "
                "ends and no fit resolves the zero; no zero is drawn." if "unresolved" in notes
                else ""), fontsize=7.5, va="bottom")
    save(fig, os.path.join(out, "fig3.png"))
    write_csv(os.path.join(out, "fig3.csv"),
              ["quantity", "N", "e", "kind", "nu_bar", "nu_bar_stderr", "nu_lo", "nu_hi",
               "sign_changes", "sign_changes_in_bracket", "nu_range", "method",
               "fit_points", "fit_nu_lo", "fit_nu_hi", "fit_degree", "fit_chi2_dof",
               "fit_errors", "fit_slope", "fit_slope_stderr", "nu_bar_bootstrap_stderr",
               "fit_nu_bar", "fit_nu_bar_stderr", "fit_note"], rows)
    return "fig3"


def _fig3_row(q, nval, e, z, lo, hi):
    fz = z.get("fit") or {}
    nan = float("nan")
    return [q, nval, e, z["kind"], z["nubar"], z["err"], z["lo"], z["hi"],
            z["changes"], z["in_bracket"], "%g..%g" % (lo, hi), z.get("method", ""),
            fz.get("points", ""), fz.get("lo", nan), fz.get("hi", nan), fz.get("deg", ""),
            fz.get("chi2_dof", nan), fz.get("errors", ""), fz.get("slope", nan),
            fz.get("slope_err", nan), fz.get("err_boot", nan), fz.get("nubar", nan),
            fz.get("err", nan), fz.get("reason", "")]


def fig6(d, out, want_e=None):
    e = pick_e(d, want_e)
    if e is None or not d.has("f_p") or not d.has("f_mu"):
        return None
    fig, (a1, a2) = new_fig(2)
    nu_p, fp, sp = d.series(e, "f_p")
    nu_m, fm, sm = d.series(e, "f_mu")
    xl = fit_limits(list(nu_p) + list(nu_m), floor=0.0)
    grid = np.linspace(max(0.005, xl[0]), min(0.85, xl[1]), 200)
    a1.errorbar(nu_p, fp, yerr=sp, fmt="o", ms=4, capsize=2, label="simulation")
    a1.plot(grid, [fp_theory(x, e) for x in grid], "-", label=r"$\nu[1+(1+e)\nu g]$, $g$ Henderson")
    a2.errorbar(nu_m, fm, yerr=sm, fmt="s", ms=4, capsize=2, color="C1", label="simulation")
    a2.plot(grid, [fmu_theory(x) for x in grid], "-", color="C2",
            label=r"appendix $f_\mu(\nu)$ (elastic Enskog)")
    theory.draw_fmu_inelastic(a2, e, grid)  # inelastic (Grad-corrected) f_mu
    for a, lab in ((a1, r"$f_p = p/\rho_p T$"), (a2, r"$f_\mu = \mu/\rho_p\sigma\sqrt{T}$")):
        a.set_yscale("log")
        a.set_xlim(*xl)
        a.set_xlabel(r"area fraction $\nu$")
        a.set_ylabel(lab)
        a.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.14), frameon=False)
    fig.suptitle("Fig. 6: pressure and viscosity functions at e = %g" % e)
    fig.subplots_adjust(left=0.09, right=0.97, bottom=0.26, top=0.90, wspace=0.3)
    save(fig, os.path.join(out, "fig6.png"))
    rows = []
    mu_by = {a: (b, c) for a, b, c in zip(nu_m, fm, sm)}
    for a, b, c in zip(nu_p, fp, sp):
        m = mu_by.get(a, (float("nan"), float("nan")))
        rows.append([e, a, b, c, fp_theory(a, e), m[0], m[1], fmu_theory(a)])
    write_csv(os.path.join(out, "fig6.csv"),
              ["e", "nu", "f_p", "f_p_stderr", "f_p_theory", "f_mu", "f_mu_stderr",
               "f_mu_theory"], rows)
    return "fig6"


def fig9(d, out, zs):
    if not d.has("theta_av"):
        return None
    es = [e for e in d.es if len(d.series(e, "theta_av")[0])]
    if not es:
        return None
    fig, axs, nr, nc = small_multiples(
        len(es), "Fig. 9: mean collision angle per e; dashed: $-45^\\circ$\n"
                 r"$\mathcal{N}_1 = 0$: grey band $\bar\nu \pm \sigma$ (resolved), "
                 r"hatched: bracket (unresolved)")
    rows = []
    allnu = []
    for ax, e in zip(axs, es):
        nu, m, s = d.series(e, "theta_av")
        allnu += list(nu)
        ax.errorbar(nu, m, yerr=s, fmt="o-", ms=3, lw=1, capsize=1.5, color="C0")
        ax.axhline(-45, color="k", lw=0.8, ls="--")
        z = zs.get("N1", {}).get(e, (None, None))[0]
        nb = float("nan")
        if z and z["kind"] == "resolved":
            nb = z["nubar"]
            ax.axvspan(nb - z["err"], nb + z["err"], color="0.6", alpha=0.5, lw=0)
            ax.axvline(nb, color="0.3", lw=1)
        elif z and z["kind"] == "unresolved":
            ax.axvspan(z["lo"], z["hi"], facecolor="none", edgecolor="0.5", hatch="///", lw=0)
        ax.set_title("e = %g" % e, fontsize=8, pad=2)
        for a, b, cc in zip(nu, m, s):
            rows.append([e, a, b, cc, nb, z["kind"] if z else ""])
    axs[0].set_xlim(*fit_limits(allnu))
    label_outer(axs, nr, nc, r"area fraction $\nu$", r"$\theta_{av}$ (deg)")
    fig.subplots_adjust(left=0.09, right=0.98, bottom=0.09, top=0.87, hspace=0.35, wspace=0.08)
    save(fig, os.path.join(out, "fig9.png"))
    write_csv(os.path.join(out, "fig9.csv"),
              ["e", "nu", "theta_av", "theta_av_stderr", "nu_bar_N1", "N1_zero_kind"], rows)
    return "fig9"


def relax_point(n1, sn1, p, sp, mu, smu):
    R = n1 * p / mu
    sR = math.sqrt((p / mu * sn1) ** 2 + (n1 / mu * sp) ** 2 + (n1 * p / mu ** 2 * smu) ** 2)
    if abs(R) <= 1:
        s = math.sqrt(1 - R * R)
        x = -R / (1 + s)
        sx = sR / (s * (1 + s)) if s > 0 else float("inf")
    else:
        x, sx = float("nan"), float("nan")
    t1, t2 = 0.3211 * mu / p, 0.58775 * mu / p
    R_js = 4 * t1 / (2 * (1 + t1 * t1) + t2 * (1 + t1 - t2))
    return R, sR, x, sx, -R / 2, sR / 2, R_js


def fig_relax(d, out):
    if not (d.has("N1") and d.has("p") and d.has("mu")):
        return None
    rows = []
    per_e = []
    for e in d.es:
        nus = sorted(k[1] for k in d.groups if k[0] == e)
        pts = []
        for nu in nus:
            n1, sn1, _ = d.value(e, nu, "N1")
            p, sp, _ = d.value(e, nu, "p")
            mu, smu, _ = d.value(e, nu, "mu")
            if not all(math.isfinite(v) for v in (n1, p, mu)) or mu == 0:
                continue
            sn1, sp, smu = (v if math.isfinite(v) else 0.0 for v in (sn1, sp, smu))
            r = relax_point(n1, sn1, p, sp, mu, smu)
            pts.append((nu,) + r)
            rows.append([e, nu, n1, mu / p] + list(r))
        if pts:
            per_e.append((e, np.array(pts, dtype=float)))
    if not per_e:
        return None
    fig, axs, nr, nc = small_multiples(
        len(per_e), r"Section IV: $R = \mathcal{N}_1 p/\mu$ (dots), eq. 15's "
                    r"$\alpha\tau = -R/(1+\sqrt{1-R^2})$ (squares, $1/\gamma$), "
                    r"Jin-Slemrod $R$ (dotted)")
    allnu = []
    for ax, (e, a) in zip(axs, per_e):
        allnu += list(a[:, 0])
        for y in (-1, 1):
            ax.axhline(y, color="0.6", lw=0.7, ls="--")
        ax.axhline(0, color="k", lw=0.7)
        ax.errorbar(a[:, 0], a[:, 1], yerr=a[:, 2], fmt="o", ms=3, capsize=1.5, color="C0",
                    label=r"$R$")
        ok = np.isfinite(a[:, 3])
        if ok.any():
            ax.errorbar(a[ok, 0], a[ok, 3], yerr=a[ok, 4], fmt="s", ms=3, mfc="w", capsize=1.5,
                        color="C3", label=r"$\alpha\tau$")
        ax.plot(a[:, 0], a[:, 7], ":", color="C2", lw=1.2, label="Jin-Slemrod $R$")
        ax.set_title("e = %g" % e, fontsize=8, pad=2)
    axs[0].set_xlim(*fit_limits(allnu))
    ys = [v for _, a in per_e for v in list(a[:, 1]) + list(a[:, 7])
          + [x for x in a[:, 3] if math.isfinite(x)]]
    yl = fit_limits([max(-3.0, min(3.0, v)) for v in ys] + [-1.05, 1.05])
    axs[0].set_ylim(*yl)
    label_outer(axs, nr, nc, r"area fraction $\nu$", "")
    h, l = axs[0].get_legend_handles_labels()
    fig.legend(h, l, loc="lower center", ncol=3, fontsize=8, frameon=False)
    fig.subplots_adjust(left=0.07, right=0.98, bottom=0.13, top=0.90, hspace=0.35, wspace=0.08)
    save(fig, os.path.join(out, "relaxation.png"))
    write_csv(os.path.join(out, "relaxation.csv"),
              ["e", "nu", "N1", "mu_over_p", "R", "R_stderr", "alpha_tau", "alpha_tau_stderr",
               "jeffreys_tau1_minus_tau2_over_1_plus_tau1sq",
               "jeffreys_stderr", "R_jin_slemrod"], rows)
    return "relaxation"


def make_all(rows, out, want_e=None, partial=False):
    os.makedirs(out, exist_ok=True)
    d = Data(rows, partial=partial)
    # the zeros per system size: several N (a size study) would otherwise be pooled as
    # replicas; the N with the most grid points gives zs (fig3's main line, fig9, the
    # printed nu_bar), the others are drawn as extra markers in fig3
    by_rows = split_by_count(rows)
    by_n = None
    if len(by_rows) > 1:
        mn = main_count(by_rows)
        zs = zeros(Data(by_rows[mn], partial=partial))
        by_n = {n: zeros(Data(r, partial=partial)) for n, r in by_rows.items() if n != mn}
        by_n["_main"] = mn
    else:
        zs = zeros(d)
    made = []
    for f in (lambda: fig2a(d, out), lambda: fig2b(d, out, want_e), lambda: fig3(d, out, zs, by_n),
              lambda: fig6(d, out, want_e), lambda: fig9(d, out, zs), lambda: fig_relax(d, out),
              lambda: theory.fig_grad(d, out), lambda: crystal_map.figure(rows, out)):
        name = f()
        if name:
            made.append(name)
    return made, d, zs
