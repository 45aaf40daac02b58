"""The contract between the campaign layer (what to run) and the execution layer (running it).

``wetshear.campaign`` turns a YAML file into a :class:`Campaign` holding a list of
:class:`RunSpec`; ``wetshear.execution`` only consumes these objects.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any


@dataclass(frozen=True)
class StopRule:
    """When a run is done: ``strain`` reached, or (after the transient and ``min_strain``)
    the blocking error bar of mu* below ``rel_error`` * mu*. ``None`` = not used."""

    strain: float
    rel_error: float | None = None
    min_strain: float | None = None


@dataclass(frozen=True)
class SampleRule:
    """Scalar time-series interval and microstructure interval, in strain units."""

    every_strain: float = 0.01
    microstructure_every_strain: float = 0.5


@dataclass(frozen=True)
class CheckpointRule:
    """Checkpoint at least every ``every_strain`` of strain and every ``every_seconds`` of
    wall time (whichever comes first), always at the end of a run."""

    every_strain: float = 1.0
    every_seconds: float = 300.0


@dataclass(frozen=True)
class RunSpec:
    """One run of a campaign.

    Attributes
    ----------
    run_id : str
        Stable hash of ``engine``, ``params``, ``seed`` and ``init`` (see
        :mod:`wetshear.campaign.identity`); never depends on stop/sample/checkpoint.
    engine : str
        Engine name (``dem``, ``suspension``).
    params : dict
        Resolved parameters: the engine parameter model's ``model_dump(mode="json")``
        (every default explicit; ``inf`` as the float ``inf``).
    seed : int
    axes : dict
        The values of the campaign axes for this run (``{"I": 0.1, "Pstar": inf}``), in
        axis order; these become the dataset dimensions.
    init : dict
        ``{"packing": "random"}`` or ``{"chain": axis, "from_run": run_id}``.
    after : str or None
        ``run_id`` this run must wait for (its predecessor in a chain), else ``None``.
    """

    run_id: str
    engine: str
    params: dict[str, Any]
    seed: int
    axes: dict[str, Any]
    init: dict[str, Any]
    stop: StopRule
    sample: SampleRule
    checkpoint: CheckpointRule
    deterministic: bool = True
    after: str | None = None


@dataclass(frozen=True)
class ExecutorSpec:
    """How to execute: ``kind`` = local | dask; ``jobs`` = concurrent runs (local);
    ``scheduler`` = Dask scheduler address; ``cluster`` = e.g. ``slurm``; ``options`` =
    extra keyword arguments for the cluster object."""

    kind: str = "local"
    jobs: int | None = None
    scheduler: str | None = None
    cluster: str | None = None
    options: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Campaign:
    """A validated, expanded campaign file."""

    name: str
    path: Path
    output: Path
    engine: str
    axes: dict[str, list[Any]]
    runs: list[RunSpec]
    executor: ExecutorSpec
    raw: dict[str, Any]

    def run_dir(self, run: RunSpec) -> Path:
        return self.output / "runs" / run.run_id
