"""Control allocation: geometry -> effectiveness, its normalised inverse, desaturation."""
import numpy as np
import pytest

from sitl.control.allocation import allocate, allocation_matrix, effectiveness_matrix
from sitl.vehicle.rotor_layout import layout_plus, layout_x


@pytest.mark.parametrize("layout", [layout_plus, layout_x])
def test_allocation_inverts_effectiveness(layout):
    # GIVEN a symmetric quad, WHEN its effectiveness is multiplied by the allocation matrix,
    # THEN each axis maps onto itself only (a diagonal matrix: the normalisation scales each axis).
    px, py, km = layout(0.32, 0.04)
    b = effectiveness_matrix(px, py, km)
    m = allocation_matrix(b)
    prod = b @ m
    assert np.allclose(prod - np.diag(np.diag(prod)), 0.0, atol=1e-12)
    assert np.all(np.diag(prod) > 0)


def test_plus_layout_matches_paper_mixer():
    # Paper: u2 = l(T4 - T2), u3 = l(T3 - T1), u4 proportional to T1 - T2 + T3 - T4.
    l, km = 0.32, 0.04
    b = effectiveness_matrix(*layout_plus(l, km))
    t = np.array([1.0, 2.0, 3.0, 4.0])
    roll, pitch, yaw, total = b @ t
    assert roll == pytest.approx(l * (t[3] - t[1]))
    assert pitch == pytest.approx(l * (t[2] - t[0]))
    assert yaw == pytest.approx(km * (t[0] - t[1] + t[2] - t[3]))
    assert total == pytest.approx(t.sum())


def _alloc(torque, thrust, mix):
    u = np.zeros(4)
    sp, sn = np.zeros(3, dtype=bool), np.zeros(3, dtype=bool)
    allocate(np.asarray(torque, float), thrust, mix, u, sp, sn)
    return u, sp, sn


def test_pure_thrust_is_equal_on_all_motors():
    mix = allocation_matrix(effectiveness_matrix(*layout_x(0.32, 0.04)))
    u, sp, sn = _alloc([0, 0, 0], 0.4, mix)
    assert np.allclose(u, 0.4)
    assert not sp.any() and not sn.any()


def test_roll_command_raises_left_rotors():
    # Positive roll (right wing down, FRD) needs more thrust on the left (py < 0) rotors.
    px, py, km = layout_x(0.32, 0.04)
    mix = allocation_matrix(effectiveness_matrix(px, py, km))
    u, _, _ = _alloc([0.1, 0, 0], 0.5, mix)
    py = np.array(py)
    assert np.all(u[py < 0] > 0.5) and np.all(u[py > 0] < 0.5)
    # And the produced body moment is a positive roll with no pitch or yaw.
    moment = effectiveness_matrix(px, py, km) @ u
    assert moment[0] > 0 and abs(moment[1]) < 1e-12 and abs(moment[2]) < 1e-12


def test_desaturation_keeps_commands_in_range_and_flags_saturation():
    mix = allocation_matrix(effectiveness_matrix(*layout_plus(0.32, 0.04)))
    u, sp, sn = _alloc([0.8, 0.0, 0.9], 0.95, mix)
    assert np.all(u >= 0.0) and np.all(u <= 1.0)
    # Roll/pitch win over yaw: the yaw torque is what gets cut, and the allocator says so.
    assert sp[2]
    # Exhaustive small grid: never out of range, whatever is asked.
    for r in np.linspace(-2, 2, 5):
        for y in np.linspace(-2, 2, 5):
            for c in np.linspace(0, 1, 5):
                u, _, _ = _alloc([r, -r, y], c, mix)
                assert np.all(u >= -1e-12) and np.all(u <= 1 + 1e-12)
