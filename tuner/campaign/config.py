"""Campaign configuration: the YAML in ``configs/campaigns/`` and its resolved, self-contained snapshot.

A campaign file names a mission, a search space, a cost file, the optimizer and
the budget; relative paths are relative to the campaign file::

    name: testcase2_warm
    mission: ../missions/composite_train.yaml
    search_space: ../search_spaces/tight.yaml     # or an inline mapping
    cost: ../cost.yaml
    wind: false                                   # Dryden turbulence and mean wind
    flight_seed: 0                                # turbulence seed of every flight
    seed: 42                                      # optimizer seed
    optimizer: gwo
    optimizer_options:                            # per optimizer, used when that one runs
      gwo: {population: 30}
    budget: {evaluations: 3000}                   # or {time_s: 50400}
    backend: local
    workers: 2
    fixed_params: ../baselines/zn_paper_quad.params   # or a mapping; PX4 values under every candidate
    acoustics: true                               # false: no acoustic model (noise term 0, no receivers)
    # multi-objective (tuner.objectives.spec): optimizer nsga2, mobo or random
    objectives: [mission_time, energy, lamax_max_dBA]
    constraints: [completed, "mission_time <= 1.15 * baseline"]
    reference_point: {lamax_max_dBA: 90}          # hypervolume reference (default: from the baseline)
    # robust scoring (tuner.objectives.robust): every candidate on these turbulence seeds, instead of flight_seed
    flight_seeds: [0, 1, 2]
    aggregate: cvar_0.8                           # mean | cvar_0.8 | max
    robust_vehicles: [inertia_+30, motor_tau_x1.5]   # also (x seeds) on these perturbed vehicles (tuner.objectives.perturbed)
    # what the run recommends (tuner.campaign.readiness, tuner.campaign.validation); both on by default
    verify: {candidates: 5, criteria: ../verify_criteria.yaml}   # or false
    validation: {mission: ../missions/unseen_test.yaml, seeds: {first: 1000, count: 10}}   # or false

A search space file is :class:`tuner.space.search_space.SearchSpace`'s YAML; its ``warm_start``
may also be the path of a ``.params`` file (e.g. the Ziegler-Nichols baseline),
from which the free parameters' values are taken. ``fixed_params`` given as a
``.params`` file keeps only the parameters the search space does not tune. Every parameter name and bound
is checked against the vehicle's parameter table (PX4 hard limits): a value the
vehicle would refuse is a configuration error here, not a failed flight later.

The snapshot (:meth:`CampaignConfig.to_snapshot`) inlines the mission, search
space and cost, so a run directory can be resumed even if the files change.
"""
from __future__ import annotations

import copy
import math
from dataclasses import MISSING, dataclass, field, fields, replace
from pathlib import Path

from tuner.scoring.cost import RECEIVER_TERMS
from tuner.campaign.config_files import _resolve, load_yaml
from tuner.errors import TunerError
from tuner.optimizers import MULTI_OBJECTIVE, OPTIMIZERS  # the registry: imports no optimizer library

OPTIMIZER_NAMES = (*OPTIMIZERS, *MULTI_OBJECTIVE)
_KEYS = {"name", "description", "mission", "search_space", "cost", "vehicle", "wind", "flight_seed", "seed",
         "optimizer", "optimizer_options", "budget", "backend", "workers", "connect", "fixed_params",
         "acoustics", "objectives", "constraints", "reference_point", "flight_seeds", "aggregate",
         "verify", "validation", "robust_vehicles"}
# backends that fly a request's own turbulence seed (EvalRequest.seed): robust scoring needs one
_PER_REQUEST_SEED = ("local", "ray")


def _default(module: str, name: str):
    import importlib

    return getattr(importlib.import_module(module), name)()


