"""The ``wetshear`` command line (click). Thin: each command calls one function of the
module that owns the work; errors of type :class:`wetshear.errors.WetshearError` become one
sentence and an exit status (2 bad input, 1 failed runs) unless ``--debug``."""

from __future__ import annotations

import logging
import sys
from pathlib import Path

import click

from wetshear import __version__


class _Group(click.Group):
    def invoke(self, ctx):
        from wetshear.errors import WetshearError

        try:
            return super().invoke(ctx)
        except WetshearError as exc:
            if ctx.obj and ctx.obj.get("debug"):
                raise
            click.echo(f"wetshear: error: {exc}", err=True)
            sys.exit(exc.exit_code)


CAMPAIGN = click.Path(exists=True, dir_okay=False, path_type=Path)

#: Every command shows the defaults of its options in --help.
CONTEXT = {"show_default": True, "help_option_names": ["-h", "--help"]}


def configure_logging(verbose: int, quiet: int) -> int:
    """Log level of the ``wetshear`` loggers from -v/-q: WARNING by default, -v INFO, -vv
    DEBUG (numba's own loggers too), -q ERROR only. Returns the level set."""
    level = {-1: logging.ERROR, 0: logging.WARNING, 1: logging.INFO}.get(
        max(-1, min(verbose - quiet, 2)), logging.DEBUG)
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("%(levelname)s %(name)s: %(message)s"))
    root = logging.getLogger("wetshear")
    for h in list(root.handlers):
        if getattr(h, "_wetshear_cli", False):
            root.removeHandler(h)
    handler._wetshear_cli = True  # type: ignore[attr-defined]
    root.addHandler(handler)
    root.setLevel(level)
    logging.getLogger("numba").setLevel(level if level <= logging.DEBUG else logging.WARNING)
    return level


@click.group(cls=_Group, context_settings=CONTEXT)
@click.version_option(__version__, prog_name="wetshear")
@click.option("--debug", is_flag=True, help="Show full tracebacks.")
@click.option("-v", "--verbose", count=True, help="More log output (-v info, -vv debug).")
@click.option("-q", "--quiet", count=True, help="Less log output (errors only).")
@click.pass_context
def main(ctx, debug, verbose, quiet):
    """Steady-shear campaigns of wet granular materials and dense suspensions."""
    ctx.ensure_object(dict)
    ctx.obj["debug"] = debug
    ctx.obj["log_level"] = configure_logging(verbose, quiet)


@main.command()
@click.argument("campaign", type=CAMPAIGN)
@click.option("--json", "as_json", is_flag=True, help="Print the runs as a JSON list.")
def expand(campaign, as_json):
    """List the runs CAMPAIGN defines (no side effects)."""
    from wetshear.campaign.commands import expand_command

    expand_command(campaign, as_json=as_json)


@main.command()
@click.argument("campaign", type=CAMPAIGN)
@click.option("-j", "--jobs", type=click.IntRange(min=1), default=None,
              help="Concurrent runs (default: the campaign's executor.jobs).")
@click.option("--executor", type=click.Choice(["local", "dask"]), default=None,
              help="Where the runs execute (default: the campaign's executor.kind).")
@click.option("--scheduler", default=None, help="Dask scheduler address (tcp://host:port).")
@click.option("--only", default=None, help="Select runs, e.g. 'Pstar=1,I<0.1'.")
@click.option("--dry-run", is_flag=True, help="Say what would run, run nothing.")
def run(campaign, jobs, executor, scheduler, only, dry_run):
    """Run (or resume, or extend) every run of CAMPAIGN."""
    from wetshear.execution.commands import run_command

    sys.exit(run_command(campaign, jobs=jobs, executor=executor, scheduler=scheduler,
                         only=only, dry_run=dry_run))


@main.command()
@click.argument("campaign", type=CAMPAIGN)
@click.option("--json", "as_json", is_flag=True, help="Print JSON instead of a table.")
def status(campaign, as_json):
    """Table of the runs of CAMPAIGN: state, strain, wall time, steps per unit strain, mu*, Phi."""
    from wetshear.execution.commands import status_command

    status_command(campaign, as_json=as_json)


@main.command()
@click.argument("campaign", type=CAMPAIGN)
@click.option("--cores", type=click.IntRange(min=1), default=None,
              help="Cores per machine (default: this machine's; a SLURM campaign's "
                   "executor.options.cores).")
