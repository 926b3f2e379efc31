"""Rotor geometry and the radiation angle zeta in flight.

Frames as in the simulation core: world NED (ground at z = 0, altitude = -z), body FRD,
quaternion [w, x, y, z] body -> NED.

zeta (the data's radiation angle, see dataset.py) is measured from the rotor's
downstream axis: the body +z axis (down when the vehicle is level) rotated into NED.
For a rotor hub at h, axis a and a receiver at g:  cos zeta = a . (g - h) / |g - h|,
so zeta = 0 straight below a level rotor and pi/2 in its disc plane; tilting the
vehicle by phi moves the receivers below it to zeta ~ phi. For the source sound power
time series the direction is the nadir (the ground point below the vehicle):
cos zeta = a_z, the same for every rotor.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class RotorGeometry:
    """Rotors of the vehicle.

    positions_body_m (n_rotors, 3): hub positions, body FRD, m, in the order of the flight
    record's rotor columns. n_blades, diameter_m: the rotor. blade_volume_m3: volume of one
    blade (thickness noise). effective_radius_frac: radius of the equivalent compact
    source as a fraction of the tip radius (0.8 in Gutin's method).
    """

    positions_body_m: np.ndarray
    n_blades: int = 2
    diameter_m: float = 0.6
    blade_volume_m3: float = 4.75e-5
    effective_radius_frac: float = 0.8

    @property
    def n_rotors(self) -> int:
        return int(self.positions_body_m.shape[0])

    @property
    def effective_radius_m(self) -> float:
        return 0.5 * self.diameter_m * self.effective_radius_frac

    @classmethod
    def quad(cls, layout: str = "plus", arm_m: float = 0.32, **rotor) -> "RotorGeometry":
        """The simulation core's quadrotor layouts ('plus' = the paper's, or 'x'), same rotor order."""
        from sitl.vehicle.rotor_layout import layout_plus, layout_x

        if layout not in ("plus", "x"):
            raise ValueError(f"layout must be 'plus' or 'x', got {layout!r}")
        px, py, _ = (layout_plus if layout == "plus" else layout_x)(arm_m, 0.0)
        pos = np.column_stack([px, py, np.zeros(len(px))])
        return cls(pos, **rotor)


def normalised(q: np.ndarray) -> np.ndarray:
    q = np.asarray(q, dtype=float)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def rotation_matrices(q_wxyz: np.ndarray) -> np.ndarray:
    """(N, 3, 3) body FRD -> NED rotation matrices of quaternions (N, 4)."""
    w, x, y, z = normalised(q_wxyz).T
    r = np.empty((w.shape[0], 3, 3))
    r[:, 0, 0] = 1 - 2 * (y * y + z * z)
    r[:, 0, 1] = 2 * (x * y - w * z)
    r[:, 0, 2] = 2 * (x * z + w * y)
    r[:, 1, 0] = 2 * (x * y + w * z)
    r[:, 1, 1] = 1 - 2 * (x * x + z * z)
    r[:, 1, 2] = 2 * (y * z - w * x)
    r[:, 2, 0] = 2 * (x * z - w * y)
    r[:, 2, 1] = 2 * (y * z + w * x)
    r[:, 2, 2] = 1 - 2 * (x * x + y * y)
    return r


def nadir_zeta(q_wxyz: np.ndarray) -> np.ndarray:
    """(N,) radiation angle toward the ground point below, rad (= the tilt of the rotor axis)."""
    w, x, y, z = normalised(q_wxyz).T
    return np.arccos(np.clip(1.0 - 2.0 * (x * x + y * y), -1.0, 1.0))


def rotor_positions_ned(position_ned_m: np.ndarray, rot: np.ndarray, rotors_body_m: np.ndarray) -> np.ndarray:
    """(N, n_rotors, 3) hub positions in NED, m."""
    return position_ned_m[:, None, :] + np.einsum("nij,rj->nri", rot, rotors_body_m)


def radiation_angle(hub_ned_m: np.ndarray, axis_ned: np.ndarray, receiver_ned_m: np.ndarray) -> np.ndarray:
    """zeta (rad) between the rotor's downstream axis and the hub -> receiver direction (broadcasting)."""
    v = receiver_ned_m - hub_ned_m
    c = np.sum(v * axis_ned, axis=-1) / np.linalg.norm(v, axis=-1)
    return np.arccos(np.clip(c, -1.0, 1.0))


def rotor_geometry(meta: dict) -> RotorGeometry:
    """The acoustic model's rotor geometry from a flight record's meta (body FRD, m)."""
    pos = np.array(meta["rotor_positions_m"], dtype=float)
    return RotorGeometry(pos, n_blades=int(meta.get("rotor_blades", 2)), diameter_m=float(meta.get("rotor_diameter_m", 0.6)))
