"""Held-out validation ("claims that hold"): every recommended set re-flown against the baseline on unseen seeds.

After the search, each recommended gain set (best.params; for a front the knee, the quietest
point and every front point) and the baseline (the search space's warm start -- the
Ziegler-Nichols file in the shipped campaigns -- or ``validation.baseline``) fly the validation
mission (``validation.mission``, default the campaign's own) in Dryden turbulence on held-out
seeds (``validation.seeds``, default 10 seeds from 1000 on, never a seed the search flew: an
overlap is refused). Same seed, same turbulence for both, so each seed gives one paired
difference, candidate - baseline, per value; :mod:`tuner.objectives.paired_stats` turns them into an
estimate and a 95 % interval and says "not significant" when the interval contains 0.

Campaign key::

    validation:                      # or false: no validation
      mission: ../missions/unseen_test.yaml
      seeds: [1000, 1001, 1002, 1003, 1004, 1005, 1006, 1007, 1008, 1009]   # or {first: 1000, count: 10}
      baseline: ../baselines/zn_paper_quad.params                          # default: the warm start

Every flight is submitted at once to one backend (the campaign's workers in parallel); the
result is ``validation.json`` in the run directory.
"""
from __future__ import annotations

import contextlib
import copy
import math
import os
from pathlib import Path

from tuner.errors import TunerError

DEFAULT_FIRST_SEED = 1000
DEFAULT_COUNT = 10
VALIDATION_KEYS = {"mission", "seeds", "baseline"}
FILE = "validation.json"
IN_PROCESS_FLIGHTS = 60  # fewer flights than this fly in the tuner's process (no worker start-up)


def default_validation() -> dict:
    return {"enabled": True, "mission": None, "mission_file": None, "seeds": None, "baseline": None,
            "baseline_file": None}


def validation_fields(data: dict, path: Path) -> dict:
    """The campaign file's ``validation:`` resolved (files read, so the snapshot is self-contained)."""
    from tuner.campaign.config_files import _resolve, load_yaml

    v = data.get("validation", True)
    out = default_validation()
    if isinstance(v, bool):
        out["enabled"] = v
        return out
    if not isinstance(v, dict):
        raise TunerError(f"{path}: validation: must be true, false or a mapping "
                         f"({', '.join(sorted(VALIDATION_KEYS))}), got {v!r}")
    for k in v:
        if k not in VALIDATION_KEYS:
            raise TunerError(f"{path}: validation.{k}: unknown field (known: {', '.join(sorted(VALIDATION_KEYS))})")
    if v.get("mission") is not None:
        mpath = _resolve(path, v["mission"], "validation.mission")
        mission = load_yaml(mpath, "mission file")
        if not isinstance(mission, dict):
            raise TunerError(f"{mpath}: a mission must be a mapping")
        mission.setdefault("name", mpath.stem)
        out["mission"], out["mission_file"] = mission, os.path.normpath(mpath)
    seeds = v.get("seeds")
    if isinstance(seeds, dict):
        if set(seeds) != {"first", "count"}:
            raise TunerError(f"{path}: validation.seeds: a list of seeds or {{first: SEED, count: N}}, got {seeds!r}")
        first, count = seeds["first"], seeds["count"]
        for what, n in (("first", first), ("count", count)):
            if isinstance(n, bool) or not isinstance(n, int) or n < 0:
                raise TunerError(f"{path}: validation.seeds.{what}: must be a non-negative integer, got {n!r}")
        seeds = list(range(first, first + count))
    if seeds is not None:
        out["seeds"] = seeds
    if v.get("baseline") is not None:
        from sitl.errors import SitlError
        from sitl.params.store import read_params_file

        bpath = _resolve(path, v["baseline"], "validation.baseline")
        try:
            out["baseline"] = read_params_file(bpath)
        except SitlError as exc:
            raise TunerError(str(exc)) from None
        out["baseline_file"] = os.path.normpath(bpath)
    return out


def training_seeds(cfg) -> set[int]:
    return set(int(s) for s in cfg.flight_seeds) | {int(cfg.flight_seed)}