@dataclass
class CampaignConfig:
    name: str
    mission: dict  # mission YAML content (sitl.mission.mission.mission_from_dict input)
    space_data: dict  # SearchSpace.from_dict input, warm start resolved to values
    cost_data: dict  # CostSpec.from_dict input
    optimizer: str = "gwo"
    optimizer_options: dict = field(default_factory=dict)  # optimizer name -> its options
    budget_evaluations: int | None = None
    budget_time_s: float | None = None
    seed: int = 0
    flight_seed: int = 0
    wind: bool = True
    vehicle: str | None = None
    backend: str = "local"
    workers: int = 1
    connect: str | None = None
    fixed_params: dict = field(default_factory=dict)
    description: str = ""
    acoustics: bool = True
    objectives: list = field(default_factory=list)  # names (tuner.objectives.spec); empty: single-objective
    constraints: list = field(default_factory=list)
    reference_point: dict = field(default_factory=dict)
    flight_seeds: list = field(default_factory=list)  # robust scoring (tuner.objectives.robust); empty: flight_seed only
    aggregate: str = "mean"
    robust_vehicles: list = field(default_factory=list)  # perturbed vehicles (tuner.objectives.perturbed); empty: nominal only
    verify: dict = field(default_factory=lambda: _default("tuner.campaign.readiness", "default_verify"))
    validation: dict = field(default_factory=lambda: _default("tuner.campaign.validation", "default_validation"))
    source: str = ""

    # -- derived objects ---------------------------------------------------------------------
    def space(self):
        from tuner.space.search_space import SearchSpace

        return SearchSpace.from_dict(self.space_data, source=f"{self.source}: search_space")

    def cost(self):
        from tuner.scoring.cost import CostSpec

        spec = CostSpec.from_dict(self.cost_data, source=f"{self.source}: cost")
        objectives = self.objective_spec()
        heard = objectives.receiver_terms() if objectives is not None else ()
        return replace(spec, receivers=heard, acoustics=self.acoustics)

    def objective_spec(self):
        """The :class:`tuner.objectives.spec.ObjectiveSpec` of a multi-objective campaign, None otherwise."""
        from tuner.objectives.spec import ObjectiveSpec

        return ObjectiveSpec.check(self.objectives, self.constraints, self.reference_point,
                                   src=self.source or "campaign", acoustics=self.acoustics,
                                   warm_start=bool(self.space_data.get("warm_start")))

    def options_for_optimizer(self) -> dict:
        return dict(self.optimizer_options.get(self.optimizer, {}))

    def eval_setup(self):
        from tuner.backends.base import EvalSetup

        from tuner.campaign.readiness import quick_check_needed, search_constraint_on

        # Flown in the workers beside each flight only where it needs no bound (a multi-objective campaign's
        # `flyable` constraint: every check in full) and one request is one flight (robust scoring flies several
        # per candidate; the campaign then checks the candidate once itself). Under the single-objective penalty
        # the campaign asks for each check once its generation has flown (tuner.campaign.check_order).
        one_flight = not (self.flight_seeds or self.robust_vehicles)
        ready = ({"criteria": copy.deepcopy(self.verify.get("criteria"))}
                 if quick_check_needed(self) and one_flight and not search_constraint_on(self) else None)
        return EvalSetup(mission=copy.deepcopy(self.mission), cost=self.cost(), seed=self.flight_seed, wind=self.wind,
                         vehicle=self.vehicle, fixed_params=dict(self.fixed_params), readiness=ready)

    def to_snapshot(self) -> dict:
        d = {k: copy.deepcopy(getattr(self, k)) for k in self.__dataclass_fields__}
        d["format"] = 1
        return d

    @classmethod
    def from_snapshot(cls, data: dict, source: str) -> "CampaignConfig":
        if not isinstance(data, dict) or data.get("format") != 1:
            raise TunerError(f"{source}: not a campaign snapshot written by this tuner")
        d = {k: v for k, v in data.items() if k in cls.__dataclass_fields__}
        missing = [f.name for f in fields(cls) if f.default is MISSING and f.default_factory is MISSING and f.name not in d]
        if missing:
            raise TunerError(f"{source}: missing key {missing[0]!r}")
        cfg = cls(**d)
        cfg.source = source
        cfg.validate()
        return cfg

    def with_overrides(self, **kw) -> "CampaignConfig":
        kw = {k: v for k, v in kw.items() if v is not None}
        cfg = replace(self, **kw)
        if "budget_evaluations" in kw:
            cfg.budget_time_s = None if "budget_time_s" not in kw else cfg.budget_time_s
        elif "budget_time_s" in kw:
            cfg.budget_evaluations = None
        cfg.validate()
        return cfg

    def validate(self) -> None:
        """Check everything that can be checked before flying; errors name the field."""
        src = self.source or "campaign"
        if self.optimizer not in OPTIMIZER_NAMES:
            raise TunerError(f"{src}: optimizer: unknown {self.optimizer!r} (expected one of {', '.join(OPTIMIZER_NAMES)})")
        self._check_robust(src)
        from tuner.campaign.readiness import check_verify
        from tuner.campaign.validation import check_validation

        check_verify(self.verify, src)
        check_validation(self, src)
        multi = self.objective_spec() is not None
        if multi and self.optimizer not in MULTI_OBJECTIVE:
            raise TunerError(f"{src}: optimizer: {self.optimizer} is single-objective and the campaign lists "
                             f"objectives (use one of {', '.join(MULTI_OBJECTIVE)})")
        if not multi and self.optimizer in MULTI_OBJECTIVE:
            raise TunerError(f"{src}: optimizer: {self.optimizer} is multi-objective: list the campaign's objectives")
        if self.budget_evaluations is None and self.budget_time_s is None:
            raise TunerError(f"{src}: budget: give evaluations or time_s")
        if self.budget_evaluations is not None and (not isinstance(self.budget_evaluations, int) or self.budget_evaluations < 1):
            raise TunerError(f"{src}: budget.evaluations: must be a positive integer, got {self.budget_evaluations!r}")
        if self.budget_time_s is not None and not (math.isfinite(self.budget_time_s) and self.budget_time_s > 0):
            raise TunerError(f"{src}: budget.time_s: must be a positive number of seconds, got {self.budget_time_s!r}")
        if not isinstance(self.workers, int) or self.workers < 1:
            raise TunerError(f"{src}: workers: must be a positive integer, got {self.workers!r}")
        from tuner.backends import BACKENDS

        if self.backend not in BACKENDS:
            raise TunerError(f"{src}: backend: unknown {self.backend!r} (expected one of {', '.join(BACKENDS)})")
        for key in ("seed", "flight_seed"):
            v = getattr(self, key)
            if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                raise TunerError(f"{src}: {key}: must be a non-negative integer, got {v!r}")
        space = self.space()
        check_space_against_table(space, f"{src}: search_space")
        cost = self.cost()
        from sitl.params.store import validate

        from sitl.errors import ParamError

        for k, v in self.fixed_params.items():
            try:
                validate(k, v, source=f"{src}: fixed_params")
            except ParamError as exc:
                raise TunerError(str(exc)) from None
        overlap = set(self.fixed_params) & set(space.all_names)
        if overlap:
            raise TunerError(f"{src}: fixed_params: {sorted(overlap)[0]} is also tuned in the search space")
        from sitl.mission.mission import mission_from_dict

        mission_from_dict(copy.deepcopy(self.mission), source=f"{src}: mission")
        if self.robust_vehicles:
            from tuner.objectives.perturbed import check_robust_vehicles

            check_robust_vehicles(self.robust_vehicles, self.vehicle, self.fixed_params, src)
        if not self.acoustics:
            heard = [k for k in RECEIVER_TERMS if cost.weights.get(k, 0.0) > 0]
            if heard:
                raise TunerError(f"{src}: cost: weights.{heard[0]} needs the acoustic model, and the campaign has "
                                 f"acoustics: false")

    def _check_robust(self, src: str) -> None:
        from tuner.objectives.robust import AGGREGATES

        if not isinstance(self.acoustics, bool):
            raise TunerError(f"{src}: acoustics: must be true or false, got {self.acoustics!r}")
        seeds = self.flight_seeds
        if not isinstance(seeds, list) or any(isinstance(s, bool) or not isinstance(s, int) or s < 0 for s in seeds):
            raise TunerError(f"{src}: flight_seeds: must be a list of non-negative integers, got {seeds!r}")
        if len(set(seeds)) != len(seeds):
            raise TunerError(f"{src}: flight_seeds: seed {next(s for s in seeds if seeds.count(s) > 1)} twice")
        if self.aggregate not in AGGREGATES:
            raise TunerError(f"{src}: aggregate: unknown {self.aggregate!r} (expected one of {', '.join(AGGREGATES)})")
        if seeds and not self.wind:
            raise TunerError(f"{src}: flight_seeds: the campaign flies without turbulence (wind: false), every "
                             f"seed would fly the same")
        if seeds and self.backend not in _PER_REQUEST_SEED:
            raise TunerError(f"{src}: flight_seeds: the {self.backend} backend flies one turbulence seed per "
                             f"vehicle; robust scoring runs on {' or '.join(_PER_REQUEST_SEED)}")


