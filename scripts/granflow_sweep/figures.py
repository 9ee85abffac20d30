"""figures: the paper's Figs. 2a, 2b, 3, 6, 9 and the section-IV relaxation parameter.

Every figure is a PNG of 800 x 600 pixels (8 x 6 inches at 100 dpi, Agg backend)
with the table behind it as a CSV of the same name beside it.

Replicas (points that differ only in run.seed or another axis besides nu and e)
are combined: mean of the replica means, standard error sqrt(sum s_i^2)/n.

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
compared with s1 and s2; when it is not, the CSV still gives nu1, nu2 (the
bracket, a safe bound) and the table says how many sign changes were seen (more
than one + to - change means noise or a non-monotonic curve; the first one
from the dilute side is plotted).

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
DILUTE = 1.0448           # N1 = 1.0448 (1 - e^2), Goldhirsch & Sela (paper eq. 10)


# Henderson's g and the appendix's elastic f_mu: theory.py (beside Grad's inelastic theory)
from . import theory  # noqa: E402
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
        err = math.sqrt(sum(b * b for _, b in ok)) / n
        return mean, err, n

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


# ---------------------------------------------------------------- figures

def fig2a(d, out):
    es = [e for e in d.es if len(d.series(e, "N1")[0]) >= 1]
    if not es:
        return None
    fig, ax = new_fig()
    fig.subplots_adjust(top=0.92)
    rows = []
    ins = fig.add_axes([0.56, 0.50, 0.33, 0.33])
    unsteady = False
    for e, c in zip(es, colors(len(es))):
        nu, m, s = d.series(e, "N1")
        ax.errorbar(nu, m, yerr=s, fmt="o-", ms=4, capsize=2, color=c, label="e = %g" % e)
        lim = DILUTE * (1 - e * e)
        ax.plot([0.004], [lim], marker=">", ms=11, color=c, clip_on=False, zorder=5)
        stat = [d.stationary(e, x) for x in nu]
        bad = np.array([not x for x in stat], dtype=bool)
        if bad.any():
            unsteady = True
            for a_ in (ax, ins):
                a_.plot(nu[bad], m[bad], "o", ms=9, mfc="none", mec="r", zorder=6)
        sel = nu >= 0.55
        if sel.any():
            ins.errorbar(nu[sel], m[sel], yerr=s[sel], fmt="o-", ms=3, capsize=2, color=c)
        for a, b, cc, st in zip(nu, m, s, stat):
            rows.append([e, a, b, cc, lim, int(st)])
    ins.axhline(0, color="k", lw=0.8)
    ins.set_xlabel(r"$\nu$ (dense limit)", fontsize=8)
    ins.tick_params(labelsize=8)
    if unsteady:
        ax.plot([], [], "o", ms=9, mfc="none", mec="r", label="not steady (drift)")
    ax.axhline(0, color="k", lw=0.8)
    ax.set_xlim(0, 0.9)
    ax.set_xlabel(r"area fraction $\nu$")
    ax.set_ylabel(r"$\mathcal{N}_1$")
    ax.set_title(r"Fig. 2a: $\mathcal{N}_1(\nu)$; arrows: dilute limit $1.0448(1-e^2)$", fontsize=11)
    ax.legend(loc="lower left", fontsize=9)
    save(fig, os.path.join(out, "fig2a.png"))
    write_csv(os.path.join(out, "fig2a.csv"),
              ["e", "nu", "N1", "N1_stderr", "N1_dilute_limit", "stationary"], rows)
    return "fig2a"


def fig2b(d, out, want_e=None):
    e = pick_e(d, want_e)
    if e is None or not d.has("N1_k"):
        return None
    fig, ax = new_fig()
    table = {}
    for q, mk, lab in (("N1", "o-", r"$\mathcal{N}_1$"), ("N1_k", "s--", r"$\mathcal{N}_1^k$"),
                       ("N1_c", "^-.", r"$\mathcal{N}_1^c$")):
        nu, m, s = d.series(e, q)
        ax.errorbar(nu, m, yerr=s, fmt=mk, ms=4, capsize=2, label=lab)
        for a, b, c in zip(nu, m, s):
            table.setdefault(a, {})[q] = (b, c)
    ax.axhline(0, color="k", lw=0.8)
    ax.set_xlabel(r"area fraction $\nu$")
    ax.set_ylabel("first normal stress difference")
    ax.set_title(r"Fig. 2b: total, kinetic and collisional $\mathcal{N}_1$ at e = %g" % e)
    ax.legend()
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


def zeros(d):
    """{q: {e: (crossing list, nu range)}} for q in N1, N1_c."""
    res = {}
    for q in ("N1", "N1_c"):
        res[q] = {}
        for e in d.es:
            nu, m, s = d.series(e, q)
            if len(nu) >= 2:
                res[q][e] = (crossings(nu, m, s), (nu.min(), nu.max()))
    return res


def fig3(d, out, zs):
    rows = []
    fig, ax = new_fig()
    any_pt = False
    for q, mk, lab in (("N1_c", "o", r"zeros of $\mathcal{N}_1^c$"),
                       ("N1", "^", r"zeros of $\mathcal{N}_1$")):
        pts = []
        for e, (cr, (lo, hi)) in sorted(zs.get(q, {}).items()):
            if cr:
                nb, err, n1, n2 = cr[0]
                pts.append((nb, e, err))
                rows.append([q, e, nb, err, n1, n2, len(cr), "%g..%g" % (lo, hi)])
            else:
                rows.append([q, e, float("nan"), float("nan"), float("nan"), float("nan"), 0,
                             "%g..%g" % (lo, hi)])
        if pts:
            any_pt = True
            a = np.array(pts)
            ax.errorbar(a[:, 0], a[:, 1], xerr=a[:, 2], fmt=mk + ("-" if q == "N1_c" else "--"),
                        ms=7, capsize=3, label=lab,
                        mfc=("k" if q == "N1_c" else "none"), color="k")
    if not rows:
        plt.close(fig)
        return None
    ax.set_xlabel(r"area fraction $\nu$")
    ax.set_ylabel("coefficient of restitution e")
    ax.set_xlim(0.5, 0.85)
    ax.set_ylim(0.25, 1.02)
    ax.text(0.53, 0.55, r"$\mathcal{N}_1 > 0$", fontsize=13)
    ax.text(0.79, 0.55, r"$\mathcal{N}_1 < 0$", fontsize=13)
    # restitutions without a sign change inside the measured densities
    for q, mk in (("N1_c", "o"), ("N1", "^")):
        for e, (cr, (lo, hi)) in sorted(zs.get(q, {}).items()):
            if not cr:
                ax.annotate("", xy=(hi + 0.02, e), xytext=(hi, e),
                            arrowprops=dict(arrowstyle="->", color="r"))
                ax.plot([hi], [e], marker=mk, mfc="none", mec="r", ms=7)
                if q == "N1":
                    ax.text(hi - 0.006, e + 0.025, "no sign change up to %g" % hi,
                            fontsize=8, color="r", ha="right", va="center")
    ax.set_title(r"Fig. 3: sign change of $\mathcal{N}_1$ in the ($\nu$, e) plane")
    if any_pt:
        ax.legend(loc="upper right", fontsize=9)
    else:
        ax.text(0.55, 0.6, "no sign change inside the measured densities", fontsize=11)
    save(fig, os.path.join(out, "fig3.png"))
    write_csv(os.path.join(out, "fig3.csv"),
              ["quantity", "e", "nu_bar", "nu_bar_stderr", "nu_below", "nu_above",
               "sign_changes", "nu_range"], rows)
    return "fig3"


def fig6(d, out, want_e=None):
    e = pick_e(d, want_e)
    if e is None or not d.has("f_p") or not d.has("f_mu"):
        return None
    fig, (a1, a2) = new_fig(2)
    nu_p, fp, sp = d.series(e, "f_p")
    nu_m, fm, sm = d.series(e, "f_mu")
    grid = np.linspace(0.01, 0.85, 200)
    a1.errorbar(nu_p, fp, yerr=sp, fmt="o", ms=4, capsize=2, label="simulation")
    a1.plot(grid, [fp_theory(x, e) for x in grid], "-", label=r"$\nu[1+(1+e)\nu g]$, $g$ Henderson")
    a2.errorbar(nu_m, fm, yerr=sm, fmt="s", ms=4, capsize=2, color="C1", label="simulation")
    a2.plot(grid, [fmu_theory(x) for x in grid], "-", color="C2",
            label=r"appendix $f_\mu(\nu)$ (elastic Enskog)")
    theory.draw_fmu_inelastic(a2, e, grid)  # inelastic (Grad-corrected) f_mu
    for a, lab in ((a1, r"$f_p = p/\rho_p T$"), (a2, r"$f_\mu = \mu/\rho_p\sigma\sqrt{T}$")):
        a.set_yscale("log")
        a.set_xlabel(r"area fraction $\nu$")
        a.set_ylabel(lab)
        a.legend(fontsize=8, loc="upper left")
    fig.suptitle("Fig. 6: pressure and viscosity functions at e = %g" % e)
    fig.tight_layout()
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
    fig, ax = new_fig()
    rows = []
    for e, c in zip(es, colors(len(es))):
        nu, m, s = d.series(e, "theta_av")
        ax.errorbar(nu, m, yerr=s, fmt="o-", ms=4, capsize=2, color=c, label="e = %g" % e)
        cr = zs.get("N1", {}).get(e, ([], None))[0]
        nb = cr[0][0] if cr else float("nan")
        if cr:
            ax.annotate("", xy=(nb, -45), xytext=(0, 45), textcoords="offset points",
                        arrowprops=dict(arrowstyle="->", color=c, lw=1.5))
        for a, b, cc in zip(nu, m, s):
            rows.append([e, a, b, cc, nb])
    ax.axhline(-45, color="k", lw=0.8, ls="--", label=r"$-45^\circ$")
    ax.set_xlabel(r"area fraction $\nu$")
    ax.set_ylabel(r"$\theta_{av}$ (degrees)")
    ax.set_title(r"Fig. 9: mean collision angle; arrows: $\mathcal{N}_1 \approx 0$")
    ax.legend(fontsize=9)
    save(fig, os.path.join(out, "fig9.png"))
    write_csv(os.path.join(out, "fig9.csv"),
              ["e", "nu", "theta_av", "theta_av_stderr", "nu_bar_N1"], rows)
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
    fig, (a1, a2) = new_fig(2)
    rows = []
    for e, c in zip(d.es, colors(len(d.es))):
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
        if not pts:
            continue
        a = np.array(pts, dtype=float)
        a1.errorbar(a[:, 0], a[:, 3], yerr=a[:, 4], fmt="o-", ms=4, capsize=2, color=c,
                    label="e = %g" % e)
        a2.errorbar(a[:, 0], a[:, 1], yerr=a[:, 2], fmt="o-", ms=4, capsize=2, color=c,
                    label="e = %g" % e)
        a2.plot(a[:, 0], a[:, 7], ":", color=c)
        zc = crossings(a[:, 0], -a[:, 3], a[:, 4]) if np.isfinite(a[:, 3]).all() else []
        for z in zc[:1]:
            a1.plot([z[0]], [0], marker="x", ms=10, color=c)
    a1.axhline(0, color="k", lw=0.8)
    a1.set_xlabel(r"area fraction $\nu$")
    a1.set_ylabel(r"$\alpha\tau$ (eq. 15, units $1/\gamma$)")
    a1.set_title(r"$\alpha\tau = -R/(1+\sqrt{1-R^2})$", fontsize=10)
    a1.legend(fontsize=8)
    for y in (-1, 1):
        a2.axhline(y, color="grey", lw=0.8, ls="--")
    a2.axhline(0, color="k", lw=0.8)
    a2.set_xlabel(r"area fraction $\nu$")
    a2.set_ylabel(r"$R = \mathcal{N}_1\, p/\mu$")
    a2.set_title(r"eq. 15 needs $|R|\leq 1$; dotted: Jin-Slemrod", fontsize=10)
    fig.suptitle("Section IV: relaxation-model parameter from measured N1, p, mu")
    fig.tight_layout()
    save(fig, os.path.join(out, "relaxation.png"))
    write_csv(os.path.join(out, "relaxation.csv"),
              ["e", "nu", "N1", "mu_over_p", "R", "R_stderr", "alpha_tau", "alpha_tau_stderr",
               "jeffreys_tau1_minus_tau2_over_1_plus_tau1sq",
               "jeffreys_stderr", "R_jin_slemrod"], rows)
    return "relaxation"


def make_all(rows, out, want_e=None, partial=False):
    os.makedirs(out, exist_ok=True)
    d = Data(rows, partial=partial)
    zs = zeros(d)
    made = []
    for f in (lambda: fig2a(d, out), lambda: fig2b(d, out, want_e), lambda: fig3(d, out, zs),
              lambda: fig6(d, out, want_e), lambda: fig9(d, out, zs), lambda: fig_relax(d, out),
              lambda: theory.fig_grad(d, out)):
        name = f()
        if name:
            made.append(name)
    return made, d, zs
