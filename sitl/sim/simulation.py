"""The Python face of the simulation core: one vehicle, stepped in chunks.

``Simulation`` owns the parameters, state, mission, turbulence stream and flight
record, and runs the compiled kernel (:func:`sitl.sim.kernel.run_steps`) for as
many steps as asked. ``sitl.simulate``, the MAVLink SITL and the tuner's local
backend all drive this class, so they fly the same numbers.
"""
from __future__ import annotations

import math
import operator
from collections import ChainMap
from pathlib import Path

import numpy as np

from sitl.aero.surrogate import load_surrogate
from sitl.control.flight_params import bind
from sitl.control import commander
from sitl.control.nav_state import (CRASH_IMPACT, CRASH_NAN, CRASH_NONE, CRASH_TILT, END_COMPLETE, END_CRASH, END_NONE,
                                    END_STALLED, nav_field)
from sitl.mission.mission import Mission, load_mission
from sitl.params.physical import PHYSICAL_NAMES, check_physical
from sitl.params.px4_file import Px4ParamsFile, is_px4_params_file, read_px4_params
from sitl.params.store import ParamStore, load_params
from sitl.sim.state import EXCITATION_COLUMNS, new_scratch, new_state
from sitl.errors import SitlError
from sitl.sim.record import (FIELDS, GROW_ROWS, LEAN_FIELDS, MAX_RECORD_BYTES, FlightRecord, allocate_buffers,
                             grow_buffers, max_rows, record_bytes)
from sitl.vehicle.airframe import load_airframe
from sitl.vehicle.imu import draw_imu_noise, imu_noise_generator, initial_rotor_phases, noise_columns
from sitl.wind.dryden_filter import (DRYDEN_NOISE_SIZE, DRYDEN_STATE_SIZE, draw_dryden_noise, new_dryden_state,
                                   wind_noise_generator)

HELD_STATES = 4  # states set_excitation keeps, one per table shape

END_NAMES = {END_NONE: "running", END_COMPLETE: "complete", END_CRASH: "crashed",
             END_STALLED: "stalled"}
CRASH_NAMES = {CRASH_NONE: "", CRASH_NAN: "diverged (non-finite state)", CRASH_TILT: "tilt beyond SIM_CRASH_TILT",
               CRASH_IMPACT: "ground impact faster than SIM_CRASH_VZ"}


def _kernel():
    # Imported on first use: compiling (or loading the numba cache) is the slow part of start-up.
    from sitl.sim.kernel import run_steps

    return run_steps


