"""theory: Grad's theory of dilute inelastic uniform shear flow (2D), and overlays.

Smooth inelastic disks, restitution e, in uniform shear flow u = gamma y x.
Grad's 13-moment solution of the Boltzmann equation to first order in the
pressure-tensor anisotropy (REFERENCES.md sec. 4; derivation in docs/crystal.md,
"Grad's dilute shear flow"), with nu0 = p / eta0 the collision frequency of
the elastic Navier-Stokes viscosity eta0 = (1 / 2 sigma) sqrt(m T / pi):

    zeta* = (1 - e^2) / 2                 cooling rate / nu0
    beta  = (1 + e)(7 - 3 e) / 8          pressure-tensor relaxation / nu0
    P_xx / p = 1 + zeta*/beta,  P_yy / p = 1 - zeta*/beta,  N1 = 2 zeta*/beta
    mu / mu_elastic = (1 - zeta*/beta) / beta            (shear thinning)
    gamma / nu0 = beta sqrt(zeta* / (beta - zeta*))       (energy balance)
    T* = T / (sigma gamma)^2 = pi (beta - zeta*) / (64 nu^2 zeta* beta^2)

Moderately dense gas: the appendix of Alam & Luding (2003) has the elastic
Enskog viscosity f_mu(nu) (Gass) and the Maxwellian dissipation
f_D = (4 / sqrt pi)(1 - e^2) nu^2 g; the energy balance mu gamma^2 = D gives
T* = f_mu / f_D.  The "inelastic" (Grad-corrected) curves multiply f_mu by the
dilute factor (1 - zeta*/beta)/beta at every nu: the measured f_mu of this
code is 0.71-0.73 of the elastic curve at e = 0.7 and 0.90-0.91 at e = 0.9 for
nu = 0.05 ... 0.5 (REFERENCES sec. 5), so the factor carries over; it is not
a dense Grad theory (no collisional-transfer terms of its own).

Units: T in sigma^2 gamma^2, f_mu = mu / (rho_p sigma sqrt T) as in table.csv.
"""

import math

BURNETT_N1 = 1.0448  # N1 = 1.0448 (1 - e^2), Goldhirsch & Sela (the paper's eq. 10)


def zeta_star(e):
    """Reduced cooling rate (1 - e^2)/2 of the dilute 2D gas (units of nu0)."""
    return (1.0 - e * e) / 2.0


def beta(e):
    """Reduced relaxation rate of the pressure tensor, (1 + e)(7 - 3e)/8 (2D)."""
    return (1.0 + e) * (7.0 - 3.0 * e) / 8.0


def n1_grad(e):
    """Normal stress difference N1 = (P_xx - P_yy)/p = 2 zeta*/beta, dilute."""
    return 2.0 * zeta_star(e) / beta(e)


def n1_burnett(e):
    """The paper's dilute limit (Goldhirsch & Sela, Burnett order): 1.0448 (1 - e^2)."""
    return BURNETT_N1 * (1.0 - e * e)


def pressure_ratios(e):
    """(P_xx/p, P_yy/p) of the dilute Grad solution."""
    r = zeta_star(e) / beta(e)
    return 1.0 + r, 1.0 - r


def fmu_ratio(e):
    """Shear viscosity over the elastic one at the same T: (1 - zeta*/beta)/beta."""
    b = beta(e)
    return (1.0 - zeta_star(e) / b) / b


def shear_rate_reduced(e):
    """gamma / nu0 = beta sqrt(zeta*/(beta - zeta*)); 0 at e = 1."""
    z, b = zeta_star(e), beta(e)
    return b * math.sqrt(z / (b - z))


def tstar_grad_dilute(nu, e):
    """T/(sigma gamma)^2 of the dilute gas: pi (beta - zeta*)/(64 nu^2 zeta* beta^2).

    +inf at e = 1 (no steady state without dissipation)."""
    z, b = zeta_star(e), beta(e)
    if z <= 0.0:
        return math.inf
    return math.pi * (b - z) / (64.0 * nu * nu * z * b * b)


def fmu_inelastic(nu, e):
    """f_mu(nu) times Grad's dilute shear-thinning factor (1 - zeta*/beta)/beta."""
    return fmu_elastic(nu) * fmu_ratio(e)


def g_henderson(nu):
    """Henderson's contact value (1 - 7 nu/16)/(1 - nu)^2."""
    return (1.0 - 7.0 * nu / 16.0) / (1.0 - nu) ** 2


def fmu_elastic(nu):
    """The appendix's f_mu(nu): the elastic 2D Enskog (Gass) viscosity function."""
    g = g_henderson(nu)
    return math.sqrt(math.pi) * nu / 8.0 * (1.0 / (nu * g) + 2.0 + nu * g * (1.0 + 8.0 / math.pi))


def fd_enskog(nu, e):
    """The appendix's dissipation function (4/sqrt pi)(1 - e^2) nu^2 g."""
    return 4.0 / math.sqrt(math.pi) * (1.0 - e * e) * nu * nu * g_henderson(nu)


