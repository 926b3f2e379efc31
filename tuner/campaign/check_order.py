"""The quick checks of one generation, in the order of its plain costs once all of it is flown.

Why: under the readiness constraint a generational optimizer (GWO) is told cost * (1 + penalty * deficit), and its
update reads only the three best values of (leaders, generation) (``Optimizer.irrelevant_above``). A candidate whose
plain cost already lies above three known values needs no check, and a check stops once its deficit puts it there
(tuner.campaign.readiness). Checked best cost first, the bound tightens from the first checks of the generation on,
so fewer candidates are checked and more checks stop early: test case 3 (GWO-300, 2 workers) checks 220 candidates
in 541 thousand control steps against 237 in 672 thousand in id order, about 14 % less CPU
(``benchmarks/bench_check_order.py``).
The leaders, and so the search, are the same as with every candidate checked in full.

The bound of the check at place k of the order reads the values of the places before k - window + 1 only
(``window``: the checks that fly at once, the backend's workers): it is the same however the checks' times fall,
and on a resume, where the members already in the history keep their places and values. The places below
``window`` read none of the generation's values, so a member sure to take one of them is checked while the
generation's last flights still fly (``early``): with 2 workers, the cheapest flown one while one flight is out,
on the worker that would otherwise wait for it (test case 3's generations left ~0.3 s so, of ~6 s of search).
"""
from __future__ import annotations

import math


class GenerationChecks:
    """The candidates one ask handed out (ids in asking order: a generational optimizer's generation) through
    flight and quick check.

    ``bound_of(told)``: the optimizer's irrelevant_above for ``told`` (id -> value of members already resolved).
    Feed it :meth:`flown` for each member, :meth:`known` for one resolved before (a resumed run's history), and
    :meth:`checked` for each check's value; :meth:`advance` hands out what may be decided now, :meth:`early` what
    may be checked before the last flights are back."""

    def __init__(self, ids, window: int, bound_of) -> None:
        self.ids = [int(i) for i in ids]
        self.window = max(1, int(window))
        self.bound_of = bound_of
        self._cost: dict[int, float | None] = {}  # id -> plain cost (None: nothing to check)
        self._value: dict[int, float] = {}  # id -> the value told (resolved members)
        self._order: list[int] | None = None  # checkable members, lowest plain cost first (ties: lower id)
        self._next = 0  # first place of the order not handed out
        self._out: set[int] = set()  # handed out for a check, not back
        self._early: set[int] = set()  # handed out before the whole generation had flown (early)

    def flown(self, i: int, cost: float | None) -> None:
        """Member ``i`` flew: its plain cost (None or not finite: no check, e.g. a failed flight)."""
        self._cost[int(i)] = cost if cost is not None and math.isfinite(cost) else None

    def known(self, i: int, cost: float | None, value: float) -> None:
        """Member ``i`` was resolved before (its history entry): its place comes from ``cost``, its value is told."""
        self.flown(i, cost)
        self._value[int(i)] = float(value)

    def cut(self) -> None:
        """The members not flown will not be in this session (a budget ran out): order those that were."""
        self.ids = [i for i in self.ids if i in self._cost]

    def all_flown(self) -> bool:
        return len(self._cost) == len(self.ids)

    def checked(self, i: int, value: float) -> None:
        """The check of member ``i`` came back: ``value`` is what it is told."""
        self._out.discard(int(i))
        self._value[int(i)] = float(value)

    def done(self) -> bool:
        return self.all_flown() and self._order is not None and self._next >= len(self._order) and not self._out

    def early(self) -> list[tuple[int, float | None]]:
        """Members to check now, each with its bound, while the generation's last flights still fly: a flown member
        ranked r among the flown (cost order) with m members unflown is at place r + m or less in the order, so
        where r + m < window its place is one whose bound reads nothing of the generation (the leaders' alone):
        it is checked with the bound the order would give it, on a worker the last flights leave idle. Nothing
        once every member has flown (then :meth:`advance`)."""
        unflown = len(self.ids) - len(self._cost)
        if unflown == 0 or unflown >= self.window:  # all flown (advance's), or no place sure yet: nothing to sort
            return []
        ranked = sorted((i for i in self._cost if self._cost[i] is not None), key=lambda i: (self._cost[i], i))
        sure = ranked[:self.window - unflown]
        bound = self.bound_of({}) if sure else None
        out = []
        for i in sure:
            if i in self._value or i in self._out:
                continue
            if bound is not None and self._cost[i] > bound:
                continue  # the order decides it without a check, on the same bound
            out.append((i, bound))
            self._out.add(i)
            self._early.add(i)
        return out

    def advance(self) -> tuple[list[tuple[int, float | None]], list[tuple[int, float]]]:
        """(members to check now, each with its bound), (members decided without a check: their plain cost lies
        above their bound). Nothing before every member has flown."""
        if not self.all_flown():
            return [], []
        if self._order is None:
            self._order = sorted((i for i in self.ids if self._cost[i] is not None), key=lambda i: (self._cost[i], i))
        check, skip = [], []
        while self._next < len(self._order):
            k = self._next
            settled = self._order[:max(0, k - self.window + 1)]  # the places this one's bound reads
            if any(i not in self._value for i in settled):
                break
            i = self._order[k]
            self._next += 1
            if i in self._value or i in self._early:  # resolved before (a resume), or handed out early
                continue
            bound = self.bound_of({j: self._value[j] for j in settled})
            if bound is not None and self._cost[i] > bound:
                skip.append((i, bound))
                self._value[i] = self._cost[i]  # a lower bound of its value, above three known ones
                continue
            check.append((i, bound))
            self._out.add(i)
        return check, skip
