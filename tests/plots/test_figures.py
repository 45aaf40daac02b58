"""The standard figures are drawn from a merged dataset (PNG and PDF) and skip cleanly when
the variables they need are absent."""

from __future__ import annotations

import logging
import math

import numpy as np
import pytest

from wetshear.analysis.commands import run_timeseries
from wetshear.analysis.fits import fit_campaign
from wetshear.analysis.merge import merge_campaign
from wetshear.plots.figures import FIGURES, FigureContext, make_figures

from ..analysis.test_merge_helpers import make_campaign, write_run


@pytest.fixture(autouse=True)
def _draft_resolution(monkeypatch):
    """Figures at draft resolution: the content is the same, the test 3x cheaper."""
    from wetshear.plots import style

    monkeypatch.setitem(style.RC, "savefig.dpi", 80)


def _wet_campaign(tmp_path, with_micro=True):
    c = make_campaign(tmp_path, {"I": [0.01, 0.03, 0.1, 0.3], "Pstar": [1.0, 5.0, math.inf]})
    rng = np.random.default_rng(1)
    for run in c.runs:
        I, P = run.axes["I"], run.axes["Pstar"]
        s = 0.0 if math.isinf(P) else 1.0 / P
        mu = 0.34 + 0.3 * s + 0.9 * I**0.85 + rng.normal(0, 0.003)
        Phi = 1.0 / (1 / (0.6 - 0.05 * s) + 0.4 * I**0.9) + rng.normal(0, 0.0005)
        values = {"mu": (mu, 0.003), "Phi": (Phi, 0.0005), "z_c": (4 + s, 0.05), "z_d": (2 * s, 0.05),
                  "N1": (-0.05, 0.01), "N2": (0.03, 0.01), "F12_c": (-0.05, 0.002),
                  "sigma12_capillary_share": (0.2 * s, 0.01), "sigma12_distant_share": (0.1 * s, 0.01),
                  "sigma12_tangential_share": (0.3, 0.01)}
        micro = {}
        if with_micro:
            s2 = np.linspace(0.005, 0.995, 100)
            micro = {"velocity_profile": {"mean": (s2 - 0.5).tolist(), "coords": {"s": s2.tolist()}},
                     "force_pdf_c_mean": {"mean": np.exp(-np.linspace(0, 5, 20)).tolist(),
                                          "coords": {"f": np.linspace(0, 5, 20).tolist()}},
                     "gap_pdf": {"mean": np.linspace(1, 2, 10).tolist(), "coords": {"g": np.linspace(0, .3, 10).tolist()}},
                     "contact_age_hist": {"mean": np.exp(-np.linspace(0, 10, 11)).tolist(),
                                          "coords": {"age_strain": np.linspace(0, 10, 11).tolist()}},
                     "cluster_mass_size": {"mean": [40.0, 20, 8, 3, 1.5],
                                           "coords": {"tau_cl": [0.25, 0.5, 1, 2, 5]}},
                     "cluster_size_hist": {"mean": np.ones((5, 4)).tolist(),
                                           "coords": {"tau_cl": [0.25, 0.5, 1, 2, 5],
                                                      "log10_size": [0.125, 0.375, 0.625, 0.875]}},
                     "force_anisotropy_c": {"mean": (np.eye(3) / 3).tolist(),
                                            "coords": {"a": [1, 2, 3], "b": [1, 2, 3]}},
                     "fabric_c": {"mean": (np.eye(3) / 3).tolist(), "coords": {"a": [1, 2, 3], "b": [1, 2, 3]}}}
        write_run(c, run, values, microstructure=micro)
    return c


def test_every_dem_figure_is_written_as_png_and_pdf(tmp_path):
    c = _wet_campaign(tmp_path)
    ds = merge_campaign(c)
    fits = fit_campaign(ds)
    out = tmp_path / "figures"
    written = make_figures(ds, fits, out, timeseries=run_timeseries(c.output / "runs"))
    names = {p.stem for p in written}
    for expected in ("mu_I", "Phi_I", "quasistatic_Pstar", "yield_locus", "coordination",
                     "stress_shares", "normal_stress_differences", "anisotropy", "profiles",
                     "force_pdfs", "gap_pdfs", "age_pdfs", "clusters", "cluster_histograms"):
        assert expected in names, expected
        assert (out / f"{expected}.png").stat().st_size > 500
        assert (out / f"{expected}.pdf").stat().st_size > 500


