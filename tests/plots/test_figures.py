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