class Simulation:
    """One simulated vehicle.

    Parameters: ``vehicle`` (YAML path, mapping or None for the default airframe),
    ``params`` (mapping, .yaml path, or a whole PX4 .params file -- or its
    :class:`~sitl.params.px4_file.Px4ParamsFile` -- applied on top of the airframe; a file's
    skipped names and out-of-range values are in ``param_warnings``),
    ``float32_params`` (a vehicle: REAL32 values given and written later held as float32),
    ``seed`` (turbulence), ``wind`` (Dryden turbulence and mean wind on/off), ``full_record``
    (False: the record holds only sitl.sim.record.LEAN_FIELDS, what scoring reads; the flight is
    the same).
    """

    def __init__(self, vehicle=None, params=None, seed: int | None = None, wind: bool = True,
                 max_record_bytes: int = MAX_RECORD_BYTES, full_record: bool = True, float32_params: bool = False):
        self.max_record_rows = max_rows(max_record_bytes)
        self.full_record = bool(full_record)
        self._fields = FIELDS if self.full_record else LEAN_FIELDS
        self.airframe = load_airframe(vehicle)
        self.params, self.param_warnings = self._load_params(params, seed, float32_params)
        self.wind = bool(wind)
        self.surrogate = load_surrogate(self.airframe.rotor.surrogate_path)
        self.mission: Mission = Mission(items=())
        self._stall_timeout_s = 5.0
        self._bind()
        self.reset()

    # --- parameters -----------------------------------------------------------
    def _load_params(self, params, seed: int | None, float32_params: bool) -> tuple[ParamStore, list[str]]:
        """The store: the table defaults, the airframe's values (validated when its file was read, kept as it
        gives them), then ``params`` validated once, as float32 with ``float32_params`` (as every later write);
        and the warnings. ParamError before either is stored."""
        store = ParamStore(float32=float32_params)
        store.restore(self.airframe.params)
        warnings: list[str] = []  # a whole PX4 file's skipped names and out-of-range values
        if is_px4_params_file(params):
            loaded = read_px4_params(params, over=store)
            warnings = loaded.warnings()
            params = loaded
        if isinstance(params, Px4ParamsFile):  # validated as it was read (its warnings said what)
            checked = params.stored(float32_params)
            params = params.path
        else:
            outside: list[str] = []  # accepted, as PX4 accepts them; said once
            checked = load_params(params, as_float32=float32_params, out_of_range=outside)
            if outside:
                where = f"{params}: " if isinstance(params, (str, Path)) else ""
                warnings.append(f"{where}{len(outside)} values outside PX4's range, used as given "
                                f"(PX4 accepts them): {', '.join(outside)}")
        from_file = isinstance(params, (str, Path)) and any(n in checked for n in PHYSICAL_NAMES)
        check_physical(ChainMap(checked, store), str(params) if from_file else self.airframe.source)
        store.store_checked(checked)
        if seed is not None:
            store.set("SIM_SEED", int(seed))
        return store, warnings

    def reload(self, params) -> None:
        """The constructor's parameter steps again: the store rebuilt with ``params`` over the airframe, validated
        as ``Simulation(this airframe, params, these options)`` validates them (the same errors, before anything
        changes), its warnings, the constants bound. State, mission, record and noise streams are left as they
        are: :meth:`reset` or :meth:`restore` next (a readiness check's hover starts the next candidate from a
        snapshot on the same vehicle, its arrays and state tuple kept: tuner.verify.flights.hover_sim)."""
        self.params, self.param_warnings = self._load_params(params, None, self.params.float32)
        self._bind()

    def _bind(self):
        self.fp, self.bp = bind(self.params.view(), self.airframe, wind_on=self.wind,
                                stall_timeout_s=self._stall_timeout_s)
        self._bind_mission()

    def _bind_mission(self):
        """The mission as the kernel reads it (with NAV_ACC_RAD and MPC_XY_CRUISE)."""
        self._mission_array = self.mission.to_array(self.params["NAV_ACC_RAD"], self.params["MPC_XY_CRUISE"])

    def set_param(self, name: str, value) -> float:
        """Validate and set one parameter (ParamError leaves it unchanged); rebinds the gains."""
        self.set_params({name: value})
        return self.params[name]

    def check_params(self, values, out_of_range: list | None = None) -> dict:
        """``values`` as this vehicle would store them, validated once against the current set (the
        physical ones as a set, seen through an overlay: the store is not copied); ParamError if not.

        A value outside PX4's metadata range is accepted, as PX4 accepts it, and listed in
        ``out_of_range`` ("NAME=value [min, max] unit"); the simulation's own limits refuse."""
        outside = out_of_range if out_of_range is not None else []
        checked = load_params(values, as_float32=self.params.float32, out_of_range=outside)
        check_physical(ChainMap(checked, self.params))
        return checked

    def stage_params(self, values, out_of_range: list | None = None) -> dict:
        """Validate and store several parameters, all or none, without rebinding the gains
        (:meth:`rebind` does, once for a batch); returns the values as stored."""
        checked = self.check_params(values, out_of_range)
        self.params.store_checked(checked)
        return checked

    def set_params(self, values, out_of_range: list | None = None) -> None:
        """Validate and set several parameters, all or none (the physical ones as a set)."""
        self.stage_params(values, out_of_range)
        self._bind()

    def restore_params(self, values) -> None:
        """Put back values this vehicle held before (its launch or airframe values): no validation."""
        self.params.restore(values)
        self._bind()

    def rebind(self) -> None:
        """The flight constants from the store as it is now (after :meth:`stage_params`)."""
        self._bind()

    @property
    def dt_s(self) -> float:
        return self.fp.dt_s

    # --- lifecycle ------------------------------------------------------------
    def reset(self, seed: int | None = None) -> None:
        """Back to the initial state: landed and disarmed at home, mission at item 0, record empty."""
        if seed is not None:
            self.params.set("SIM_SEED", int(seed))
        self.state = new_state(DRYDEN_STATE_SIZE)
        self._rng = wind_noise_generator(int(self.params["SIM_SEED"]))
        self.state.wind_filter[:] = new_dryden_state(self._rng)
        self._pending_noise = np.zeros((0, 3))
        self._skipped_noise = 0  # turbulence rows flown past in still air, not drawn (_kernel_args)
        self._imu_rng = imu_noise_generator(int(self.params["SIM_SEED"]))
        self.state.rotor_phase[:] = initial_rotor_phases(self._imu_rng)
        self._pending_imu = np.zeros((0, 0))
        self._rows = 0
        self._buf = allocate_buffers(0)  # sized by the first step() or reserve()
        self._scratch = new_scratch()
        self._held = _held_arrays(self._scratch)  # what a snapshot copies and a restore puts back
        self._targets = None  # (state, scratch, the arrays a restore writes): _restore_targets
        self._states_by_table = {}  # excitation table shape -> the last state with one (set_excitation)
        self._signal_rows = {}  # excitation table shape -> (that table, the row its signal starts at: zeros above)

    def set_mission(self, mission) -> None:
        self.mission = load_mission(mission)
        self._stall_timeout_s = self.mission.stall_timeout_s
        # Only the stall timeout and the mission array depend on the mission: a whole _bind() is ~1 ms
        # of parameter look-ups, once per tuner evaluation. The bound tuple kept where it holds that timeout
        # already (a readiness check's vehicle, rebound for the next set: a new tuple costs its AOT dispatch a key).
        stall, bound = float(self._stall_timeout_s), self.fp.stall_timeout_s
        if bound != stall or math.copysign(1.0, bound) != math.copysign(1.0, stall):  # -0.0 is not 0.0 here
            self.fp = self.fp._replace(stall_timeout_s=stall)
        self._bind_mission()
        commander.write_new_mission(self.state.nav)

    def set_excitation(self, signals, start_step: int | None = None) -> None:
        """Loop-break excitation (system identification): ``signals`` (n, 6) added from control step
        ``start_step`` on (counted since the reset; None: the next step), one row per step.

        Columns 0-2: roll, pitch, yaw normalised torque added to the rate controller's output (the
        plant input); 3-5: roll, pitch, yaw body rate added to the rate setpoint, rad/s
        (:func:`sitl.sim.kernel.run_steps`). None or no rows: none (the flight is then bit for bit the
        one without this call). Steps after the last row have none.
        """
        start, sig = 0, None
        if signals is not None and len(signals) > 0:
            sig = np.asarray(signals, dtype=float)
            if sig.ndim != 2 or sig.shape[1] != EXCITATION_COLUMNS or not _all_finite(sig):
                raise SitlError(f"excitation: expected finite (n, {EXCITATION_COLUMNS}) signals, got shape {sig.shape}")
            start = int(nav_field(self.state.nav, "steps")) if start_step is None else int(start_step)
        shape = (start + (0 if sig is None else sig.shape[0]), EXCITATION_COLUMNS)
        # Into a table of this shape the vehicle holds, its own or that of a state it held before with the same
        # arrays but the table (a readiness check switches between none and one per experiment): the state tuple
        # is one the AOT dispatch has seen (a rebuilt one is keyed afresh, ~50 us), and no table of every step
        # since the reset is built to be copied in. Of a table set before, only the rows from its signal's start
        # to this one's are zeroed: the rows above were zeroed then (a check's experiments start ~6600 steps
        # after the reset, and zeroing those rows each time was ~10 % of its CPU).
        old = self.state
        state = old if old.excitation.shape == shape else self._states_by_table.get(shape)
        if (state is not None and state.excitation.flags.writeable and start >= 0
                and (state is old or _same_but_excitation(state, old))):
            table = state.excitation
            known = self._signal_rows.get(shape)
            zero_to = known[1] if known is not None and known[0] is table else 0  # the rows before it are zeros
            if zero_to < start:
                table[zero_to:start] = 0.0
            if sig is not None:
                table[start:] = sig
        else:
            table = np.zeros(shape)
            if sig is not None:
                table[start:] = sig
            state = old._replace(excitation=table)
        by_shape = self._states_by_table
        for held in (old, state):  # the one left and the one set, each the last of its shape
            if held.excitation.shape not in by_shape and len(by_shape) >= HELD_STATES:
                self._signal_rows.pop(by_shape.pop(next(iter(by_shape))).excitation.shape, None)
            by_shape[held.excitation.shape] = held
        self._signal_rows[shape] = (table, start)
        self.state = state
        if state is not old and self._targets is not None and self._targets[0] is old:
            self._targets = (state,) + self._targets[1:]  # the table is not among a restore's arrays

    def snapshot(self) -> "Snapshot":
        """A copy of the vehicle's state (body, motors, controller and navigator states, delay line), of the
        setpoints the slower loops hold between their runs (a multi-rate vehicle's step scratch) and of where
        its turbulence and IMU noise streams are, for :meth:`restore`: experiments flown one after the
        other from the same instant (the readiness check's steps and its twin flights without a step) start
        alike whatever was flown before and draw the same noise, as the noise is a function of simulated time.
        Parameters, mission and the record are not part of it."""
        return Snapshot(_copy_state(self.state), _noise_position(self), [a.copy() for a in self._held])

    def restore(self, snap: "Snapshot") -> None:
        """Back to the state of ``snap`` (:meth:`snapshot`), in place, its noise streams included; the
        record keeps growing (its rows after this carry the restored time), the excitation table is the one set now."""
        for dst, src in zip(self._restore_targets(), snap.arrays):
            dst[...] = src
        rng_state, pending, skipped, imu_state, pending_imu = snap.noise
        self._rng.bit_generator.state = rng_state
        self._pending_noise = pending.copy()
        self._skipped_noise = skipped
        self._imu_rng.bit_generator.state = imu_state
        self._pending_imu = pending_imu.copy()

    def _restore_targets(self) -> list:
        """The arrays a restore writes, in the order of a Snapshot's ``arrays``: the state's (_restored) and the
        step scratch's. Walked once per state tuple (a reset or a new excitation shape makes another), not per
        restore: a readiness check restores ~7 times, ~40 arrays each."""
        held = self._targets
        if held is None or held[0] is not self.state or held[1] is not self._scratch:
            held = self._targets = (self.state, self._scratch, _restored(self.state) + self._held)
        return held[2]

    @property
    def steps(self) -> int:
        """Control steps flown since the reset (the excitation's row index)."""
        return int(nav_field(self.state.nav, "steps"))

    # Arming and mode writes go through the commander (sitl.control.commander), as in PX4.
    def arm(self) -> None:
        commander.write_armed(self.state.nav, True)

    def disarm(self) -> None:
        commander.write_armed(self.state.nav, False)

    def set_mode(self, mode: int) -> None:
        commander.write_mode(self.state.nav, self.state.pos, mode)

    def set_stop_on_end(self, stop: bool) -> None:
        commander.write_stop_on_end(self.state.nav, stop)

    def clear_record(self) -> None:
        """Drop the record rows so far (the buffer is kept): a server between flights."""
        self._rows = 0

    def record_view(self, start: int = 0, stop: int | None = None) -> dict[str, np.ndarray]:
        """Views (no copy) of record rows [start, stop); valid until the next step()."""
        stop = self._rows if stop is None else min(int(stop), self._rows)
        return {name: getattr(self._buf, name)[start:stop] for name in self._fields}

    # --- stepping -------------------------------------------------------------
    def check_record_room(self, n_steps: int) -> None:
        """Raise SitlError if n_steps more rows would not fit in the record limit."""
        if self._rows + n_steps > self.max_record_rows:
            raise SitlError(f"{n_steps} steps of {self.dt_s:g} s need a {record_bytes(self._rows + n_steps) / 1e9:.3g} GB "
                            f"flight record, over the {record_bytes(self.max_record_rows) / 1e9:.3g} GB limit "
                            f"({self.max_record_rows * self.dt_s:.0f} s at this SIM_DT)")

    def reserve(self, n_steps: int) -> None:
        """Room for n_steps more record rows, in one allocation now (a caller that will fly them all)."""
        self.check_record_room(n_steps)
        self._reserve(self._rows + n_steps)

    def step(self, n_steps: int) -> int:
        """Run up to n_steps control steps; returns how many ran (fewer if the flight ended).

        The record grows as the flight goes on (never up front for all n_steps), so a long
        time limit costs memory only for the steps flown."""
        self.check_record_room(n_steps)
        self._reserve(self._rows + min(n_steps, 4 * GROW_ROWS))  # a usual flight: one allocation
        total = 0
        while total < n_steps:
            n = min(n_steps - total, GROW_ROWS)
            done = self._step_chunk(n)
            total += done
            if done < n:
                break
        return total

    def _reserve(self, need: int) -> None:
        cap = self._buf.t_s.shape[0]
        if need > cap:  # by half again (copies stay linear in the rows), at least a chunk
            self._buf = grow_buffers(self._buf, min(self.max_record_rows, max(need, cap + max(GROW_ROWS, cap // 2))))

    def _step_chunk(self, n_steps: int) -> int:
        done = _kernel()(n_steps, *self._kernel_args(n_steps))
        self._advance(done)
        return done

    def step_checked(self, n_steps: int, chunk_steps: int, *checks) -> tuple[int, int, int]:
        """Run up to n_steps control steps, checking each chunk of chunk_steps rows against the abort
        criteria as it is flown (:func:`sitl.sim.abort_rows.fly_checked`; ``checks`` are its arguments
        after ``chunk_steps``: start, targets, carried state, thresholds).

        Stops after the chunk in which a row fails, or when the flight ends. Returns (steps run,
        failing row counted from the rows before the call or -1, failure code). One call into
        compiled code per flight, where one step() per check would unbox the kernel's arguments each
        time; noise and record rows are handled as step() handles them.
        """
        from sitl.sim.abort_rows import fly_checked

        self.check_record_room(n_steps)
        out = fly_checked(n_steps, *self._kernel_args(n_steps), int(chunk_steps), *checks)
        self._advance(int(out[0]))
        return out

    def _kernel_args(self, n_steps: int) -> tuple:
        """run_steps's arguments after n_steps, with record room and turbulence noise for n_steps."""
        self._reserve(self._rows + n_steps)
        # Noise drawn for steps that did not run stays queued for the next call, so the
        # turbulence is a function of simulated time only, whatever the chunking.
        if self.fp.wind_on:
            self._draw_skipped_noise()
            short = n_steps - self._pending_noise.shape[0]
            if short > 0:
                self._pending_noise = _queue(self._pending_noise, draw_dryden_noise(self._rng, short))
            noise = self._pending_noise[:n_steps]
        else:  # still air: the kernel reads no turbulence noise (sitl.sim.kernel.run_steps, under fp.wind_on only)
            noise = np.zeros((n_steps, DRYDEN_NOISE_SIZE))
        if self.fp.imu.noise_on:  # the IMU's normals, their own array (sitl.sim.kernel.run_steps): no copy
            cols = noise_columns(self.fp.substeps)
            if self._pending_imu.shape[1] != cols:  # SIM_SUBSTEPS changed: the queued draws no longer fit
                self._pending_imu = np.zeros((0, cols))
            short = n_steps - self._pending_imu.shape[0]
            if short > 0:
                self._pending_imu = _queue(self._pending_imu, draw_imu_noise(self._imu_rng, short, self.fp.substeps))
        return (self.state, self.fp, self.bp, self._mission_array, self.surrogate, noise, self._pending_imu[:n_steps],
                self._buf, self._rows, self._scratch, self.full_record)

    def _draw_skipped_noise(self) -> None:
        """Draw (and drop) the turbulence rows flown past in still air: the stream is then where drawing every
        step's row would have left it (successive draws continue it row by row, sitl.wind.dryden_filter), so
        turbulence switched on later, or a snapshot's, is the same noise. Still air skips ~18 us of normals a
        chunk (a readiness check flies ~12 chunks, all still air)."""
        if self._skipped_noise:
            draw_dryden_noise(self._rng, self._skipped_noise)
            self._skipped_noise = 0

    def _advance(self, done: int) -> None:
        """The kernel ran ``done`` steps: their noise is used, their rows are recorded."""
        if not self.fp.wind_on:  # the queued rows first (drawn earlier, the stream's next), the rest not drawn
            self._skipped_noise += max(0, done - self._pending_noise.shape[0])
        self._pending_noise = self._pending_noise[done:]
        self._pending_imu = self._pending_imu[done:]
        self._rows += done

    def run(self, duration_s: float) -> int:
        n = int(round(duration_s / self.dt_s))
        return self.step(n)

    # --- state views ----------------------------------------------------------
    @property
    def time_s(self) -> float:
        return float(nav_field(self.state.nav, "time_s"))

    # The nav record's fields as Python values, one read-only property each (deliberately alike).
    @property
    def ended(self) -> bool:
        return bool(nav_field(self.state.nav, "end") != END_NONE)

    @property
    def end_reason(self) -> str:
        return END_NAMES[int(nav_field(self.state.nav, "end"))]

    @property
    def crashed(self) -> bool:
        return bool(nav_field(self.state.nav, "crash") != CRASH_NONE)

    @property
    def crash_reason(self) -> str:
        return CRASH_NAMES[int(nav_field(self.state.nav, "crash"))]

    @property
    def waypoints_reached(self) -> int:
        return int(nav_field(self.state.nav, "reached"))

    @property
    def mission_complete(self) -> bool:
        return bool(nav_field(self.state.nav, "done"))

    @property
    def rows(self) -> int:
        return self._rows

    def view(self, name: str, start: int = 0, stop: int | None = None) -> np.ndarray:
        """Read-only view of one record field's rows [start, stop) (no copy; valid until the next step)."""
        if name not in self._fields:
            raise KeyError(f"{name}: not in this vehicle's lean record (Simulation(full_record=False))")
        a = getattr(self._buf, name)[start:self._rows if stop is None else min(stop, self._rows)]
        a = a.view()
        a.flags.writeable = False
        return a

    def record(self, start: int = 0, copy: bool = True) -> FlightRecord:
        """The flight record so far (a copy), from row ``start``.

        copy=False: views of the vehicle's buffers, for a caller done with this vehicle (the
        next step() or reset() may overwrite or replace them).
        """
        rec = FlightRecord.from_buffers(self._buf, self._rows, self.meta(), copy=copy, fields=self._fields)
        return rec if start == 0 else rec.slice(start)

    def meta(self) -> dict:
        m = self.mission
        return {
            "mission": m.name,
            "waypoints_ned_m": [list(it.position_ned_m) for it in m.items],
            "waypoint_commands": [it.command for it in m.items],
            "waypoints_total": len(m.items),
            "waypoints_reached": self.waypoints_reached,
            "completed": self.mission_complete,
            "crashed": self.crashed,
            "crash_reason": self.crash_reason,
            "end_reason": self.end_reason,
            "seed": int(self.params["SIM_SEED"]),
            "wind": self.wind,
            "dt_s": self.dt_s,
            "vehicle": self.airframe.name,
            "rotor_diameter_m": 2.0 * self.airframe.rotor.tip_radius_m,
            "rotor_positions_m": [list(r) for r in self.airframe.rotor_positions_m],
            "rotor_blades": self.airframe.rotor.blades,
            "params": self.params.as_dict(),
        }



class Snapshot:
    """What :meth:`Simulation.snapshot` keeps: ``state`` (a copy of the kernel state), ``noise`` (the
    turbulence and IMU generators' states and their queued draws) and ``held`` (copies of the step scratch's
    arrays, :func:`_held_arrays`: on a multi-rate vehicle a slower loop's setpoints live there until its next run);
    ``arrays``: what a restore copies, state and scratch, flat."""

    __slots__ = ("state", "noise", "held", "arrays")

    def __init__(self, state, noise: tuple, held: list):
        self.state, self.noise, self.held = state, noise, held
        self.arrays = _restored(state) + held  # what a restore copies, in Simulation._restore_targets' order


def _arrays(x) -> list:
    """The arrays of a (nested) tuple of arrays, in order."""
    if isinstance(x, np.ndarray):
        return [x]
    if isinstance(x, tuple):
        return [a for v in x for a in _arrays(v)]
    return []


def _noise_position(sim) -> tuple:
    # A bit generator's .state is a new dict (of ints, for the PCG64 of default_rng) at each read: nothing to copy.
    return (sim._rng.bit_generator.state, sim._pending_noise.copy(), sim._skipped_noise,
            sim._imu_rng.bit_generator.state, sim._pending_imu.copy())


def _queue(pending: np.ndarray, drawn: np.ndarray) -> np.ndarray:
    """The queued draws, then the new ones (the new array itself when none are queued: the usual case, and a
    copy of an x500 flight's 15000 x 15 IMU normals saved)."""
    return drawn if pending.shape[0] == 0 else np.concatenate([pending, drawn])


def _copy_state(x):
    if isinstance(x, np.record):
        out = np.zeros((), dtype=x.dtype)  # np.array(record) would share the record's memory
        out[()] = x
        return out
    if isinstance(x, np.ndarray):
        return x.copy()
    if isinstance(x, tuple):
        return type(x)(*(_copy_state(v) for v in x))
    return x


def _all_finite(a: np.ndarray) -> bool:
    """Whether every value of ``a`` is finite: its sum is (an inf or NaN makes it inf or NaN), else each is tested
    (a sum of finite values may overflow)."""
    return math.isfinite(np.add.reduce(a, axis=None)) or bool(np.all(np.isfinite(a)))


def _same_but_excitation(a, b) -> bool:
    """Whether two kernel states hold the same objects but for their excitation tables."""
    i = type(a)._fields.index("excitation")
    return type(a) is type(b) and all(map(operator.is_, a[:i] + a[i + 1:], b[:i] + b[i + 1:]))


def _held_arrays(scratch) -> list:
    """The step scratch's arrays a snapshot keeps (a slower loop's setpoints live there between its runs), but
    the rotor surrogate's work buffers (``aero_work``: 250 kB, allocated empty, and written before they are read
    in every call of sitl.aero.surrogate.surrogate_loads_batch_into: nothing is held there)."""
    return [a for name, v in zip(scratch._fields, scratch) if name != "aero_work" for a in _arrays(v)]


def _restored(state) -> list:
    """The arrays of a kernel state that a restore writes, in order: all but the excitation table (the one set
    now) and the views of x (they come with x); the navigator's record as the bytes of its one row (a
    snapshot holds it as a 0-d array): one assignment copies every field, where field by field took ~7 us."""
    out = []
    for name, v in zip(state._fields, state):
        if name in ("excitation", "pos", "vel", "quat", "rate"):
            continue
        if isinstance(v, np.record):
            v = _record_array(v)
        if isinstance(v, np.ndarray):
            out.append(v.reshape(1).view(np.uint8) if v.dtype.names else v)
        elif isinstance(v, tuple):
            out.extend(_arrays(v))
    return out


def _record_array(rec: np.record) -> np.ndarray:
    """The one-row array whose row ``rec`` is (sitl.control.nav_state.new_nav: a record of a one-row recarray),
    as a plain ndarray: writing it writes the record."""
    base = rec.base
    if not (isinstance(base, np.ndarray) and base.shape == (1,) and base.dtype == rec.dtype):
        raise SitlError("snapshot/restore: the navigator record is not the row of a one-row array")
    return base.view(np.ndarray)
