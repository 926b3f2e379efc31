"""The kernel's loop-break excitation and SIM_LOOP_DELAY (what `tuner verify` flies)."""
import numpy as np
import pytest

from sitl.control.nav_state import MODE_MISSION
from sitl.errors import ParamError, SitlError
from sitl.sim.simulation import Simulation

from conftest import MISSIONS


def _hover(**params):
    sim = Simulation(params=params or None, wind=False)
    sim.set_mission(MISSIONS / "hover.yaml")
    sim.arm()
    sim.set_mode(MODE_MISSION)
    return sim


def test_loop_delay_holds_the_motor_commands_back_by_whole_steps():
    first = {}
    for delay in (0, 1, 3):
        sim = _hover(SIM_LOOP_DELAY=delay)
        sim.step(200)
        rec = sim.record()
        cmd = np.flatnonzero(rec.motor_cmd_norm[:, 0] > 0)[0]
        spin = np.flatnonzero(rec.rotor_rpm[:, 0] > 0)[0]
        first[delay] = (cmd, spin)
    # the commands start at the same step; the rotors react `delay` steps later
    assert first[0][0] == first[1][0] == first[3][0]
    assert [first[d][1] - first[0][1] for d in (1, 3)] == [1, 3]


def test_loop_delay_outside_its_range_is_refused():
    with pytest.raises(ParamError, match="SIM_LOOP_DELAY"):
        Simulation(params={"SIM_LOOP_DELAY": 21})
    with pytest.raises(ParamError, match="SIM_LOOP_DELAY"):
        Simulation(params={"SIM_LOOP_DELAY": 1.5})


@pytest.mark.parametrize("column, field, axis", [(0, "torque_sp_norm", 0), (2, "torque_sp_norm", 2),
                                                 (4, "rates_sp_body_rad_s", 1)])
def test_an_excitation_row_is_added_at_its_step_and_nowhere_before(column, field, axis):
    base, hit = _hover(), _hover()
    for s in (base, hit):
        s.step(1500)  # hovering
    j = hit.steps + 10
    table = np.zeros((1, 6))
    table[0, column] = 0.01
    hit.set_excitation(table, j)
    for s in (base, hit):
        s.step(40)
    a, b = getattr(base.record(), field), getattr(hit.record(), field)
    assert np.array_equal(a[:j], b[:j])
    assert b[j, axis] - a[j, axis] == pytest.approx(0.01, abs=1e-15)
    assert not np.array_equal(a[j + 1:], b[j + 1:])  # the loop reacts


def test_no_excitation_flies_the_same_bits():
    a, b = _hover(), _hover()
    b.set_excitation(np.ones((5, 6)) * 0.1, 10_000)  # set, then taken back before it starts
    b.set_excitation(None)
    for s in (a, b):
        s.step(800)
    ra, rb = a.record(), b.record()
    assert all(np.array_equal(ra.arrays[k], rb.arrays[k], equal_nan=True) for k in ra.arrays)


def test_excitation_of_the_wrong_shape_or_not_finite_is_refused():
    sim = _hover()
    with pytest.raises(SitlError, match="excitation"):
        sim.set_excitation(np.zeros((4, 3)))
    with pytest.raises(SitlError, match="excitation"):
        sim.set_excitation(np.full((4, 6), np.nan))


def test_a_restored_snapshot_flies_the_same_steps_bit_for_bit():
    """GIVEN a hover and a snapshot of its state, WHEN the same 100 steps are flown twice from it (with
    other steps and a parameter change between), THEN both stretches of record are identical, and the
    state the snapshot holds did not move with the flight."""
    sim = _hover()
    sim.step(400)
    snap = sim.snapshot()
    x0 = np.array(snap.state.x)
    k0 = sim.steps
    sim.step(100)
    first = np.array(sim.view("rates_body_rad_s", sim.rows - 100, sim.rows)), np.array(sim.view("motor_cmd_norm", sim.rows - 100, sim.rows))
    sim.set_excitation(np.full((50, 6), 0.01), sim.steps)  # something else in between
    sim.step(300)
    assert not np.array_equal(sim.state.x, x0) and np.array_equal(snap.state.x, x0)
    sim.set_excitation(None)
    sim.restore(snap)
    assert sim.steps == k0 and np.array_equal(sim.state.x, x0)
    sim.step(100)
    again = np.array(sim.view("rates_body_rad_s", sim.rows - 100, sim.rows)), np.array(sim.view("motor_cmd_norm", sim.rows - 100, sim.rows))
    assert np.array_equal(first[0], again[0]) and np.array_equal(first[1], again[1])
    assert np.any(first[0] != 0.0)


