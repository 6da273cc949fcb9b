"""Save/restore for iterative coupling: replaying the same inputs from a restored state."""
from __future__ import annotations

import numpy as np

from chassis import Road

OUTPUTS = ["hull.z", "hull.vz", "hull.az", "hull.pitch", "hull.pitch_acc", "cylinder[3].displacement",
           "tension.displacement", "wheel[1].contact_force"]


def _run(ch, n, f0, k=60e3, c=4e3):
    p = ch.params
    h = p.physics_step_s
    out = []
    for s in range(n):
        for i in range(6):
            x = ch.get_value(f"cylinder[{i + 1}].displacement")
            v = ch.get_value(f"cylinder[{i + 1}].velocity")
            ch.set_value(f"cylinder[{i + 1}].force", f0[i] + k * (x - p.static_compression_m) + c * v)
        ch.do_step(s * h, h)
        out.append([ch.get_value(name) for name in OUTPUTS])
    return np.array(out)


def _replay(ch, warm, n):
    f0 = ch.static_cylinder_forces()
    _run(ch, warm, f0)
    token = ch.get_state()
    t_saved = ch.time_s
    first = _run(ch, n, f0)
    ch.set_state(token)
    assert ch.time_s == t_saved
    second = _run(ch, n, f0)
    ch.set_state(token)  # a token can be restored again
    third = _run(ch, n, f0)
    return first, second, third


def test_band_replay_is_bit_exact(make_chassis):
    """Band, on the trapezoid's ramp (contacts active): restore + same inputs reproduces every
    output bit for bit (reference: the first run), twice."""
    ch = make_chassis(road=Road(kind="trapezoid", obstacle_start_m=2.0))
    first, second, third = _replay(ch, warm=1000, n=500)
    assert np.array_equal(first, second)
    assert np.array_equal(first, third)


def test_chain_numba_replay_is_bit_exact(make_chassis):
    """Chain on numba (the default), on the trapezoid's ramp (shoes sliding, sticking, wrapping):
    its state is one vector (shoes, friction slots, hull), so restore + same inputs
    reproduces every output bit for bit, from the same token twice, and an older token is
    still valid after a newer one was saved."""
    ch = make_chassis(track="chain", road=Road(kind="trapezoid", obstacle_start_m=2.0))
    old = ch.get_state()
    first, second, third = _replay(ch, warm=600, n=300)
    assert np.array_equal(first, second)
    assert np.array_equal(first, third)
    assert np.ptp(first[:, 0]) > 1e-4  # the hull moved
    ch.set_state(old)
    assert ch.time_s == 0.0


def test_chain_replay_difference_is_bounded(make_chassis):
    """Chain on PyBullet: its restoreState does not save contact caches; the chassis drops them on
    both branches (before saving, after restoring), which takes the replay error from
    ~2e-4 m to ~1e-6..2e-5 m after 300 steps. Stated remaining difference: ~1e-8 m after one
    step; positions within 1e-4 m and measured accelerations within 1 m/s2 over 300 steps
    (the shoes' contact chatter amplifies what is still not restored); the two replays from
    the same token agree to the same bound."""
    ch = make_chassis(track="chain", chain_integrator="pybullet")
    first, second, third = _replay(ch, warm=300, n=300)
    pos = [OUTPUTS.index(n) for n in ("hull.z", "hull.pitch", "cylinder[3].displacement")]
    acc = [OUTPUTS.index(n) for n in ("hull.az",)]
    assert np.abs(first[0, pos] - second[0, pos]).max() < 1e-6
    assert np.abs(first[:, pos] - second[:, pos]).max() < 1e-4
    assert np.abs(first[:, acc] - second[:, acc]).max() < 1.0
    assert np.abs(second[:, pos] - third[:, pos]).max() < 1e-4
    # and the runs are not trivially identical: the hull moved over the 300 steps
    assert np.ptp(first[:, pos[0]]) > 1e-6


def test_chain_rejects_a_superseded_token(make_chassis):
    """Chain on PyBullet: saving renames the colliders, so an older token cannot be restored: clear error."""
    import pytest

    ch = make_chassis(track="chain", chain_integrator="pybullet")
    old = ch.get_state()
    ch.do_step(0.0, 0.001)
    ch.get_state()
    with pytest.raises(ValueError, match="only the state saved or restored last"):
        ch.set_state(old)