def test_figures_skip_cleanly_without_their_variables(tmp_path, caplog):
    c = make_campaign(tmp_path, {"I": [0.1, 0.3]})
    for run in c.runs:
        write_run(c, run, {"mu": (0.4, 0.01)})
    ds = merge_campaign(c)
    caplog.set_level(logging.INFO, logger="wetshear.plots")
    ctx = FigureContext(ds, {}, tmp_path / "figs")
    for f in FIGURES:
        f(ctx)  # must not raise
    assert "skipped" in caplog.text
    assert "viscosity" in caplog.text


def test_suspension_figures(tmp_path, monkeypatch):
    c = make_campaign(tmp_path, {"Vi": [0.0005, 0.001, 0.005, 0.01, 0.05, 0.1]}, engine="suspension")
    for run in c.runs:
        Vi = run.axes["Vi"]
        write_run(c, run, {"mu": (0.1 + 1.5 * Vi**0.5, 0.002),
                           "Phi": (1 / (1 / 0.64 + 0.5 * Vi**0.5), 0.0005),
                           "sigma12_contact_share": (0.5, 0.02), "z_c": (3.0, 0.1)},
                  localized=Vi == 0.0005)
    ds = merge_campaign(c)
    written = make_figures(ds, fit_campaign(ds), tmp_path / "figs")
    names = {p.stem for p in written}
    assert {"mu_Vi", "Phi_Vi", "viscosity_Phi", "suspension_structure"} <= names
    # the localized run (left out of the fits) is drawn apart, with open squares
    from wetshear.plots import figures as figmod

    captured = []
    real_save = figmod.save

    def save(fig, *a, **k):
        captured.append([t.get_text() for ax in fig.axes if ax.get_legend()
                         for t in ax.get_legend().get_texts()])
        return real_save(fig, *a, **k)

    monkeypatch.setattr(figmod, "save", save)
    figmod.fig_mu_rate(FigureContext(ds, fit_campaign(ds), tmp_path / "one"))
    texts = captured[0]
    assert "localized (not fitted)" in texts


def test_isotropic_viscosity_campaign_figure(tmp_path):
    c = make_campaign(tmp_path, {"Phi": [0.45, 0.5, 0.55]}, engine="suspension")
    for run in c.runs:
        write_run(c, run, {"eta_r": (1 / (1 - run.axes["Phi"] / 0.64) ** 2, 0.1),
                           "Phi": (run.axes["Phi"], 0.0), "mu": (0.1, 0.01)})
    ds = merge_campaign(c)
    assert "Phi_param" in ds.dims
    written = make_figures(ds, fit_campaign(ds), tmp_path / "figs")
    assert "isotropic_viscosity" in {p.stem for p in written}


# -- figure content (issue 13 §3): axes, labels, curves, data ranges ---------------------------
@pytest.fixture
def drawn(monkeypatch):
    """Figures drawn by name -> list of axes summaries (captured just before saving)."""
    from wetshear.plots import figures

    out = {}
    real_save = figures.save

    def capture(fig, outdir, name):
        axes = []
        for ax in fig.axes:
            if not ax.get_visible():
                continue
            curves = [c for c in ax.containers if hasattr(c, "lines")]  # errorbar containers
            ys = [np.asarray(c.lines[0].get_ydata(), float) for c in curves]
            xs = [np.asarray(c.lines[0].get_xdata(), float) for c in curves]
            axes.append({"xlabel": ax.get_xlabel(), "ylabel": ax.get_ylabel(),
                         "xscale": ax.get_xscale(), "n_curves": len(curves),
                         "n_errorbars": sum(c.has_yerr for c in curves),
                         "xticklabels": [t.get_text() for t in ax.get_xticklabels()],
                         "x": xs, "y": ys,
                         "legend": [t.get_text() for t in ax.get_legend().get_texts()]
                         if ax.get_legend() else []})
        out[name] = {"axes": axes, "title": fig._suptitle.get_text() if fig._suptitle else ""}
        return real_save(fig, outdir, name)

    monkeypatch.setattr(figures, "save", capture)
    return out


