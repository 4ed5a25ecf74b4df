"""The stamped frame compares one epoch instead of the simulation's parts one by one.

``Simulation``'s plant, firmware, HAL, clock, fault state and recorder are properties whose
setters move the sensor epoch (``fcsim.sensors.sim_epoch``), and its physics hooks and PWM
filters are ``EpochList``s that move it on every change in place, so ``FrameBurst.run``'s
stamped check holds the epoch and the simulation instead of comparing five identities and the
hook list every frame.  These tests move each of those once after a run of stamped frames and
check that the frame after it asks ``applies`` again and that every frame equals the per-pass
reference (tests/perf/test_pass_batch.py's state: plant, clock, register files, bus counters,
drivers, IMU sample, PWM, attitude, the fault state's last update).
"""
from __future__ import annotations

import pytest

from fcsim.burst.frame import compiled
from fcsim.recorder import Recorder
from fcsim.scenario import Scenario
from fcsim.sensors.sim_epoch import SENSOR_EPOCH, EpochList
from fcsim.burst.frame import _SHADOWABLE
from tests.perf.test_pass_batch import PATHS, _same, _shadow, _sim, _state, _unshadow

pytestmark = pytest.mark.skipif(not compiled(), reason="the burst runs only with compiled kernels")


def _same_part(name):
    """The part set again to itself: nothing changes but the setter ran."""
    return lambda sim: setattr(sim, name, getattr(sim, name))


def _hooks(change):
    def act(sim):
        change(sim.physics_hooks)
    return act


def _noop(_sim):
    return None


def _identity_filter(pulses):
    return pulses


def _set_recorder(sim):
    sim.recorder = Recorder()


def _drop_recorder(sim):
    sim.recorder = None


#: frame -> what is done before it (each must make that frame ask ``applies`` again)
_BREAKERS = {
    260: _same_part("plant"), 263: _same_part("firmware"), 266: _same_part("hal"),
    269: _same_part("faults"), 272: _same_part("clock"),
    275: _hooks(lambda h: h.append(_noop)), 277: _hooks(lambda h: h.remove(_noop)),
    280: _hooks(lambda h: h.extend([_noop])), 282: _hooks(lambda h: h.pop()),
    285: _hooks(lambda h: h.insert(0, _noop)), 287: _hooks(lambda h: h.__delitem__(0)),
    290: lambda s: s.physics_hooks.__iadd__([_noop]), 292: _hooks(lambda h: h.clear()),
    295: lambda s: setattr(s, "physics_hooks", [_noop]), 297: lambda s: setattr(s, "physics_hooks", []),
    300: lambda s: s.pwm_filters.append(_identity_filter), 302: lambda s: s.pwm_filters.clear(),
    305: _set_recorder, 307: _drop_recorder,
}


def _fly_breakers(breakers, loop_rate_hz, frames, lead):
    """Each path flown with ``breakers`` (frame after ``lead`` -> action); every frame equal to
    the per-pass reference; the frames the engine path asked ``applies`` at."""
    rows, asked = {}, {}
    for path in PATHS:
        sim = _sim(path, Scenario.empty(4.0), loop_rate_hz, 5, 17)
        seen = set()
        if sim.burst is not None:
            applies = sim.burst.applies

            def spy(s, _applies=applies, _seen=seen):
                _seen.add(s.frames)
                return _applies(s)
            sim.burst.applies = spy
        out = []
        for k in range(frames + lead):
            if k - lead in breakers:
                breakers[k - lead](sim)
            sim.step_frame()
            out.append(_state(sim))
        rows[path], asked[path] = out, seen
        if path == "engine":
            assert sim.burst.frames_engine > 150
    _same(rows)
    return asked["engine"]


@pytest.mark.parametrize("loop_rate_hz", [100, 400])
def test_each_part_set_or_list_changed_drops_the_stamp_and_equals_the_reference(loop_rate_hz):
    lead = 0 if loop_rate_hz == 100 else 600      # (the boot calibration's frames first)
    seen = _fly_breakers(_BREAKERS, loop_rate_hz, 380, lead)
    missed = [k for k in _BREAKERS if k + lead not in seen]
    assert missed == [], f"frames {missed} kept the stamp after a part or a list moved"
    # between the breakers the engine frames follow each other on the stamp alone
    assert len([k for k in range(200 + lead, 260 + lead) if k not in seen]) > 50
    assert len([k for k in range(310 + lead, 380 + lead) if k not in seen]) > 60


_OBJECTS = (lambda s: s.plant, lambda s: s.hal, lambda s: s.hal.board, lambda s: s.hal.board.accel,
            lambda s: s.hal.board.gyro)


def test_each_shadowable_method_shadowed_and_deleted_drops_the_stamp():
    """Every name the stamped check spells out, on its object: an instance attribute set (calling
    the method it shadows, so the flight is unchanged) and deleted two frames later."""
    breakers, k = {}, 250
    for obj_of, names in zip(_OBJECTS, _SHADOWABLE):
        for name in names:
            breakers[k], breakers[k + 2] = _shadow(obj_of, name), _unshadow(obj_of, name)
            k += 5
    assert len(breakers) == 20
    seen = _fly_breakers(breakers, 100, k + 20, 0)
    missed = [k for k in breakers if k not in seen]
    assert missed == [], f"frames {missed} kept the stamp after a shadow was set or deleted"
    assert len([k for k in range(200, 250) if k not in seen]) > 40


def test_epoch_list_moves_the_epoch_on_every_change_in_place():
    lst = EpochList([1, 2, 3])
    changes = [lambda l: l.append(4), lambda l: l.extend([5]), lambda l: l.insert(0, 0),
               lambda l: l.remove(0), lambda l: l.pop(), lambda l: l.__setitem__(0, 9),
               lambda l: l.__delitem__(0), lambda l: l.__iadd__([7]), lambda l: l.__imul__(2),
               lambda l: l.sort(), lambda l: l.reverse(), lambda l: l.clear()]
    for change in changes:
        before = SENSOR_EPOCH.value
        change(lst)
        assert SENSOR_EPOCH.value == before + 1
    assert lst == [] and type(lst) is EpochList
    before = SENSOR_EPOCH.value
    assert lst == [] and len(lst) == 0 and list(lst) == []        # reads do not move it
    assert SENSOR_EPOCH.value == before


def test_the_simulation_keeps_its_hooks_as_epoch_lists():
    sim = _sim("engine", Scenario.empty(1.0), 100, 5, 3)
    sim.physics_hooks = (_noop,)
    assert type(sim.physics_hooks) is EpochList and sim.physics_hooks == [_noop]
    sim.pwm_filters = []
    assert type(sim.pwm_filters) is EpochList
    before = SENSOR_EPOCH.value
    sim.plant = sim.plant
    assert SENSOR_EPOCH.value == before + 1