@click.option("-j", "--jobs", type=click.IntRange(min=1), default=None,
              help="Concurrent runs per machine (default as `wetshear run`: executor.jobs, "
                   "else one run per core).")
@click.option("--threads", type=click.IntRange(min=1), default=None,
              help="Threads per run (default: cores // jobs).")
@click.option("--nodes", type=click.IntRange(min=1), default=None,
              help="Machines (SLURM nodes) of --cores cores each (default 1; a SLURM "
                   "campaign's executor.options.jobs).")
@click.option("--only", default=None, help="Plan only these runs, e.g. 'Pstar=1,I<0.1'.")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")
def plan(campaign, cores, jobs, threads, nodes, only, as_json):
    """Predict steps, CPU hours, memory and wall time of CAMPAIGN before running it."""
    from wetshear.execution.plan import plan_command

    plan_command(campaign, cores=cores, jobs=jobs, threads=threads, nodes=nodes, only=only,
                 as_json=as_json)


_RECOMPUTE_HELP = ("Re-analyse each finished run's stored samples with this version's "
                   "estimators (transient, error bars, drift, order) instead of its result.json "
                   "(left as it is).")


@main.command()
@click.argument("campaign", type=CAMPAIGN)
@click.option("--recompute", is_flag=True, help=_RECOMPUTE_HELP)
def merge(campaign, recompute):
    """Merge all runs of CAMPAIGN into <output>/dataset.nc."""
    from wetshear.analysis.commands import merge_command

    merge_command(campaign, recompute=recompute)


@main.command()
@click.argument("source", type=click.Path(exists=True, dir_okay=False, path_type=Path))
@click.option("--include-localized", is_flag=True, help="Also fit localized runs.")
@click.option("--include-drifting", is_flag=True,
              help="Also fit runs whose steady window still drifts (mu, Phi or eta_r).")
@click.option("--include-ordered", is_flag=True,
              help="Also fit runs whose packing ordered (crystallised: bond order Q6 > 0.15).")
@click.option("--exclude-no-plateau", is_flag=True,
              help="Leave out values whose blocking error reached no plateau (an extrapolated bar).")
@click.option("--recompute", is_flag=True, help=_RECOMPUTE_HELP + " Campaign files only.")
@click.option("--no-figures", is_flag=True, help="Skip the standard figures.")
def analyse(source, include_localized, include_drifting, include_ordered, exclude_no_plateau,
            recompute, no_figures):
    """Fit the constitutive laws (CAMPAIGN.yaml or dataset.nc); write fits and figures."""
    from wetshear.analysis.commands import analyse_command

    analyse_command(source, include_localized=include_localized, figures=not no_figures,
                    include_drifting=include_drifting, include_no_plateau=not exclude_no_plateau,
                    include_ordered=include_ordered, recompute=recompute)


@main.command()
@click.argument("run_dir", type=click.Path(exists=True, file_okay=False, path_type=Path))
@click.option("--no-plots", is_flag=True, help="Print the summary only; write no plots.")
@click.option("--render", is_flag=True,
              help="Also draw the cell (grains by peculiar velocity, force network) into "
                   "RUN_DIR/plots/snapshot.png.")
def show(run_dir, no_plots, render):
    """Summary of one run; writes its time-series and microstructure plots."""
    from wetshear.analysis.show import show_command

    show_command(run_dir, plots=not no_plots, render=render)


@main.command()
@click.argument("run_dir", type=click.Path(exists=True, file_okay=False, path_type=Path))
@click.option("--format", "fmt", type=click.Choice(["gsd", "xyz"]), default="gsd",
              help="gsd: HOOMD schema (grains, pairs as bonds, the sheared box; OVITO, freud, "
                   "VMD); xyz: extended XYZ (grains only; OVITO, ASE, VMD).")
@click.option("--frames", type=click.Choice(["final", "checkpoints", "snapshots"]),
              default="final",
              help="final: the newest checkpoint; checkpoints: every kept one; snapshots: the "
                   "frames recorded by sample.snapshots.")
@click.option("-o", "--output", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="File to write (default RUN_DIR/export/FRAMES.FORMAT).")
def export(run_dir, fmt, frames, output):
    """Write a run's states as a trajectory that standard viewers open."""
    from wetshear.analysis.export import export_command

    export_command(run_dir, fmt=fmt, frames=frames, output=output)