def check_space_against_table(space, where: str) -> None:
    """Every name a PX4 parameter of the vehicle, every bound inside its hard limits."""
    from sitl.params.table import PARAMS

    for r in space.ranges:
        d = PARAMS.get(r.name)
        if d is None:
            raise TunerError(f"{where}: parameters.{r.name}: unknown parameter (not in the vehicle's parameter table)")
        if d.is_int:
            raise TunerError(f"{where}: parameters.{r.name}: integer parameters can't be tuned")
        for bound, v in (("lower", r.lower), ("upper", r.upper)):
            if not d.min <= v <= d.max:
                raise TunerError(f"{where}: parameters.{r.name}.{bound}: {v:g} outside the vehicle's limits "
                                 f"[{d.min:g}, {d.max:g}] {d.unit}".rstrip())
    for follower, driver in space.tied.items():
        d = PARAMS.get(follower)
        if d is None:
            raise TunerError(f"{where}: tied.{follower}: unknown parameter (not in the vehicle's parameter table)")
        r = space.ranges[space.names.index(driver)]
        if r.lower < d.min or r.upper > d.max:
            raise TunerError(f"{where}: tied.{follower}: follows {driver} in [{r.lower:g}, {r.upper:g}], outside its "
                             f"limits [{d.min:g}, {d.max:g}]")