def test_a_campaign_over_V_alone_gets_the_standard_quantities_against_V(tmp_path, drawn):
    """PRODUCT user campaign `grid: {V: {logspace: [-4, -2, 3]}}`, I and P* fixed."""
    V = [1e-4, 1e-3, 1e-2]
    c = make_campaign(tmp_path, {"V": V})
    for run in c.runs:
        v = run.axes["V"]
        write_run(c, run, {"mu": (0.5 + 10 * v, 0.01), "Phi": (0.58 - v, 0.002), "z_c": (4.0, 0.05),
                           "z_d": (1 + 100 * v, 0.05), "sigma12_contact_share": (0.8, 0.01),
                           "sigma12_capillary_share": (0.1, 0.01)})
    ds = merge_campaign(c)
    written = make_figures(ds, fit_campaign(ds), tmp_path / "figs")
    assert {"vs_V"} <= {p.stem for p in written}
    fig = drawn["vs_V"]
    panels = {a["ylabel"]: a for a in fig["axes"]}
    assert len(panels) == 5  # mu*, Phi, z_c, z_d, the shares
    mu = panels[r"$\mu^*$"]
    assert mu["xscale"] == "log" and mu["xlabel"] == r"meniscus volume $V/a^3$"
    assert mu["n_curves"] == 1 and mu["n_errorbars"] == 1
    np.testing.assert_allclose(mu["x"][0], V)
    np.testing.assert_allclose(mu["y"][0], [0.5 + 10 * v for v in V])
    shares = next(a for a in fig["axes"] if "share" in a["ylabel"])
    assert shares["n_curves"] == 2 and any("contact" in t for t in shares["legend"])


def test_dry_point_is_labelled_on_pstar_axes(tmp_path, drawn):
    c = _wet_campaign(tmp_path, with_micro=False)
    ds = merge_campaign(c)
    make_figures(ds, fit_campaign(ds), tmp_path / "figs")
    for name in ("vs_Pstar", "quasistatic_Pstar"):
        for ax in drawn[name]["axes"]:
            assert ax["xscale"] == "log"
            assert ax["xticklabels"][-1] == "dry", (name, ax["xticklabels"])
            # the dry point sits at the "dry" tick, right of every finite P* (1 and 5)
            assert max(np.nanmax(x) for x in ax["x"]) > 5 * 2
    mu = next(a for a in drawn["vs_Pstar"]["axes"] if a["ylabel"] == r"$\mu^*$")
    assert mu["n_curves"] == 4  # one per I (4 values), at most MAX_CURVES
    assert all(t.startswith("$I$=") for t in mu["legend"])
    # mu* at fixed I decreases from P* = 1 to dry (0.3/P* cohesion term)
    y = mu["y"][0]
    assert y[0] > y[-1]


def test_string_axis_is_categorical_with_its_values_as_ticks(tmp_path, drawn):
    c = make_campaign(tmp_path, {"capillary.law": ["maugis", "soulie"], "I": [0.01, 0.1]})
    for run in c.runs:
        write_run(c, run, {"mu": (0.4 + (run.axes["capillary.law"] == "soulie") * 0.05, 0.01),
                           "Phi": (0.58, 0.002)})
    ds = merge_campaign(c)
    assert "capillary_law" in ds.dims
    make_figures(ds, fit_campaign(ds), tmp_path / "figs")
    ax = drawn["vs_capillary_law"]["axes"][0]
    assert ax["xticklabels"] == ["maugis", "soulie"] and ax["xlabel"] == "capillary.law"
    assert ax["n_curves"] == 2 and ax["xscale"] == "linear"


# -- frictional suspensions (SPEC §2.7, issue 26) ---------------------------------------------
FRICTIONAL_VI = [0.001, 0.005, 0.01, 0.05, 0.1]


def _frictional_values(Vi: float, mu: float = 0.5) -> dict:
    from wetshear.plots.figures import boyer_mu, boyer_phi

    values = {"mu": (0.9 * boyer_mu(Vi), 0.01), "Phi": (boyer_phi(Vi) + 0.01, 0.002),
              "eta_r": (boyer_mu(Vi) / Vi, 1.0), "sigma12_contact_share": (0.6, 0.02),
              "z_c": (3.5, 0.1)}
    if mu > 0:
        values.update({"sigma12_friction_share": (0.25, 0.01), "sigma12_lubrication_share": (0.4, 0.02),
                       "sigma12_tangential_lubrication_share": (0.05, 0.005),
                       "sliding_fraction": (0.3 - Vi, 0.01), "sigma_antisymmetric": (1e-12, 0.0)})
    return values


