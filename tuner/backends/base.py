"""The evaluation-backend contract shared by the ``local`` and ``mavlink`` backends.

A campaign fixes an :class:`EvalSetup` (mission, cost, turbulence seed, wind,
vehicle, parameters held fixed) and hands the backend one :class:`EvalRequest`
per candidate: an index and the PX4 parameter values to fly. The backend flies
the mission with those values, computes the cost with :func:`tuner.scoring.cost.flight_cost`
and returns an :class:`EvalResult` through a ``concurrent.futures.Future``, so the
campaign can keep several evaluations in flight and collect them as they finish.

Rules every backend keeps:

* The same parameters, seed and setup give the same cost on every backend
  (the local and MAVLink backends agree to 1e-6 relative).
* A flight that cannot be evaluated (the vehicle refused a value, the SITL died
  twice) comes back with ``ok=False``, ``cost=inf`` and a one-line ``error``;
  infrastructure failures are retried before that.
* ``submit`` never blocks on the flight itself; ``evaluate`` is ``submit().result()``.
* A backend that flies in this machine's processes may also offer ``submit_check(values, vehicle, criteria,
  deficit_above)``: the quick readiness check on its workers (:class:`tuner.backends.local.LocalBackend`); for
  one that does not, the campaign checks here.

How a backend scores: it flies ``setup.fixed_params`` overlaid with ``req.params``
(the vehicle validates and rounds them once, as it stores them; the result's ``params`` are
the values it flew, REAL32 as float32, which is what the history records), watches the running
flight with :class:`tuner.scoring.feasibility.AbortMonitor` (fed each new block of rows: time,
NED position, mission item) and stops it at the first failing row -- or, when it
cannot watch the rows as they are flown (``mavlink``), applies the monitor to the
complete record afterwards (:func:`tuner.backends.evaluation.conclude_record`), which cuts it at
the same row -- then hands the complete flight record (a ``FlightRecord``, or the
same arrays with meta ``waypoints_ned_m``, ``waypoint_commands``,
``waypoints_total``, ``waypoints_reached``, ``completed``, ``crashed``,
``time_limit_s`` and ``params``) to :func:`tuner.backends.evaluation.score_flight`.
"""
from __future__ import annotations

import math
from abc import ABC, abstractmethod
from concurrent.futures import Future
from dataclasses import dataclass, field

from tuner.scoring.cost import CostSpec


@dataclass(frozen=True)
class EvalSetup:
    """What stays the same for every evaluation of a campaign.

    ``mission``: mission YAML path; ``seed``: turbulence seed of every flight (the
    same for all candidates, so costs compare like for like); ``fixed_params``: PX4
    values applied under each candidate's (e.g. gains that are not tuned).
    """

    mission: str
    cost: CostSpec
    seed: int = 0
    wind: bool = True
    vehicle: str | None = None
    fixed_params: dict = field(default_factory=dict)
    # {"criteria": overrides of configs/verify.yaml or None} to run the quick margin check (tuner.verify.quick) in
    # full after each flight where it is flown in-process (the local backend's workers, in parallel): a
    # multi-objective campaign's `flyable` constraint; None: not run there (the campaign asks for it where needed).
    readiness: dict | None = None
    # A whole PX4 parameter file the in-process vehicle boots with (a sitl.params.px4_file.Px4ParamsFile:
    # read, validated and warned about once, values outside PX4's range kept, as PX4 keeps them), under
    # fixed_params and each request's; only the local backend flies it (`tuner fly --params`).
    vehicle_params: object = None


@dataclass(frozen=True)
class EvalRequest:
    index: int
    params: dict  # PX4 name -> value
    want_record: bool = False  # return the flight record and SWL too (for logging the best flight)
    seed: int | None = None  # turbulence seed of this flight (None: the setup's); robust scoring flies several


@dataclass
class EvalResult:
    index: int
    params: dict
    ok: bool
    cost: float  # inf when not ok
    terms: dict = field(default_factory=dict)  # weighted terms (sum = cost)
    raw: dict = field(default_factory=dict)  # unweighted terms
    metrics: dict = field(default_factory=dict)
    wall_s: float = 0.0
    cpu_s: float = 0.0  # CPU seconds the evaluation took in the tuner's own processes (0: flown elsewhere)
    error: str | None = None
    attempts: int = 1
    retried: list = field(default_factory=list)  # why each earlier attempt was flown again (one line each)
    record: object = None  # FlightRecord when requested
    swl_dB: object = None  # per-row SWL when requested and available
    readiness: dict | None = None  # the quick margin check's result (QuickResult.to_dict() + wall_s), when run
    per_seed: list | None = None  # robust scoring: each turbulence seed's result (tuner.objectives.robust)

    @classmethod
    def failure(cls, req: EvalRequest, error: str, wall_s: float = 0.0, attempts: int = 1) -> "EvalResult":
        return cls(req.index, dict(req.params), False, math.inf, wall_s=wall_s, error=error, attempts=attempts)


class Backend(ABC):
    """Flies candidates; see the module docstring. Use as a context manager."""

    name = ""

    def __init__(self, setup: EvalSetup, *, workers: int = 1) -> None:
        self.setup = setup
        self.workers = int(workers)

    def preflight(self) -> None:
        """Check what can be checked before a run directory is made (a cluster reachable); TunerError if not."""

    def start(self) -> None:
        """Bring up workers / vehicles. Idempotent."""

    @abstractmethod
    def submit(self, req: EvalRequest) -> Future:
        """Start one evaluation; the future resolves to an :class:`EvalResult`."""

    def evaluate(self, req: EvalRequest) -> EvalResult:
        return self.submit(req).result()

    def close(self) -> None:
        """Stop workers / vehicles. Safe to call twice."""

    def __enter__(self):
        self.start()
        return self

    def __exit__(self, *exc) -> None:
        self.close()