def load_space_data(data, source: Path, field_name: str = "search_space") -> dict:
    """Search-space mapping with a ``warm_start`` file path replaced by its values."""
    if not isinstance(data, dict):
        raise TunerError(f"{source}: {field_name}: must be a mapping or a file path, got {data!r}")
    data = copy.deepcopy(data)
    warm = data.get("warm_start")
    if isinstance(warm, str):
        from sitl.errors import SitlError
        from sitl.params.store import read_params_file

        p = _resolve(source, warm, f"{field_name}.warm_start")
        try:
            values = read_params_file(p)
        except SitlError as exc:
            raise TunerError(str(exc)) from None
        free = list((data.get("parameters") or {}).keys())
        missing = [n for n in free if n not in values]
        if missing:
            raise TunerError(f"{p}: warm start lacks {', '.join(missing)} (needed by {source}: {field_name})")
        data["warm_start"] = {n: values[n] for n in free}
    return data


def _vehicle(path: Path, value) -> str:
    """``vehicle:``: a preset name (configs/vehicles/<name>.yaml) or a file relative to the campaign file."""
    from sitl.vehicle.airframe import CONFIG_DIR, preset_names

    if isinstance(value, str) and value in preset_names() and not (path.parent / value).is_file():
        return str(CONFIG_DIR / "vehicles" / f"{value}.yaml")
    p = _resolve(path, value, "vehicle")
    if not p.is_file():
        raise TunerError(f"{path}: vehicle: {value!r} is neither a file nor a preset ({', '.join(preset_names())})")
    return str(p)