def test_frictional_suspension_figures(tmp_path, drawn):
    """mu*(J), Phi(J) with the Boyer et al. (2011) law, and the sigma_12 shares and sliding
    fraction versus J, for a suspension campaign with mu > 0 in its base block."""
    from wetshear.plots.figures import BOYER_2011, boyer_mu, boyer_phi

    c = make_campaign(tmp_path, {"Vi": FRICTIONAL_VI}, engine="suspension")
    c.raw["base"] = {"mu": 0.5, "tangential_lubrication": True}
    for run in c.runs:
        write_run(c, run, _frictional_values(run.axes["Vi"]), localized=run.axes["Vi"] == 0.001)
    ds = merge_campaign(c)
    out = tmp_path / "figs"
    written = make_figures(ds, fit_campaign(ds), out)
    for name in ("frictional_rheology", "frictional_stress_shares"):
        assert (out / f"{name}.png").stat().st_size > 500 and (out / f"{name}.pdf").is_file()
        assert out / f"{name}.png" in written

    mu_ax, phi_ax = drawn["frictional_rheology"]["axes"]
    for ax, ylabel in ((mu_ax, r"$\mu^*$"), (phi_ax, r"solid fraction $\Phi$")):
        assert ax["xscale"] == "log" and ax["ylabel"] == ylabel
        assert ax["xlabel"] == r"viscous number $J = \mathcal{V}$"
        assert "Boyer et al. 2011" in ax["legend"]
        assert ax["n_errorbars"] >= 1
    # the data points: the unlocalized ones at their Vi, the localized one drawn apart
    np.testing.assert_allclose(mu_ax["x"][0], FRICTIONAL_VI[1:])
    np.testing.assert_allclose(mu_ax["y"][0], [0.9 * boyer_mu(v) for v in FRICTIONAL_VI[1:]])
    assert "localized" in mu_ax["legend"]
    # the Boyer curve is the law of BOYER_2011 over the J range of the data
    from wetshear.plots import figures

    fig_lines = _boyer_lines(tmp_path, figures, ds)
    for var, law in (("mu", boyer_mu), ("Phi", boyer_phi)):
        x, y = fig_lines[var]
        assert x.min() <= min(FRICTIONAL_VI) and x.max() >= max(FRICTIONAL_VI)
        np.testing.assert_allclose(y, law(x))
    assert boyer_mu(BOYER_2011["J0"]) == pytest.approx(
        0.32 + 0.38 / 2 + 0.005 + 2.5 * 0.585 * 0.005**0.5)
    assert boyer_phi(0.0) == pytest.approx(0.585)

    shares, sliding = drawn["frictional_stress_shares"]["axes"]
    assert shares["xscale"] == "log" and sliding["xscale"] == "log"
    assert shares["n_curves"] == 4
    for word in ("(contact)", "(friction)", "(lubrication)", "(tangential lubrication)"):
        assert any(t.endswith(word) for t in shares["legend"]), word
    assert sliding["ylabel"] == "sliding fraction of the contacts"
    np.testing.assert_allclose(sliding["y"][0], [0.3 - v for v in FRICTIONAL_VI])


def _boyer_lines(tmp_path, figures, ds):
    """The (x, y) of the Boyer et al. line in each panel of frictional_rheology."""
    lines = {}
    real_save = figures.save

    def capture(fig, outdir, name):
        for ax, var in zip(fig.axes, ("mu", "Phi"), strict=True):
            (line,) = [ln for ln in ax.get_lines() if ln.get_label() == "Boyer et al. 2011"]
            lines[var] = (np.asarray(line.get_xdata(), float), np.asarray(line.get_ydata(), float))
        return real_save(fig, outdir, name)

    figures.save = capture
    try:
        figures.fig_frictional_rheology(FigureContext(ds, {}, tmp_path / "boyer"))
    finally:
        figures.save = real_save
    return lines


def test_frictional_figures_skip_frictionless_suspensions(tmp_path, caplog, drawn):
    c = make_campaign(tmp_path, {"Vi": FRICTIONAL_VI}, engine="suspension")
    for run in c.runs:
        write_run(c, run, _frictional_values(run.axes["Vi"], mu=0.0))
    ds = merge_campaign(c)
    caplog.set_level(logging.INFO, logger="wetshear.plots")
    written = make_figures(ds, fit_campaign(ds), tmp_path / "figs")
    names = {p.stem for p in written}
    assert "viscosity_Phi" in names  # the other suspension figures are drawn
    assert not {"frictional_rheology", "frictional_stress_shares"} & names
    assert "figure frictional_rheology skipped: frictionless runs (mu = 0)" in caplog.text
    assert not (tmp_path / "figs" / "frictional_rheology.png").exists()