def seeds_of(cfg) -> list[int]:
    v = cfg.validation
    if v.get("seeds") is not None:
        return list(v["seeds"])
    first = max(DEFAULT_FIRST_SEED, max(training_seeds(cfg)) + 1)
    return list(range(first, first + DEFAULT_COUNT))


def check_validation(cfg, src: str) -> None:
    from tuner.objectives.paired_stats import MIN_SEEDS

    v = cfg.validation
    if not isinstance(v, dict) or not isinstance(v.get("enabled"), bool):
        raise TunerError(f"{src}: validation: not a validation setting this tuner wrote, got {v!r}")
    if not v["enabled"]:
        return
    seeds = v.get("seeds")
    if seeds is not None:
        if not isinstance(seeds, list) or any(isinstance(s, bool) or not isinstance(s, int) or s < 0 for s in seeds):
            raise TunerError(f"{src}: validation.seeds: must be a list of non-negative integers, got {seeds!r}")
        if len(set(seeds)) != len(seeds):
            raise TunerError(f"{src}: validation.seeds: seed {next(s for s in seeds if seeds.count(s) > 1)} twice")
        if len(seeds) < MIN_SEEDS:
            raise TunerError(f"{src}: validation.seeds: at least {MIN_SEEDS} seeds (a 95 % signed-rank interval "
                             f"needs them), got {len(seeds)}")
        overlap = sorted(set(seeds) & training_seeds(cfg))
        if overlap:
            raise TunerError(f"{src}: validation.seeds: seed {overlap[0]} is also a seed the search flies "
                             f"(flight_seed/flight_seeds); held-out seeds must be unseen")
    if v.get("mission") is not None:
        from sitl.mission.mission import mission_from_dict

        mission_from_dict(copy.deepcopy(v["mission"]), source=f"{v.get('mission_file') or src}: validation.mission")
    if v.get("baseline") is not None:
        from sitl.errors import ParamError
        from sitl.params.store import validate

        for k, val in v["baseline"].items():
            try:
                validate(k, val, source=f"{v.get('baseline_file') or src}: validation.baseline")
            except ParamError as exc:
                raise TunerError(str(exc)) from None


def baseline_params(cfg) -> tuple[dict, str]:
    """(the baseline's request parameters, where they come from)."""
    v = cfg.validation
    if v.get("baseline") is not None:
        return dict(v["baseline"]), v.get("baseline_file") or "validation.baseline"
    warm = cfg.space_data.get("warm_start")
    if warm:
        space = cfg.space()
        import numpy as np

        x = np.asarray(space.warm_start, dtype=float)
        return dict(space.to_params(x)), "the search space's warm start"
    return {}, "the vehicle's defaults under fixed_params"


def value_names(cfg) -> list[str]:
    """What the validation compares: the cost, every weighted term, energy, the receiver levels, the objectives."""
    from tuner.scoring.cost import LOUDNESS_TERMS, RECEIVER_TERMS, TERMS

    spec = cfg.cost()
    silent = () if cfg.acoustics else ("noise",)  # 0 on every flight without the acoustic model
    names = ["cost"] + [k for k in TERMS if spec.weights.get(k, 0.0) > 0 and k not in ("power", *silent)]
    names += ["energy"]
    if "mission_time" not in names:
        names.insert(1, "mission_time")
    if cfg.acoustics:
        names += [k for k in RECEIVER_TERMS if k not in LOUDNESS_TERMS]
    names += [k for k in cfg.objectives if k not in names]
    return names


def _receivers(cfg, names) -> tuple[str, ...]:
    from tuner.scoring.cost import RECEIVER_TERMS

    return tuple(k for k in RECEIVER_TERMS if k in names)