def load_campaign(path: str | Path) -> CampaignConfig:
    path = Path(path)
    data = load_yaml(path, "campaign file")
    if not isinstance(data, dict):
        raise TunerError(f"{path}: a campaign must be a mapping (name, mission, search_space, cost, ...)")
    for k in data:
        if k not in _KEYS:
            raise TunerError(f"{path}: {k}: unknown field (known: {', '.join(sorted(_KEYS))})")
    for k in ("mission", "search_space", "cost"):
        if k not in data:
            raise TunerError(f"{path}: {k}: missing")
    mission_path = _resolve(path, data["mission"], "mission")
    mission = load_yaml(mission_path, "mission file")
    if not isinstance(mission, dict):
        raise TunerError(f"{mission_path}: a mission must be a mapping")
    mission.setdefault("name", mission_path.stem)
    ss = data["search_space"]
    if isinstance(ss, str):
        ss_path = _resolve(path, ss, "search_space")
        space_data = load_space_data(load_yaml(ss_path, "search space file"), ss_path, "search space")
    else:
        space_data = load_space_data(ss, path)
    cost_path = _resolve(path, data["cost"], "cost")
    cost_data = load_yaml(cost_path, "cost file")
    budget = data.get("budget") or {}
    if not isinstance(budget, dict) or not set(budget) <= {"evaluations", "time_s"}:
        raise TunerError(f"{path}: budget: must be a mapping with evaluations or time_s, got {budget!r}")
    opts = data.get("optimizer_options") or {}
    if not isinstance(opts, dict):
        raise TunerError(f"{path}: optimizer_options: must be a mapping of optimizer -> options, got {opts!r}")
    for k, v in opts.items():
        if k not in OPTIMIZER_NAMES:
            raise TunerError(f"{path}: optimizer_options.{k}: unknown optimizer (expected one of {', '.join(OPTIMIZER_NAMES)})")
        if not isinstance(v, dict):
            raise TunerError(f"{path}: optimizer_options.{k}: must be a mapping of option -> value, got {v!r}")
    fixed = data.get("fixed_params") or {}
    if isinstance(fixed, str):
        from sitl.errors import SitlError
        from sitl.params.store import read_params_file

        try:
            values = read_params_file(_resolve(path, fixed, "fixed_params"))
        except SitlError as exc:
            raise TunerError(str(exc)) from None
        tuned = set((space_data.get("parameters") or {})) | set((space_data.get("tied") or {}))
        fixed = {k: v for k, v in values.items() if k not in tuned}
    if not isinstance(fixed, dict):
        raise TunerError(f"{path}: fixed_params: must be a mapping of PX4 name -> value or a .params file, got {fixed!r}")
    wind = data.get("wind", True)
    if not isinstance(wind, bool):
        raise TunerError(f"{path}: wind: must be true or false, got {wind!r}")
    vehicle = data.get("vehicle")
    if vehicle is not None:
        vehicle = _vehicle(path, vehicle)
    time_s = budget.get("time_s")
    robust = _robust_fields(data, path)
    from tuner.campaign.readiness import verify_fields
    from tuner.campaign.validation import validation_fields

    if "robust_vehicles" in data:
        rv = data["robust_vehicles"]
        if not isinstance(rv, list) or not rv:
            raise TunerError(f"{path}: robust_vehicles: must list at least one perturbed vehicle, got {rv!r}")
        robust["robust_vehicles"] = rv
    robust["verify"] = verify_fields(data, path)
    robust["validation"] = validation_fields(data, path)
    cfg = CampaignConfig(
        name=str(data.get("name", path.stem)), mission=mission, space_data=space_data, cost_data=cost_data,
        optimizer=str(data.get("optimizer", "gwo")), optimizer_options=dict(opts),
        budget_evaluations=budget.get("evaluations"), budget_time_s=None if time_s is None else _num(time_s, path, "budget.time_s"),
        seed=data.get("seed", 0), flight_seed=robust.pop("flight_seed", data.get("flight_seed", 0)), wind=wind, vehicle=vehicle,
        backend=str(data.get("backend", "local")), workers=data.get("workers", 1), connect=data.get("connect"),
        fixed_params={str(k): v for k, v in fixed.items()}, description=str(data.get("description", "")),
        acoustics=data.get("acoustics", True), objectives=data.get("objectives") or [],
        constraints=data.get("constraints") or [], reference_point=data.get("reference_point") or {},
        source=str(path), **robust,
    )
    cfg.validate()
    return cfg


def _robust_fields(data: dict, path: Path) -> dict:
    """``flight_seeds`` and ``aggregate`` as written (an empty list is an error, not "no robust scoring")."""
    if "flight_seeds" not in data:
        if "aggregate" in data and "robust_vehicles" not in data:
            raise TunerError(f"{path}: aggregate: only with flight_seeds or robust_vehicles (it aggregates over them)")
        return {"aggregate": data["aggregate"]} if "aggregate" in data else {}
    seeds = data["flight_seeds"]
    if not isinstance(seeds, list) or not seeds:
        raise TunerError(f"{path}: flight_seeds: must list at least one turbulence seed, got {seeds!r}")
    if "flight_seed" in data:
        raise TunerError(f"{path}: flight_seed: give flight_seed or flight_seeds, not both")
    return {"flight_seeds": seeds, "flight_seed": seeds[0] if isinstance(seeds[0], int) else 0,
            "aggregate": data.get("aggregate", "mean")}


def _num(v, path, field_name) -> float:
    try:
        return float(v)
    except (TypeError, ValueError):
        raise TunerError(f"{path}: {field_name}: must be a number, got {v!r}") from None