def test_frictional_rheology_over_a_mu_axis_draws_the_frictional_runs(tmp_path, drawn):
    """A campaign axis over mu (the dimension mu_param): only its values mu > 0 are drawn;
    a dem campaign never gets the figure."""
    c = make_campaign(tmp_path, {"Vi": FRICTIONAL_VI, "mu": [0.0, 0.5]}, engine="suspension")
    for run in c.runs:
        write_run(c, run, _frictional_values(run.axes["Vi"], mu=run.axes["mu"]))
    ds = merge_campaign(c)
    assert "mu_param" in ds.dims
    make_figures(ds, {}, tmp_path / "figs")
    mu_ax = drawn["frictional_rheology"]["axes"][0]
    assert mu_ax["n_curves"] == 1 and any("mu_param=0.5" in t for t in mu_ax["legend"])

    from wetshear.plots.figures import fig_frictional_rheology

    d = make_campaign(tmp_path / "dem", {"I": [0.01, 0.1]})
    d.raw["base"] = {"mu": 0.5}
    for run in d.runs:
        write_run(d, run, {"mu": (0.4, 0.01), "Phi": (0.58, 0.002)})
    assert fig_frictional_rheology(FigureContext(merge_campaign(d), {}, tmp_path / "dem_figs")) == []


# -- issue 27: the points a fit uses, the runs it left out, replica-combined points -----------
def test_rate_figure_draws_combined_fitted_points_and_flagged_runs_apart(tmp_path, monkeypatch):
    """Three seeds per I: the filled points are the replica-combined values of the runs the
    fit used (mean, max(propagated, between-replica) error); a drifting run and a run whose
    mu reached no blocking plateau are drawn apart with open markers and named in the
    legend (the no-plateau run is fitted by default: its combined point is an open diamond);
    --include-drifting fits (and draws) the drifting run with the others."""
    from wetshear.plots import figures as figmod

    I = [0.01, 0.03, 0.1, 0.3]
    c = make_campaign(tmp_path, {"I": I}, seeds=(1, 2, 3))
    rng = np.random.default_rng(4)
    truth = {}
    for run in c.runs:
        mu = 0.35 + 0.9 * run.axes["I"] ** 0.85 + rng.normal(0, 0.01)
        truth[(run.axes["I"], run.seed)] = mu
        flagged = run.axes["I"] == 0.03 and run.seed == 2
        no_plateau = run.axes["I"] == 0.1 and run.seed == 3
        write_run(c, run, {"mu": (mu + (0.5 if flagged else 0.0), 0.002), "Phi": (0.58, 0.001)},
                  drift={"mu": flagged, "Phi": False}, no_plateau=("mu",) if no_plateau else ())
    ds = merge_campaign(c)

    def draw(fits):
        captured = {}
        real_save = figmod.save

        def capture(fig, outdir, name):
            ax = fig.axes[0]
            captured["points"] = [(c.lines[0].get_marker(), c.lines[0].get_markerfacecolor(),
                                   np.asarray(c.lines[0].get_xdata(), float),
                                   np.asarray(c.lines[0].get_ydata(), float), c)
                                  for c in ax.containers if hasattr(c, "lines")]
            captured["legend"] = [t.get_text() for t in ax.get_legend().get_texts()]
            return real_save(fig, outdir, name)

        monkeypatch.setattr(figmod, "save", capture)
        figmod.fig_mu_rate(FigureContext(ds, fits, tmp_path / "figs"))
        monkeypatch.setattr(figmod, "save", real_save)
        return captured

    def check(out, left_out):
        """Filled points: the combined runs the fit used; an open diamond where one of them
        has no plateau (fitted) or, when it is left out, at that run alone."""
        filled = [p for p in out["points"] if p[0] == "o"]
        assert len(filled) == 1
        _, _, x, y, container = filled[0]
        segments = container.lines[2][0].get_segments()
        points = {float(a): (b, seg[1][1] - seg[0][1]) for a, b, seg in zip(x, y, segments, strict=True)}
        diamond = next(p for p in out["points"] if p[0] == "D")
        assert diamond[1] == "white"
        open_points = dict(zip(diamond[2].tolist(), diamond[3].tolist(), strict=True))
        assert list(open_points) == [0.1]
        assert set(points) == (set(I) if left_out else set(I) - {0.1})
        for i in I:
            good = [truth[(i, s)] for s in (1, 2, 3) if (i, s) not in ((0.03, 2),) + left_out]
            bar = max(0.002 * math.sqrt(len(good)) / len(good), np.std(good, ddof=1) / math.sqrt(len(good)))
            if i == 0.1 and not left_out:  # the fitted point holding the no-plateau run
                assert open_points[0.1] == pytest.approx(np.mean(good))
                continue
            mean, height = points[i]
            assert mean == pytest.approx(np.mean(good))
            assert height == pytest.approx(2 * bar, rel=1e-6)  # max(propagated, between)
        if left_out:
            assert open_points[0.1] == pytest.approx(truth[(0.1, 3)])

    out = draw(fit_campaign(ds))
    assert "drifting (not fitted)" in out["legend"]
    assert "no blocking plateau (fitted)" in out["legend"]
    check(out, left_out=())
    triangle = next(p for p in out["points"] if p[0] == "^")
    assert triangle[1] == "white" and list(triangle[2][np.isfinite(triangle[3])]) == [0.03]
    assert triangle[3][np.isfinite(triangle[3])][0] == pytest.approx(truth[(0.03, 2)] + 0.5)

    out = draw(fit_campaign(ds, include_no_plateau=False))
    assert "no blocking plateau (not fitted)" in out["legend"]
    check(out, left_out=((0.1, 3),))

    out = draw(fit_campaign(ds, include_drifting=True))
    assert "drifting (not fitted)" not in out["legend"]
    y = next(p for p in out["points"] if p[0] == "o")[3]
    assert y[1] == pytest.approx(np.mean([truth[(0.03, s)] for s in (1, 2, 3)]) + 0.5 / 3)


