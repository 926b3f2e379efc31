"""The evaluation flight over MAVLink, the one sequence the backend, the tests and the benchmarks fly.

reset (MAV_CMD_USER_1: seed, time limit, optionally the launch parameters) -> set the
parameters (echo-checked) -> upload the mission -> arm -> AUTO.MISSION -> wait for the
flight-record counter (NAMED_VALUE_INT "SIM_REC") to step -> fetch
``records/flight_NNNN.npz`` over MAVLink FTP (size + CRC-32 verified) ->
:class:`~sitl.sim.record.FlightRecord`. Started right after the reset at ``--speedup
max``, the record equals ``sitl.simulate`` row for row.

The mission starts with the mode AUTO.MISSION rather than MAV_CMD_MISSION_START(0): a
command whose ACK was lost is sent again, and a repeated mode change is a no-op where a
repeated MISSION_START restarts the mission mid-flight.
"""
from __future__ import annotations

PHASES = ("reset", "parameters", "mission upload", "arm + start", "flight", "record (FTP, verified, loaded)")


def fly(vehicle, mission, params: dict | None = None, *, seed: int | None = None,
        time_limit_s: float | None = None, restore_params: bool = False, frame: str = "local",
        timeout_s: float = 600.0, fields: tuple[str, ...] | None = None, lap=None):
    """One flight from a reset on ``vehicle`` (a :class:`~tuner.link.system.System`); its FlightRecord.

    ``mission``: a Mission (its ``time_limit_s`` applies unless given) or a list of MavItem.
    ``restore_params``: the reset first restores the vehicle's launch parameters, so that
    only ``params`` differ from them. ``fields``: fetch only these arrays of the record.
    ``lap(phase)`` is called as each of :data:`PHASES` ends.
    """
    lap = lap or (lambda _phase: None)
    if time_limit_s is None:
        time_limit_s = getattr(mission, "time_limit_s", None)
    vehicle.commands.reset(seed=seed, restore_params=restore_params, time_limit_s=time_limit_s)
    lap(PHASES[0])
    if params:
        vehicle.params.set_many(params)
    lap(PHASES[1])
    vehicle.missions.upload(mission, frame=frame)
    lap(PHASES[2])
    before = vehicle.records.last_number()
    vehicle.commands.arm()
    vehicle.commands.set_mode("AUTO.MISSION")
    lap(PHASES[3])
    number = vehicle.records.wait_new(before, timeout_s)
    lap(PHASES[4])
    record = vehicle.records.fetch(number, fields)
    lap(PHASES[5])
    return record