class Flights:
    """The held-out flights of one validation on the held-out seeds: the baseline's, submitted at once, then each
    set's as it becomes known (:meth:`submit`), collected at the end (:meth:`results`). A single-objective
    recommendation opens it before it verifies its candidates (tuner.campaign.recommend): the baseline needs
    nothing from that, and its flights run on a thread of their own (the local backend's one worker) meanwhile.
    ``n_sets``: how many sets will be submitted (the backend is sized for them)."""

    def __init__(self, cfg, n_sets: int, *, backend_factory=None) -> None:
        from dataclasses import replace

        from tuner.backends import make_backend
        from tuner.backends.base import EvalSetup

        self.names = value_names(cfg)
        self.seeds = seeds_of(cfg)
        mission = copy.deepcopy(cfg.validation.get("mission") or cfg.mission)
        spec = replace(cfg.cost(), receivers=_receivers(cfg, self.names))
        setup = EvalSetup(mission=mission, cost=spec, seed=self.seeds[0], wind=True, vehicle=cfg.vehicle,
                          fixed_params=dict(cfg.fixed_params))
        backend_name = cfg.backend if cfg.backend in ("local", "ray") else "local"  # a per-request seed is needed
        # Starting the local backend's worker processes costs ~2.5 s here (measured: 20 validation flights
        # of the unseen mission with receivers, 1.3-1.4 s in this process, 2.7-3.7 s over 2 fresh workers):
        # a validation of up to IN_PROCESS_FLIGHTS flights is flown in this process.
        flights = (n_sets + 1) * len(self.seeds)
        workers = 1 if backend_name == "local" and flights <= IN_PROCESS_FLIGHTS else cfg.workers
        make = backend_factory or (lambda s: make_backend(backend_name, s, workers=workers,
                                                          connect=cfg.connect if backend_name == "ray" else None))
        self._backend = make(setup)
        self._backend.__enter__()
        self._futures: dict[str, list] = {}
        self.baseline, self.baseline_source = baseline_params(cfg)
        self.submit("baseline", self.baseline)

    def submit(self, label: str, params: dict) -> None:
        """Start ``label``'s flights on every held-out seed (once: a set submitted before is under way)."""
        from tuner.backends.base import EvalRequest

        if label in self._futures:
            return
        n = len(self._futures)  # the request index: the label's place, the baseline first
        self._futures[label] = [self._backend.submit(EvalRequest(n, dict(params), seed=s)) for s in self.seeds]

    def drop(self, label: str) -> None:
        """``label``'s flights are not needed (a set started ahead that failed its check): those not begun never fly."""
        for fut in self._futures.pop(label, []):
            fut.cancel()

    def results(self, labels=None) -> dict:
        """{label: [{name: value} per seed]} of ``labels`` (default: everything submitted; waits for their flights)."""
        from tuner.objectives.spec import objective_values

        out: dict[str, list] = {}
        for label, futures in self._futures.items():
            if labels is not None and label not in labels:
                continue
            rows = []
            for fut in futures:
                res = fut.result()
                rows.append(objective_values(res.cost if res.ok else math.nan, res.raw if res.ok else {},
                                             res.metrics, self.names + ["completed"]))
            out[label] = rows
        return out

    def close(self) -> None:
        for futures in self._futures.values():
            for fut in futures:
                fut.cancel()  # not started yet: not flown (an interrupted recommendation)
        self._backend.__exit__(None, None, None)

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def validate_sets(cfg, entries: dict[int, dict], roles: dict[int, list[str]], *, backend_factory=None,
                  flights: Flights | None = None) -> dict:
    """validation.json's content for history ``entries`` (index -> entry) against the baseline; ``flights``: a
    :class:`Flights` already under way (its baseline's flights submitted), else one of its own."""
    from tuner.objectives.paired_stats import compare

    with contextlib.nullcontext(flights) if flights is not None else \
            Flights(cfg, len(entries), backend_factory=backend_factory) as flights:
        for i, e in entries.items():
            flights.submit(f"#{i}", e["params"])
        flown = flights.results(["baseline"] + [f"#{i}" for i in entries])
    base, base_source = flights.baseline, flights.baseline_source
    names = value_names(cfg)
    b = flown["baseline"]
    out = {"mission": (cfg.validation.get("mission") or cfg.mission).get("name", ""),
           "mission_file": cfg.validation.get("mission_file"), "wind": True, "seeds": seeds_of(cfg),
           "training_seeds": sorted(training_seeds(cfg)), "names": names,
           "baseline": {"source": base_source, "params": base, "per_seed": b, "mean": _means(b, names)},
           "rule": "paired differences candidate - baseline on common seeds; 95 % interval: paired t, or "
                   "Hodges-Lehmann with the Wilcoxon signed-rank interval for lamax_max_dBA and any value "
                   "whose differences hold an outlier (> 3 scaled MADs); 'not significant' when it contains 0",
           "sets": {}}
    for i, e in entries.items():
        c = flown[f"#{i}"]
        cmp = {k: compare(k, [r[k] for r in b], [r[k] for r in c]) for k in names}
        held = {k: (None if cmp[k]["difference"] is None or cmp[k]["baseline_mean"] is None
                    else cmp[k]["baseline_mean"] + cmp[k]["difference"]) for k in names}
        out["sets"][str(i)] = {"index": i, "roles": roles.get(i, []), "per_seed": c, "mean": _means(c, names),
                               "validated": held, "completed_all": all(r["completed"] for r in c),
                               "comparison": cmp}
    return out