def test_viscosity_figure_draws_drifting_runs_apart(tmp_path, drawn):
    """A run whose eta_r still drifts leaves the divergence fit and is drawn with open
    triangles, named in the legend; the fitted points are filled."""
    Vi = [0.0005, 0.001, 0.005, 0.01, 0.05, 0.1]
    c = make_campaign(tmp_path, {"Vi": Vi}, engine="suspension")
    for run in c.runs:
        v = run.axes["Vi"]
        mu = 0.1 + 1.5 * v**0.5
        write_run(c, run, {"mu": (mu, 0.002), "Phi": (1 / (1 / 0.64 + 0.5 * v**0.5), 0.0005),
                           "eta_r": (mu / v, 0.01 * mu / v)},
                  drift={"mu": False, "Phi": False, "eta_r": v == 0.005})
    ds = merge_campaign(c)
    fits = fit_campaign(ds)
    assert fits["divergence"]["n_points"].sel(param="A").item() == len(Vi) - 1
    from wetshear.plots.figures import fig_viscosity

    fig_viscosity(FigureContext(ds, fits, tmp_path / "figs"))
    ax = drawn["viscosity_Phi"]["axes"][0]
    assert "drifting (not fitted)" in ax["legend"]
    assert "sheared, pressure imposed" in ax["legend"]
    sizes = sorted(int(np.isfinite(y).sum()) for y in ax["y"])
    assert sizes == [1, len(Vi) - 1]


def test_quasistatic_figure_draws_the_points_the_fit_used(tmp_path, drawn):
    """At the smallest I a drifting replica is left out of the P* fit: the drawn point is the
    mean of the other replicas, not of all three."""
    from wetshear.plots.figures import fig_quasistatic

    c = make_campaign(tmp_path, {"I": [0.01, 0.1], "Pstar": [1.0, 5.0, math.inf]}, seeds=(1, 2, 3))
    rng = np.random.default_rng(9)
    values = {}
    for run in c.runs:
        s = 0.0 if math.isinf(run.axes["Pstar"]) else 1.0 / run.axes["Pstar"]
        mu = 0.34 + 0.3 * s + 0.9 * run.axes["I"] ** 0.85 + rng.normal(0, 0.003)
        odd = run.axes["I"] == 0.01 and run.axes["Pstar"] == 1.0 and run.seed == 2
        values[(run.axes["I"], run.axes["Pstar"], run.seed)] = mu
        write_run(c, run, {"mu": (mu + (0.5 if odd else 0.0), 0.003), "Phi": (0.58 - 0.02 * s, 0.001)},
                  drift={"mu": odd, "Phi": False})
    ds = merge_campaign(c)
    fits = fit_campaign(ds)
    fig_quasistatic(FigureContext(ds, fits, tmp_path / "figs"))
    mu_ax = drawn["quasistatic_Pstar"]["axes"][0]
    assert mu_ax["x"][0][0] == 1.0
    assert mu_ax["y"][0][0] == pytest.approx(np.mean([values[(0.01, 1.0, s)] for s in (1, 3)]))