@main.group(context_settings=CONTEXT)
def orphans():
    """Finished runs under a campaign's output folder that the campaign no longer names
    (after an upgrade or an edit changed their parameters): list, adopt or archive them.
    Nothing is ever deleted (docs/campaigns.md, 'Upgrades')."""


@orphans.command("list")
@click.argument("campaign", type=CAMPAIGN)
def orphans_list(campaign):
    """List the orphaned runs of CAMPAIGN with the parameters that differ."""
    from wetshear.campaign.expand import load_campaign
    from wetshear.execution.orphans import orphan_report

    click.echo("\n".join(orphan_report(load_campaign(campaign), limit=10**9)) or "no orphaned runs")


@orphans.command("adopt")
@click.argument("campaign", type=CAMPAIGN)
@click.argument("run_id")
@click.option("--into", default=None,
              help="Campaign run id to adopt it as (default: the closest run of the campaign).")
def orphans_adopt(campaign, run_id, into):
    """Make the orphaned run RUN_ID a run of CAMPAIGN (its old parameters are kept beside it)."""
    from wetshear.campaign.expand import load_campaign
    from wetshear.execution.orphans import adopt

    click.echo(f"adopted {run_id} as {adopt(load_campaign(campaign), run_id, into)}")


@orphans.command("archive")
@click.argument("campaign", type=CAMPAIGN)
@click.argument("run_id", required=False)
@click.option("--all", "all_", is_flag=True, help="Archive every orphaned finished run.")
def orphans_archive(campaign, run_id, all_):
    """Move the orphaned run RUN_ID (or --all of them) to <output>/archive/."""
    from wetshear.campaign.expand import load_campaign
    from wetshear.errors import InputError
    from wetshear.execution.orphans import archive, find_orphans

    c = load_campaign(campaign)
    ids = [o.run_id for o in find_orphans(c)] if all_ else [run_id] if run_id else []
    if not ids:
        raise InputError("name a run id or give --all", file=str(campaign))
    for rid in ids:
        click.echo(f"archived {rid} to {archive(c, rid)}")


#: Options of ``bench`` that only one engine has.
BENCH_ONLY = {"Pstar": "dem", "Vi": "suspension"}


@main.command()
@click.option("--engine", type=click.Choice(["dem", "suspension"]), default="dem",
              help="Engine to benchmark.")
@click.option("--N", "N", type=click.IntRange(min=2), default=None,
              help="Number of grains (default: dem 4000, suspension 1372).")
@click.option("--threads", type=click.IntRange(min=1), default=1,
              help="Numba threads of the engine.")
@click.option("--Pstar", "Pstar", type=float, default=None,
              help="Reduced pressure P* (dem only; default inf = dry).")
@click.option("--Vi", "Vi", type=float, default=None,
              help="Viscous number (suspension only; default 0.01).")
@click.option("--steps", type=click.IntRange(min=1), default=None,
              help="Timed steps after the flow is established (default: the engine's).")
@click.option("--json", "as_json", is_flag=True,
              help="Print one JSON object (engine, N, threads, steps, seconds, particle_steps_per_s).")
@click.option("--calibrate", is_flag=True,
              help="Measure this machine's throughput for `wetshear plan` and the ETAs of "
                   "`wetshear status` (both engines, a few minutes) and store it in the user "
                   "cache (one file per wetshear version).")
@click.pass_context
def bench(ctx, engine, N, threads, Pstar, Vi, steps, as_json, calibrate):
    """Engine throughput after the flow is established."""
    if calibrate:
        from wetshear.bench.calibration import calibrate_command

        calibrate_command(as_json=as_json)
        return
    given = {"Pstar": Pstar, "Vi": Vi}
    for name, owner in BENCH_ONLY.items():
        if given[name] is not None and owner != engine:
            raise click.UsageError(f"--{name} applies to --engine {owner} only, not to "
                                   f"--engine {engine}", ctx=ctx)
    if engine == "dem":
        from wetshear.bench.dem import bench_command

        bench_command(N=N, threads=threads, Pstar=float("inf") if Pstar is None else Pstar,
                      steps=steps, as_json=as_json)
    else:
        from wetshear.suspension.bench import bench_command

        bench_command(N=N, threads=threads, Vi=Vi, steps=steps, as_json=as_json)


if __name__ == "__main__":  # pragma: no cover
    main()
