"""The engine protocol: what the campaign layer knows of a simulation (nothing physical).

Every engine (``dem``, ``suspension``, and test engines) provides

* a **parameter model**: a pydantic ``BaseModel`` (``extra="forbid"``) holding every physical
  and numerical parameter with documented defaults and physical validators. The campaign
  layer validates ``base`` + one grid point with it and hashes ``model_dump(mode="json")``
  into the run id, so defaults must be explicit fields (never filled later);
* a **simulation class** implementing :class:`Simulation` below.

The runner drives a simulation HOOMD-style: ``advance_to(strain)`` runs compiled steps
until the next trigger event (a scalar sample, a microstructure sample, a checkpoint),
then calls the operations. Nothing in the step loop does I/O.

Determinism contract (``deterministic=True``): the trajectory is a pure function of the
parameters, the seed (or the chained start state) and the number of steps taken; it does
not depend on the thread count, on where ``advance_to`` stops between steps, or on
``state()``/``load_state()`` round trips. ``advance_to`` never shortens a step to land on a
target: it takes whole steps until ``strain >= target``.
"""

from __future__ import annotations

import abc
import importlib
import os
from dataclasses import dataclass
from typing import Any, Callable, ClassVar, Mapping

import numpy as np

State = dict[str, np.ndarray]
"""A complete engine state: flat mapping of names to numpy arrays (scalars as 0-d arrays).

Saving this mapping and loading it back must reproduce the trajectory bit for bit."""


class Simulation(abc.ABC):
    """One simulation of one run.

    Parameters
    ----------
    params : pydantic.BaseModel
        An instance of the engine's parameter model (already validated).
    threads : int
        Numba threads this run may use.
    deterministic : bool
        Thread-count independent, bitwise reproducible reductions.
    """

    name: ClassVar[str]

    #: Sample columns that must be finite; a non-finite value fails the run. ``None`` means
    #: every column. Engines list their state-health columns here so that measurements that
    #: are legitimately undefined at an instant (e.g. the fabric of distant bridges when no
    #: bridge exists) can be NaN; the statistics drop NaN samples column by column.
    finite_columns: ClassVar[tuple[str, ...] | None] = None

    #: Whether the engine has a threaded part (``threads`` > 1 can make it faster). Runs
    #: of an engine without one log that their extra threads stay idle.
    uses_threads: ClassVar[bool] = True

    #: Set by the runner before :meth:`initialize`: ``progress_hook(phase, **info)`` is
    #: what an engine may call during a long set-up (the dem engine's packing calls it
    #: after each minimisation with ``phase="packing"``); the runner shows it in
    #: ``progress.json``. ``None``: nobody listens. Never changes the trajectory.
    progress_hook: Callable[..., None] | None = None

    def __init__(self, params: Any, *, threads: int = 1, deterministic: bool = True):
        self.params = params
        self.threads = int(threads)
        self.deterministic = bool(deterministic)

    # -- creation -------------------------------------------------------------------------
    @abc.abstractmethod
    def initialize(self, seed: int, start: State | None = None) -> None:
        """Create the initial state: a fresh packing generated from ``seed``, or, when
        ``start`` is given (campaign chaining), the final state of another run re-used as
        the starting configuration (strain and time reset to 0, control parameters taken
        from ``self.params``)."""

    # -- state ----------------------------------------------------------------------------
    @abc.abstractmethod
    def state(self) -> State:
        """The complete state as a dict of arrays (copies)."""

    @abc.abstractmethod
    def load_state(self, state: State) -> None:
        """Restore a state produced by :meth:`state` (possibly by another process)."""

    # -- progress -------------------------------------------------------------------------
    @property
    @abc.abstractmethod
    def strain(self) -> float:
        """Accumulated shear strain gamma = integral of gamma_dot dt."""

    @property
    @abc.abstractmethod
    def time(self) -> float:
        """Simulated time (reduced units)."""

    @property
    @abc.abstractmethod
    def steps(self) -> int:
        """Number of time steps taken since initialization."""

    @abc.abstractmethod
    def advance_to(self, strain: float) -> None:
        """Take whole time steps until ``self.strain >= strain``.

        Raises :class:`wetshear.errors.RunFailure` on NaN, blow-up or excessive overlap."""

    # -- measurements ---------------------------------------------------------------------
    @abc.abstractmethod
    def sample(self) -> dict[str, float]:
        """Scalar observables at the current instant (one time-series row).

        Column names follow the dataset conventions of PRODUCT.md where they exist
        (``mu`` = |sigma_12|/sigma_22 instantaneous, ``Phi``, ``sigma22_over_P``, ``N1``,
        ``N2``, ``z_c``, ...), so that the time average of a column is the dataset
        variable of the same name. ``strain`` and ``time`` are added by the runner."""

    def microstructure(self) -> dict[str, np.ndarray]:
        """Coarser microstructure sample (histograms, profiles, ...); arrays of fixed
        shape from one call to the next. Default: nothing."""
        return {}

    def close(self) -> None:  # noqa: B027 - optional hook
        """Release resources (optional)."""


@dataclass(frozen=True)
class EngineEntry:
    """Where an engine lives: its parameter model and simulation class, imported lazily so
    that validating a campaign does not compile numba kernels."""

    name: str
    params_model: str  # "module:Class"
    simulation: str  # "module:Class"

    def load_params_model(self):
        return _import(self.params_model)

    def load_simulation(self) -> type[Simulation]:
        return _import(self.simulation)


def _import(path: str):
    module, _, attr = path.partition(":")
    return getattr(importlib.import_module(module), attr)


_ENGINES: dict[str, EngineEntry] = {
    "dem": EngineEntry("dem", "wetshear.dem.params:DEMParams", "wetshear.dem.engine:DEMSimulation"),
    "suspension": EngineEntry("suspension", "wetshear.suspension.params:SuspensionParams",
                              "wetshear.suspension.engine:SuspensionSimulation"),
}


def register_engine(name: str, params_model: str, simulation: str) -> None:
    """Register an extra engine (tests use this for their toy engine)."""
    _ENGINES[name] = EngineEntry(name, params_model, simulation)


def _extra_from_environment() -> None:
    # WETSHEAR_EXTRA_ENGINES="toy=tests.toy_engine:ToyParams:ToySimulation[;...]" lets
    # subprocesses and Dask workers started by the tests see test-only engines.
    spec = os.environ.get("WETSHEAR_EXTRA_ENGINES", "")
    for item in filter(None, (s.strip() for s in spec.split(";"))):
        name, _, rest = item.partition("=")
        module, params_cls, sim_cls = rest.split(":")
        register_engine(name, f"{module}:{params_cls}", f"{module}:{sim_cls}")


def engines() -> Mapping[str, EngineEntry]:
    """All known engines by name."""
    _extra_from_environment()
    return dict(_ENGINES)


def get_engine(name: str) -> EngineEntry:
    known = engines()
    if name not in known:
        from wetshear.errors import InputError

        raise InputError("unknown engine", key="engine", value=name,
                         allowed=" | ".join(k for k in known if k in ("dem", "suspension")))
    return known[name]
