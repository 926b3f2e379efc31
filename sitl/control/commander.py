"""Commander: arming, prearm checks, flight modes and auto-disarm, as PX4's commander.

Outside the compiled kernel, this is the only module that writes the arming state and the
flight mode of a simulation (``Simulation`` and the MAVLink vehicle both come through
here); inside it, the land detector disarms at touchdown and the navigator switches to
LOITER when a mission or take-off ends.

The state writes (``write_*``) take the kernel's ``nav`` array (and the position ``pos``, NED m, where it
matters). :class:`Commander` adds PX4's rules on top of one ``Simulation``:
prearm checks, mode switches that depend on where the vehicle is, and the auto-disarm
timers ``COM_DISARM_PRFLT`` (armed on the ground and never taken off) and
``COM_DISARM_LAND`` (on the ground again after a flight without a landing that disarmed).
Each command returns ``(Result, reason)``; the results are MAVLink's MAV_RESULT values,
so a COMMAND_ACK carries them as they are.
"""
from __future__ import annotations

import math
from enum import IntEnum

from sitl.control.navigator import set_hold_here
from sitl.control import nav_state as S


class Result(IntEnum):
    """MAV_RESULT (MAVLink common.xml) of a command."""

    ACCEPTED = 0
    TEMPORARILY_REJECTED = 1
    DENIED = 2
    UNSUPPORTED = 3
    FAILED = 4


# --- state writes ------------------------------------------------------------------------
def write_armed(nav, armed: bool) -> None:
    nav.armed = bool(armed)


def write_mode(nav, pos, mode: int) -> None:
    """Switch the flight mode; a new LOITER holds where the vehicle is."""
    if int(mode) == S.MODE_LOITER and nav.mode != S.MODE_LOITER:
        # The kernel's Python body: called from here with argument types no prebuilt entry point has (the AOT
        # workload never switches a vehicle to LOITER), the compiled kernel made the whole process fall back to
        # numba's JIT, compiling for 10-20 s while MAVLink waited (a demo evaluation that ended airborne: its
        # record fetch stalled three times and the evaluation failed).
        set_hold_here.py_func(nav, pos)
    nav.mode = int(mode)
    nav.anchored = False
    nav.rtl_phase = 0
    if int(mode) == S.MODE_MISSION:
        nav.done = False
        nav.hold_t_s = 0.0


def write_current_item(nav, index: int) -> None:
    """Fly the mission on from item ``index``."""
    nav.mission_item = max(0, int(index))
    nav.done = False
    nav.hold_t_s = 0.0
    nav.anchored = False


def write_new_mission(nav) -> None:
    """A new mission: progress back to its first item."""
    write_current_item(nav, 0)
    nav.reached = 0


def write_takeoff(nav, pos, altitude_m: float | None) -> None:
    """TAKEOFF over the current position to ``altitude_m`` above home (None: MIS_TAKEOFF_ALT)."""
    write_mode(nav, pos, S.MODE_TAKEOFF)
    if altitude_m is not None:
        nav.anchored = True
        nav.anchor_n = pos[0]
        nav.anchor_e = pos[1]
        nav.hold_d = -float(altitude_m)


def write_clear_end(nav) -> None:
    """Let a new flight start after one ended complete or stalled (a crash needs a reset)."""
    nav.end = 0
    nav.still_t_s = 0.0


def write_stop_on_end(nav, stop: bool) -> None:
    nav.stop_on_end = bool(stop)


