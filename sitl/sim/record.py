"""The flight record: per-control-step arrays every scorer, plot and logger reads.

Frames: NED world (x north, y east, z down; altitude = -z), FRD body, quaternion
[w, x, y, z] body -> NED. One row per control step at the simulation time ``t_s``
(the state *after* the step). Saved and loaded as ``.npz``.

Memory: a row is :data:`ROW_BYTES` (624 B); the buffers grow in chunks of
:data:`GROW_ROWS` as the flight goes on (not by doubling, not up front for the whole time
limit), and never past :data:`MAX_RECORD_BYTES` (a 900-s flight at SIM_DT's 0.5-ms minimum
is 1.1 GB).
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

import numpy as np

# name -> (columns, description with unit); columns 0 means a 1-D array.
FIELDS: dict[str, tuple[int, str]] = {
    "t_s": (0, "simulation time at the end of the step, s"),
    "position_ned_m": (3, "position, local NED, m"),
    "velocity_ned_m_s": (3, "velocity, local NED, m/s"),
    "quaternion_wxyz": (4, "attitude, body FRD -> NED"),
    "euler_rad": (3, "roll, pitch, yaw (z-y-x), rad"),
    "rates_body_rad_s": (3, "body rates p, q, r (FRD), rad/s"),
    "position_sp_ned_m": (3, "position setpoint, NED, m (NaN: axis velocity-controlled)"),
    "velocity_sp_ned_m_s": (3, "velocity setpoint, NED, m/s"),
    "acceleration_sp_ned_m_s2": (3, "acceleration setpoint, NED, m/s^2"),
    "thrust_sp_ned": (3, "normalised thrust vector setpoint, NED"),
    "attitude_sp_wxyz": (4, "attitude setpoint quaternion"),
    "euler_sp_rad": (3, "attitude setpoint roll, pitch, yaw, rad"),
    "rates_sp_body_rad_s": (3, "body-rate setpoint, rad/s"),
    "torque_sp_norm": (3, "normalised roll/pitch/yaw torque setpoint"),
    "thrust_sp_norm": (0, "collective thrust command, normalised [0, 1]"),
    "motor_cmd_norm": (4, "motor commands, normalised [0, 1]"),
    "rotor_rpm": (4, "rotor speeds, rpm"),
    "rotor_thrust_N": (4, "rotor thrust incl. turbulence increment, N"),
    "rotor_torque_Nm": (4, "rotor shaft torque, N m"),
    "thrust_total_N": (0, "total rotor thrust, N"),
    "power_W": (0, "electrical power (sum of rotor shaft powers), W"),
    "wind_ned_m_s": (3, "air velocity (mean wind + turbulence), NED, m/s"),
    "mission_item": (0, "index of the mission item being flown"),
    "landed": (0, "1 while in ground contact"),
    # the IMU and PX4's gyro chain at the end of the step (sitl.vehicle.imu, sitl.control.gyro_filters)
    "gyro_body_rad_s": (3, "gyro sample: body rates + vibration + noise, FRD, rad/s (PX4 sensor_gyro)"),
    "rates_filtered_rad_s": (3, "filtered gyro the rate loop reads, FRD, rad/s (PX4 vehicle_angular_velocity)"),
    "ang_acc_rad_s2": (3, "filtered angular acceleration the D term reads, FRD, rad/s^2 (vehicle_angular_acceleration)"),
    "accel_body_m_s2": (3, "accelerometer sample: specific force + vibration + noise, FRD, m/s^2 (PX4 sensor_accel)"),
}

# What a lean record keeps (Simulation(full_record=False)): the arrays the tuner's cost, its abort
# rules and the acoustic models read (the body rates, their setpoint and the motor commands for the
# cost's rate and motor oscillation terms). A campaign's evaluations fly lean and the best and first
# flights are flown again in full; the flight itself is the same either way.
SCORED_FIELDS = ("t_s", "position_ned_m", "euler_rad", "mission_item", "thrust_sp_norm", "power_W",
                 "quaternion_wxyz", "rotor_rpm", "rotor_thrust_N", "rotor_torque_Nm",
                 "rates_body_rad_s", "rates_sp_body_rad_s", "motor_cmd_norm")
# and what the readiness hovers read (tuner.verify.quick: the settle's velocity, the held collective's
# acceleration setpoint, the rate breaks' torque setpoint): the quick check flies lean too, ~20 % less kernel
# time a step than a full record, whose sensor columns (accelerometer, filtered gyro) it never reads.
LEAN_FIELDS = SCORED_FIELDS + ("velocity_ned_m_s", "acceleration_sp_ned_m_s2", "torque_sp_norm")

ROW_BYTES = 8 * sum(max(cols, 1) for cols, _ in FIELDS.values())  # float64 columns
GROW_ROWS = 16384  # 8.7 MB per growth step
MAX_RECORD_BYTES = 2 * 1024 ** 3  # one flight record in memory, at most


def max_rows(max_bytes: int = MAX_RECORD_BYTES) -> int:
    """Rows of a flight record that fit in ``max_bytes``."""
    return int(max_bytes) // ROW_BYTES


def record_bytes(rows: int) -> int:
    return int(rows) * ROW_BYTES


class RecordBuffers(NamedTuple):
    """Preallocated arrays the kernel writes into (same names as FIELDS)."""

    t_s: np.ndarray
    position_ned_m: np.ndarray
    velocity_ned_m_s: np.ndarray
    quaternion_wxyz: np.ndarray
    euler_rad: np.ndarray
    rates_body_rad_s: np.ndarray
    position_sp_ned_m: np.ndarray
    velocity_sp_ned_m_s: np.ndarray
    acceleration_sp_ned_m_s2: np.ndarray
    thrust_sp_ned: np.ndarray
    attitude_sp_wxyz: np.ndarray
    euler_sp_rad: np.ndarray
    rates_sp_body_rad_s: np.ndarray
    torque_sp_norm: np.ndarray
    thrust_sp_norm: np.ndarray
    motor_cmd_norm: np.ndarray
    rotor_rpm: np.ndarray
    rotor_thrust_N: np.ndarray
    rotor_torque_Nm: np.ndarray
    thrust_total_N: np.ndarray
    power_W: np.ndarray
    wind_ned_m_s: np.ndarray
    mission_item: np.ndarray
    landed: np.ndarray
    gyro_body_rad_s: np.ndarray
    rates_filtered_rad_s: np.ndarray
    ang_acc_rad_s2: np.ndarray
    accel_body_m_s2: np.ndarray


def allocate_buffers(n_rows: int) -> RecordBuffers:
    # Uninitialised: rows count only once the kernel has written them (Simulation exposes rows < its count).
    arrays = {}
    for name, (cols, _) in FIELDS.items():
        shape = (n_rows,) if cols == 0 else (n_rows, cols)
        arrays[name] = np.empty(shape)
    return RecordBuffers(**arrays)


def grow_buffers(buf: RecordBuffers, n_rows: int) -> RecordBuffers:
    new = allocate_buffers(n_rows)
    n = buf.t_s.shape[0]
    for name in FIELDS:
        getattr(new, name)[:n] = getattr(buf, name)
    return new


@dataclass
class FlightRecord:
    """A finished (or in-progress) flight: the per-step arrays plus its metadata.

    ``meta`` holds mission name, waypoints, seed, parameters, how the flight ended, etc.
    """

    arrays: dict[str, np.ndarray]
    meta: dict = field(default_factory=dict)

    def __getattr__(self, name):
        arrays = self.__dict__.get("arrays", {})
        if name in arrays:
            return arrays[name]
        raise AttributeError(name)

    def __len__(self) -> int:
        return int(self.arrays["t_s"].shape[0])

    @classmethod
    def from_buffers(cls, buf: RecordBuffers, n: int, meta: dict, copy: bool = True,
                     fields=FIELDS) -> "FlightRecord":
        """The first n rows of buf; copy=False hands over views (for a vehicle that flies no more)."""
        rows = {name: getattr(buf, name)[:n] for name in fields}
        return cls({k: v.copy() for k, v in rows.items()} if copy else rows, dict(meta))

    def slice(self, start: int, stop: int | None = None) -> "FlightRecord":
        return FlightRecord({k: v[start:stop] for k, v in self.arrays.items()}, dict(self.meta))

    def save(self, path: str | Path) -> Path:
        path = Path(path)
        np.savez_compressed(path, __meta__=np.frombuffer(json.dumps(self.meta).encode(), dtype=np.uint8),
                            **self.arrays)
        return path if path.suffix == ".npz" else path.with_suffix(path.suffix + ".npz")

    @classmethod
    def load(cls, path: str | Path) -> "FlightRecord":
        with np.load(path) as z:
            meta = json.loads(bytes(z["__meta__"]).decode()) if "__meta__" in z else {}
            arrays = {k: z[k] for k in z.files if k != "__meta__"}
        return cls(arrays, meta)