def _means(rows: list[dict], names) -> dict:
    import numpy as np

    return {k: float(np.mean([r[k] for r in rows])) for k in names}


def held_value(validation: dict, index: int, name: str) -> float:
    """The validated value of ``name`` for set ``index`` (baseline mean + the paired estimate); NaN if none."""
    s = (validation.get("sets") or {}).get(str(index)) or {}
    v = (s.get("validated") or {}).get(name)
    return math.nan if v is None else float(v)


def summary_lines(validation: dict, index: int) -> list[str]:
    from tuner.scoring.cost import UNITS
    from tuner.objectives.paired_stats import describe

    s = validation["sets"][str(index)]
    return [describe(k, row, UNITS.get("power" if k == "energy" else k, "")) for k, row in s["comparison"].items()]


def compact(validation: dict, recommended: list[int]) -> dict:
    """summary.json's ``validation``: the file, seeds, and each recommended set's lines."""
    return {"file": FILE, "mission": validation["mission"], "seeds": validation["seeds"],
            "baseline": validation["baseline"]["source"],
            "sets": {str(i): {"roles": validation["sets"][str(i)]["roles"],
                              "lines": summary_lines(validation, i)}
                     for i in recommended if str(i) in validation["sets"]}}


def markdown(validation: dict) -> list[str]:
    """The report's section: one table per validated set (estimate, interval, statistic, verdict)."""
    from tuner.scoring.cost import UNITS

    lines = ["", "## Held-out validation: does the improvement hold?", "",
             f"Mission `{validation['mission']}` in turbulence on {len(validation['seeds'])} held-out seeds "
             f"({validation['seeds'][0]}..{validation['seeds'][-1]}; the search flew {validation['training_seeds']}), "
             f"against the baseline ({validation['baseline']['source']}). Paired difference candidate - baseline; "
             f"{validation['rule'].split('; ', 1)[1]}."]
    for key, s in sorted(validation["sets"].items(), key=lambda kv: int(kv[0])):
        roles = ", ".join(s["roles"]) or "front point"
        lines += ["", f"### #{s['index']} ({roles})", "",
                  "| value | baseline mean | candidate mean | difference | 95 % interval | statistic | verdict |",
                  "|---|---:|---:|---:|---|---|---|"]
        for k, row in s["comparison"].items():
            unit = UNITS.get("power" if k == "energy" else k, "")
            if row.get("difference") is None:
                lines.append(f"| {k} | - | - | - | - | - | {row.get('verdict')} |")
                continue
            lines.append(f"| {k} | {row['baseline_mean']:.4g} | {row['candidate_mean']:.4g} | "
                         f"{row['difference']:+.4g} {unit} | [{row['low']:+.4g}, {row['high']:+.4g}] | "
                         f"{'Hodges-Lehmann' if row['statistic'] == 'hodges_lehmann' else 'paired t'} | "
                         f"**{row['verdict']}** |")
    return lines