class Commander:
    """PX4's arming and mode rules over one ``Simulation``.

    ``frozen`` marks a state that cannot be stepped (non-finite): it counts as a crash
    until :meth:`reset`.
    """

    def __init__(self, sim):
        self.sim = sim
        self.frozen = False
        self.freeze_reason = ""
        self._armed_since_s: float | None = None  # clock of the last arming
        self._ground_since_s: float | None = None  # clock when the vehicle (armed) last touched down
        self._flew = False  # airborne since arming

    # --- state ------------------------------------------------------------------------
    @property
    def nav(self):
        return self.sim.state.nav

    @property
    def armed(self) -> bool:
        return S.nav_field(self.nav, "armed")

    @property
    def landed(self) -> bool:
        return S.nav_field(self.nav, "contact")

    @property
    def mode(self) -> int:
        return S.nav_field(self.nav, "mode")

    @property
    def crashed(self) -> bool:
        return self.frozen or self.sim.crashed

    @property
    def crash_reason(self) -> str:
        return self.freeze_reason if self.frozen else self.sim.crash_reason

    @property
    def mission_done(self) -> bool:
        return S.nav_field(self.nav, "done")

    def _set_mode(self, mode: int) -> None:
        write_mode(self.nav, self.sim.state.pos, mode)

    def prearm_failures(self) -> list[str]:
        out = []
        if self.crashed:
            out.append(f"crashed ({self.crash_reason}): send the reset command")
        if not self.landed:
            out.append("vehicle not on the ground")
        if self.mode == S.MODE_MISSION and self.sim.mission.waypoint_count == 0:
            out.append("AUTO.MISSION without a mission")
        return out

    # --- commands ---------------------------------------------------------------------
    def arm(self, force: bool = False, clock_s: float = 0.0) -> tuple[Result, str]:
        if self.armed:
            return Result.ACCEPTED, ""
        if self.crashed:
            return Result.DENIED, f"Arming denied: crashed ({self.crash_reason}), reset first"
        failures = self.prearm_failures()
        if failures and not force:
            return Result.DENIED, "Preflight Fail: " + failures[0]
        write_clear_end(self.nav)
        if self.landed and self.mode in (S.MODE_RTL, S.MODE_LAND):
            self._set_mode(S.MODE_IDLE)  # a finished landing: armed it holds, it does not land again
        if self.mission_done:
            write_current_item(self.nav, 0)  # PX4 restarts a finished mission after landing
        write_armed(self.nav, True)
        self._armed_since_s = clock_s
        self._ground_since_s = None
        self._flew = not self.landed
        return Result.ACCEPTED, ""

    def disarm(self, force: bool = False) -> tuple[Result, str]:
        if not self.armed:
            return Result.ACCEPTED, ""
        if not self.landed and not force:
            return Result.DENIED, "Disarming denied: not landed"
        write_armed(self.nav, False)
        return Result.ACCEPTED, ""

    def set_mode(self, mode: int) -> tuple[Result, str]:
        """Switch to a simulation mode (S.MODE_*) as PX4 would from that state."""
        if self.crashed:
            return Result.TEMPORARILY_REJECTED, "crashed: reset first"
        if mode == S.MODE_MISSION:
            if self.mode == S.MODE_MISSION:
                # Already flying it: a repeated request (its ACK was lost, the client re-sent it)
                # must not restart the leg (MAVLink asks commands to be idempotent).
                return Result.ACCEPTED, ""
            return self.start_mission()
        if mode == S.MODE_TAKEOFF:
            return self.takeoff(None)
        if mode == S.MODE_RTL and self.landed:
            return Result.TEMPORARILY_REJECTED, "RTL: vehicle is landed"
        if mode == S.MODE_LOITER and self.landed:
            mode = S.MODE_IDLE  # Hold on the ground: stay put
        self._set_mode(mode)
        return Result.ACCEPTED, ""

    def takeoff(self, altitude_m: float | None) -> tuple[Result, str]:
        """Climb to ``altitude_m`` above home (None: MIS_TAKEOFF_ALT) over the current position."""
        if self.crashed:
            return Result.TEMPORARILY_REJECTED, "crashed: reset first"
        if not self.armed:
            return Result.TEMPORARILY_REJECTED, "Takeoff denied: arm first"
        if altitude_m is not None and not (math.isfinite(altitude_m) and 0.0 < altitude_m < 10000.0):
            return Result.DENIED, f"Takeoff denied: altitude {altitude_m} m"
        write_takeoff(self.nav, self.sim.state.pos, altitude_m)
        return Result.ACCEPTED, ""

    def land(self) -> tuple[Result, str]:
        if self.crashed:
            return Result.TEMPORARILY_REJECTED, "crashed: reset first"
        self._set_mode(S.MODE_LAND)
        return Result.ACCEPTED, ""

    def start_mission(self, first_item: int | None = None) -> tuple[Result, str]:
        """AUTO.MISSION from mission item ``first_item`` (None: where it was; a finished one restarts)."""
        if self.crashed:
            return Result.TEMPORARILY_REJECTED, "crashed: reset first"
        if self.sim.mission.waypoint_count == 0:
            return Result.DENIED, "Mission rejected: no mission"
        if first_item is not None and first_item > 0:
            write_current_item(self.nav, first_item)
        elif self.mission_done or first_item == 0:
            write_current_item(self.nav, 0)
        self._set_mode(S.MODE_MISSION)
        return Result.ACCEPTED, ""

    def set_current_item(self, index: int) -> None:
        write_current_item(self.nav, index)

    def hold_if_airborne(self) -> None:
        if self.armed and not self.landed:
            self._set_mode(S.MODE_LOITER)

    def freeze(self, reason: str) -> None:
        self.frozen = True
        self.freeze_reason = reason
        write_armed(self.nav, False)

    def reset(self) -> None:
        self.frozen = False
        self.freeze_reason = ""
        self._armed_since_s = None
        self._ground_since_s = None
        self._flew = False

    # --- auto-disarm ------------------------------------------------------------------
    def auto_disarm(self, clock_s: float) -> str:
        """Disarm a vehicle left armed on the ground; returns why ("" if it stays armed).

        ``clock_s`` is the vehicle's clock (simulation time while it steps, wall time while
        it holds): PX4 counts ``COM_DISARM_PRFLT`` from arming when the vehicle never took
        off, ``COM_DISARM_LAND`` from touchdown after a flight; a value <= 0 turns one off.
        """
        if not self.armed:
            self._armed_since_s = None
            return ""
        if self._armed_since_s is None:  # armed by someone else (sitl.simulate, the kernel)
            self._armed_since_s = clock_s
        if not self.landed:
            self._flew = True
            self._ground_since_s = None
            return ""
        params = self.sim.params
        if self._flew:
            if self._ground_since_s is None:
                self._ground_since_s = clock_s
            limit, since, why = params["COM_DISARM_LAND"], self._ground_since_s, "landed"
        else:
            limit, since, why = params["COM_DISARM_PRFLT"], self._armed_since_s, "no takeoff"
        if limit > 0.0 and clock_s - since >= limit:
            write_armed(self.nav, False)
            self._armed_since_s = None
            return f"Disarmed: {why}, armed on the ground for {limit:g} s"
        return ""
