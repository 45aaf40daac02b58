"""The contract between the campaign layer (what to run) and the execution layer (running it).

``wetshear.campaign`` turns a YAML file into a :class:`Campaign` holding a list of
:class:`RunSpec`; ``wetshear.execution`` only consumes these objects. The blocks a run
carries (:class:`StopRule`, :class:`SampleRule`, :class:`CheckpointRule`) and the
campaign's :class:`ExecutorSpec` are the validated pydantic models of the campaign file
(:mod:`wetshear.campaign.schema`), the one parameter model.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from wetshear.campaign.schema import CheckpointRule, ExecutorSpec, SampleRule, StopRule

__all__ = ["Campaign", "CheckpointRule", "ExecutorSpec", "RunSpec", "SampleRule", "StopRule"]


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
