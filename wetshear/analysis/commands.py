"""``wetshear merge`` and ``wetshear analyse``: dataset, fits, table and figures of a campaign
(PRODUCT.md "Files": ``<output>/dataset.nc``, ``fits.nc``, ``fits.json``, ``figures/``)."""

from __future__ import annotations

import logging
from pathlib import Path

import click
import xarray as xr

from wetshear.errors import InputError
from wetshear.execution.store import RunStore
from wetshear.measure.order import ORDERED_Q6

log = logging.getLogger("wetshear.analysis")


def merge_to_file(campaign, recompute: bool = False) -> tuple[xr.Dataset, Path]:
    """Merge an expanded campaign and write ``<output>/dataset.nc`` atomically
    (``recompute``: :func:`wetshear.analysis.merge.merge_campaign`)."""
    from wetshear.analysis.merge import DATASET_NAME, merge_campaign, write_dataset

    ds = merge_campaign(campaign, recompute=recompute)
    path = write_dataset(ds, Path(campaign.output) / DATASET_NAME)
    return ds, path


def run_timeseries(runs_dir: Path):
    """``run_id -> time series`` of the run folders in ``runs_dir`` (what the figures read)."""
    def timeseries(run_id: str) -> dict:
        return RunStore(Path(runs_dir) / run_id).timeseries()

    return timeseries


def _state_counts(ds: xr.Dataset) -> str:
    import collections

    counts = collections.Counter(str(s) for s in ds["state"].values.ravel() if str(s) != "excluded")
    return ", ".join(f"{n} {s}" for s, n in sorted(counts.items()))


def merge_command(campaign_path: str | Path, recompute: bool = False) -> Path:
    """Merge every run of the campaign file into ``<output>/dataset.nc``; print a summary."""
    from wetshear.campaign.expand import load_campaign

    campaign = load_campaign(Path(campaign_path))
    ds, path = merge_to_file(campaign, recompute)
    click.echo(f"merged {ds.attrs['n_results']} of {ds.attrs['n_runs']} runs "
               f"({_state_counts(ds)}) -> {path}")
    return path


def _isotropic_dataset(ds: xr.Dataset, outdir: Path) -> xr.Dataset | None:
    """For a suspension campaign, the merged isotropic-viscosity campaign next to it
    (``<output>/../isotropic_viscosity/dataset.nc``, as the shipped campaigns place it)."""
    if "Vi" not in ds.dims:
        return None
    path = outdir.parent / "isotropic_viscosity" / "dataset.nc"
    if not path.exists():
        return None
    from wetshear.analysis.merge import open_dataset

    try:
        return open_dataset(path)
    except (OSError, ValueError) as exc:
        log.warning("isotropic-viscosity dataset %s unreadable (%s)", path, exc)
        return None


def analyse_command(source: str | Path, include_localized: bool = False, figures: bool = True,
                    include_drifting: bool = False, include_no_plateau: bool = True,
                    include_ordered: bool = False, recompute: bool = False) -> dict:
    """Fits (SPEC §1.10, §2.6) of a campaign (YAML: merged afresh) or of a ``dataset.nc``;
    writes ``fits.nc``, ``fits.json`` and (unless ``figures=False``) ``figures/`` next to the
    dataset, and prints the table of fitted laws with uncertainties."""
    from wetshear.analysis.fits import fit_campaign, format_table, write_fits
    from wetshear.analysis.merge import open_dataset
    from wetshear.provenance import provenance

    source = Path(source)
    if source.suffix in (".yaml", ".yml"):
        from wetshear.campaign.expand import load_campaign

        campaign = load_campaign(source)
        ds, path = merge_to_file(campaign, recompute)
        outdir = Path(campaign.output)
    elif source.suffix in (".nc", ".nc4"):
        if recompute:
            raise InputError("--recompute re-analyses the runs' stored samples: give the "
                             "campaign file, not a merged dataset", file=str(source),
                             allowed=".yaml or .yml with --recompute")
        try:
            ds = open_dataset(source)
        except (OSError, ValueError) as exc:
            raise InputError(f"cannot read the dataset ({exc})", file=str(source)) from exc
        path, outdir = source, source.parent
    else:
        raise InputError("expected a campaign file or a merged dataset", file=str(source),
                         allowed=".yaml, .yml or .nc")
    n = int(ds.attrs.get("n_results", 0))
    click.echo(f"{path}: {n} of {ds.attrs.get('n_runs', '?')} runs with results ({_state_counts(ds)})")
    fits = fit_campaign(ds, include_localized=include_localized,
                        include_drifting=include_drifting, include_no_plateau=include_no_plateau,
                        include_ordered=include_ordered)
    nc, js = write_fits(fits, outdir, provenance=provenance())
    if "localized" in ds and not include_localized:
        n_loc = int((ds["localized"] == 1).sum())
        if n_loc:
            click.echo(f"{n_loc} localized run(s) excluded from the fits (--include-localized to use them)")
    if "drifting" in ds and not include_drifting:
        n_drift = int((ds["drifting"] == 1).sum())
        if n_drift:
            click.echo(f"{n_drift} drifting run(s) excluded from the fits (--include-drifting to use them)")
    if "ordered" in ds and not include_ordered:
        n_ord = int((ds["ordered"] == 1).sum())
        if n_ord:
            click.echo(f"{n_ord} run(s) whose packing ordered (Q6 > {ORDERED_Q6:g}) excluded from "
                       f"the fits (--include-ordered to use them)")
    if "mu_plateau" in ds or "Phi_plateau" in ds or "eta_r_plateau" in ds:
        counts = {v: int((ds[f"{v}_plateau"] == 0).sum()) for v in ("mu", "Phi", "eta_r")
                  if f"{v}_plateau" in ds and v in ds}
        text = ", ".join(f"{n} of {v}" for v, n in counts.items() if n)
        if text and include_no_plateau:
            click.echo(f"values without a blocking plateau (bars extrapolated, not converged) fitted: {text} "
                       f"(--exclude-no-plateau leaves them out)")
        elif text:
            click.echo(f"values without a blocking plateau excluded from the fits: {text}")
    click.echo(format_table(fits) if fits else "nothing to fit (no rate axis with several values)")
    click.echo(f"fits -> {nc}, {js}")
    if figures:
        from wetshear.plots.figures import make_figures

        isotropic = _isotropic_dataset(ds, outdir)
        written = make_figures(ds, fits, outdir / "figures",
                               timeseries=run_timeseries(outdir / "runs"), isotropic=isotropic)
        click.echo(f"{len(written) // 2} figures -> {outdir / 'figures'}")
    return fits