@pytest.mark.parametrize("vehicle", ["x500", "m300"])
def test_a_restored_snapshot_replays_the_imu_noise_and_the_turbulence(vehicle):
    """GIVEN a vehicle with gyro noise and vibration hovering in turbulence and a snapshot, WHEN the same 100
    steps are flown twice from it with other steps between, THEN the gyro record and the wind are identical
    (the noise still to come is part of the snapshot): a readiness step minus its twin flight without the
    step is the step's own effect, not two different noise draws. Drawn afresh, the noise differs."""
    sim = Simulation(vehicle=vehicle, wind=True)
    sim.set_mission(MISSIONS / "hover.yaml")
    sim.arm()
    sim.set_mode(MODE_MISSION)
    sim.step(300)
    snap = sim.snapshot()

    def stretch():
        sim.step(100)
        return (np.array(sim.view("rates_body_rad_s", sim.rows - 100, sim.rows)),
                np.array(sim.view("wind_ned_m_s", sim.rows - 100, sim.rows)))

    first = stretch()
    sim.step(250)
    sim.restore(snap)
    again = stretch()
    assert np.array_equal(first[0], again[0]) and np.array_equal(first[1], again[1])
    assert np.std(first[0][:, 0]) > 0 and np.std(first[1][:, 0]) > 0
    # and the noise is there: the same stretch flown with the noise streams drawn on differs
    sim.restore(snap)
    sim._imu_rng = np.random.default_rng(12345)
    sim._pending_imu = sim._pending_imu[:0]
    assert not np.array_equal(first[0], stretch()[0])


@pytest.mark.parametrize("vehicle", ["x500", "m300"])
def test_a_restore_brings_back_the_setpoints_a_slower_loop_holds(vehicle):
    """GIVEN a multi-rate vehicle (rate loop faster than the position loop) hovering and a snapshot taken
    between two runs of its slower loops, WHEN a stretch is flown from it, then something else (an excitation
    that moves every setpoint), then the snapshot restored and the stretch flown again THEN the two are
    identical: the setpoints the slower loops hold until their next run come back with the snapshot, so
    experiments flown from one snapshot do not depend on the order they are flown in."""
    sim = Simulation(vehicle=vehicle, wind=False)
    sim.set_mission(MISSIONS / "hover.yaml")
    sim.arm()
    sim.set_mode(MODE_MISSION)
    sim.step(301)
    assert sim.fp.pos_div > 1 or sim.fp.substeps > 1  # a multi-rate vehicle, or the test tests nothing
    snap = sim.snapshot()

    def stretch():
        sim.step(40)
        return np.array(sim.view("rates_body_rad_s", sim.rows - 40, sim.rows))

    first = stretch()
    sim.set_excitation(np.full((60, 6), 0.05), sim.steps)
    sim.step(60)
    sim.set_excitation(None)
    sim.restore(snap)
    assert np.array_equal(first, stretch())


def test_switching_between_excitation_tables_flies_as_setting_each_afresh():
    """GIVEN one hover that switches between no excitation and tables of two shapes (set_excitation hands the
    state back it held for a shape, its table written in place) and a twin that rebuilds the state at every
    switch, WHEN both fly the same schedule THEN their records are identical, and the first did reuse its
    states."""
    a, b = _hover(), _hover()
    for s in (a, b):
        s.step(1500)
    rng = np.random.default_rng(5)
    states = []
    for n in (40, 0, 60, 0, 40, 0, 60, 40):
        sig = rng.normal(size=(n, 6)) * 0.01 if n else None
        for s in (a, b):
            if s is b:
                s._states_by_table = {}  # nothing held: rebuilt each time
            s.set_excitation(sig, s.steps + 5)
            s.step(80)
        states.append(a.state)
    ra, rb = a.record(), b.record()
    assert all(np.array_equal(ra.arrays[k], rb.arrays[k], equal_nan=True) for k in ra.arrays)
    assert states[1] is states[3] is states[5]  # no table: the same state each time


def test_still_air_skips_the_turbulence_draws_but_not_the_stream():
    """GIVEN a vehicle in still air (its flights draw no turbulence noise: the kernel reads none there), WHEN
    turbulence is switched on after 300 steps, or a snapshot taken in still air is restored after it, THEN the
    turbulence noise is the stream's rows from step 300 on: where drawing every step's row would have left it."""
    from sitl.wind.dryden_filter import DRYDEN_INIT_NOISE_SIZE, wind_noise_generator

    sim = _hover()
    sim.step(250)
    snap = sim.snapshot()
    sim.step(50)
    sim.wind = True
    sim.rebind()
    rng = wind_noise_generator(int(sim.params["SIM_SEED"]))
    rng.standard_normal(DRYDEN_INIT_NOISE_SIZE)  # the filter's stationary start
    stream = rng.standard_normal((400, 3))
    assert np.array_equal(sim._kernel_args(100)[5], stream[300:400])
    sim.step(30)
    sim.restore(snap)  # from still air, the turbulence now on
    assert np.array_equal(sim._kernel_args(100)[5], stream[250:350])


def test_a_table_set_again_holds_zeros_before_its_signal_wherever_that_starts():
    """GIVEN a vehicle that sets tables of one shape (start + rows) whose signals start at other steps, between
    none and a table of another shape (set_excitation writes the table it holds for a shape in place), WHEN each
    is set THEN the vehicle's table is zeros before the start and the signal from there, as one built afresh."""
    sim = _hover()
    sim.step(100)
    rng = np.random.default_rng(7)
    total = sim.steps + 80
    for offset in (40, 10, 60, None, 0, 60, 30, 70):
        if offset is None:
            sim.set_excitation(None)
            sim.set_excitation(rng.normal(size=(5, 6)), total + 3)
            continue
        start = sim.steps + offset
        sig = rng.normal(size=(total - start, 6))
        sim.set_excitation(sig, start)
        expected = np.zeros((total, 6))
        expected[start:] = sig
        assert np.array_equal(sim.state.excitation, expected)