def tstar_elastic_enskog(nu, e):
    """The appendix's T* = f_mu(nu) / f_D(nu, e) (REFERENCES sec. 5: 1.008 at 0.5, 0.7)."""
    fd = fd_enskog(nu, e)
    return fmu_elastic(nu) / fd if fd > 0 else math.inf


def tstar_inelastic_enskog(nu, e):
    """T* = f_mu(nu) (1 - zeta*/beta)/beta / f_D(nu, e): the appendix with Grad's factor."""
    fd = fd_enskog(nu, e)
    return fmu_inelastic(nu, e) / fd if fd > 0 else math.inf


# ---------------------------------------------------------------- overlays

def draw_fmu_inelastic(ax, e, grid, **kw):
    """Fig. 6: the inelastic (Grad-corrected) f_mu(nu) at restitution e onto ax."""
    kw.setdefault("color", "C3")
    kw.setdefault("ls", "--")
    ax.plot(grid, [fmu_inelastic(x, e) for x in grid],
            label=r"inelastic: $f_\mu(\nu)\,(1-\zeta^*/\beta)/\beta$ (Grad), e = %g" % e, **kw)


def fig_grad(d, out, nu_max=0.1):
    """T*, f_mu and N1 against e at the most dilute density of the sweep (nu <= nu_max),
    with Grad's theory (dilute, and with the appendix's Enskog factors) and the
    elastic appendix curves.  Writes grad.png and grad.csv; None without such data."""
    import os
    import numpy as np
    from . import figures as F  # its figure helpers (matplotlib only when drawing)

    nus = sorted({k[1] for k in d.groups if k[1] <= nu_max + 1e-12})
    if not nus:
        return None
    nu = nus[0]
    es = sorted(k[0] for k in d.groups if abs(k[1] - nu) < 1e-12)
    if len(es) < 2:
        return None
    fig, (a1, a2, a3) = F.plt.subplots(1, 3, figsize=F.SIZE, dpi=F.DPI)
    grid = np.linspace(min(0.3, min(es)), 0.995, 200)
    rows = []
    for e in es:
        t, st, _ = d.value(e, nu, "T")
        m, sm, _ = d.value(e, nu, "f_mu")
        n1, sn1, _ = d.value(e, nu, "N1")
        rows.append([nu, e, t, st, tstar_inelastic_enskog(nu, e), tstar_grad_dilute(nu, e),
                     tstar_elastic_enskog(nu, e), m, sm, fmu_inelastic(nu, e), fmu_elastic(nu),
                     n1, sn1, n1_grad(e), n1_burnett(e)])
    r = np.array(rows, dtype=float)
    a1.errorbar(r[:, 1], r[:, 2] * nu * nu, yerr=r[:, 3] * nu * nu, fmt="o", ms=4, capsize=2,
                label="simulation")
    a1.plot(grid, [tstar_inelastic_enskog(nu, x) * nu * nu for x in grid], "-", color="C3",
            label="Grad, appendix's Enskog factors")
    a1.plot(grid, [tstar_grad_dilute(nu, x) * nu * nu for x in grid], "--", color="C3",
            label="Grad, dilute")
    a1.plot(grid, [tstar_elastic_enskog(nu, x) * nu * nu for x in grid], ":", color="C2",
            label="appendix (elastic $f_\\mu$)")
    a1.set_yscale("log")
    a1.set_ylabel(r"$T^*\nu^2$")
    a2.errorbar(r[:, 1], r[:, 7], yerr=r[:, 8], fmt="s", ms=4, capsize=2, color="C1", label="simulation")
    a2.plot(grid, [fmu_inelastic(nu, x) for x in grid], "-", color="C3", label="Grad-corrected")
    a2.axhline(fmu_elastic(nu), ls=":", color="C2", label="appendix (elastic)")
    a2.set_ylabel(r"$f_\mu = \mu/\rho_p\sigma\sqrt{T}$")
    a3.errorbar(r[:, 1], r[:, 11], yerr=r[:, 12], fmt="^", ms=4, capsize=2, color="C0", label="simulation")
    a3.plot(grid, [n1_grad(x) for x in grid], "-", color="C3", label=r"Grad $2\zeta^*/\beta$")
    a3.plot(grid, [n1_burnett(x) for x in grid], "--", color="C7", label=r"Burnett $1.0448(1-e^2)$")
    a3.set_ylabel(r"$\mathcal{N}_1$")
    for a in (a1, a2, a3):
        a.set_xlabel("restitution e")
        a.legend(fontsize=7)
    fig.suptitle(r"Dilute inelastic shear flow at $\nu$ = %g: simulation and Grad's theory" % nu)
    fig.tight_layout()
    F.save(fig, os.path.join(out, "grad.png"))
    F.write_csv(os.path.join(out, "grad.csv"),
                ["nu", "e", "T", "T_stderr", "T_grad_enskog", "T_grad_dilute", "T_appendix",
                 "f_mu", "f_mu_stderr", "f_mu_grad", "f_mu_appendix", "N1", "N1_stderr",
                 "N1_grad", "N1_burnett"], rows)
    return "grad"
