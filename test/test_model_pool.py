"""ModelPool: one build in flight, a newer target replaces the queued one, cache hits, switch."""

import math
import threading

import pytest

from cylinder_hydro.model_pool import ModelPool

W = 2.0  # tuning frequency (rad/s): a period of pi s


class _Slot:
    def __init__(self, key, built):
        self.key, self.built, self.age, self.ramp_s = key, built, 0.0, 1.0


def _pool(delay=10, build=None):
    built = []

    def default(key):
        built.append(key)
        return f'model {key}'

    return ModelPool(build or default, _Slot, delay, 4, 3.0, 1.0), built


def test_a_newer_target_replaces_the_queued_one_never_the_running_build():
    release = threading.Event()
    started = []

    def build(key):
        started.append(key)
        release.wait(10)
        return key

    pool, _ = _pool(build=build)
    warnings = []
    pool.update((0.0, W), 0, warnings)  # submitted, in flight until sample 10
    for n, u in enumerate((0.1, 0.2, 0.3), start=1):
        pool.update((u, W), n, warnings)  # queued, each replacing the last
    assert pool.builds == 1 and pool._queued == (0.3, W)
    release.set()
    pool.update((0.3, W), 10, warnings)  # the first is due: the newest queued one starts
    assert pool._models[(0.3, W)].result() == (0.3, W)
    assert pool.builds == 2 and started == [(0.0, W), (0.3, W)]
    # The target's model is not ready: the one that is, rather than no force at all.
    assert pool.active is not None and pool.active.key == (0.0, W) and not warnings
    pool.close()


def test_models_are_used_at_their_sample_and_returns_are_cache_hits():
    pool, built = _pool(delay=5)
    for n in range(5):
        pool.update((0.0, W), n, [])
        assert pool.active is None  # done or not, not before sample 5
    pool.update((0.0, W), 5, [])
    assert pool.active.key == (0.0, W)
    pool.update((0.1, W), 6, [])  # built, then warmed up as the pending slot
    for n in range(7, 12):
        pool.update((0.1, W), n, [])
    assert pool.pending is not None and pool.pending.key == (0.1, W)
    pool.update((0.0, W), 12, [])  # back to the active model: the pending one is dropped
    assert pool.pending is None and pool.cache_hits == 1
    pool.update((0.1, W), 13, [])  # a cache hit: no build, a slot at once
    assert pool.pending.key == (0.1, W) and pool.cache_hits == 2
    assert built == [(0.0, W), (0.1, W)] and pool.builds == 2
    pool.close()


def test_builds_wait_while_a_pending_slot_warms_up_and_start_with_its_blend():
    pool, built = _pool(delay=2)
    for n in range(3):
        pool.update((0.0, W), n, [])
    for n in range(3, 6):
        pool.update((0.1, W), n, [])
    pending = pool.pending
    assert pending.key == (0.1, W)
    pool.update((0.2, W), 6, [])  # queued: the pending slot is not blended yet
    assert pool.builds == 2
    pending.age = pending.ramp_s + 3.0 * math.pi + 0.5  # settled: its blend has started
    assert 0.0 < pool.blend_weight(pending) < 1.0
    pool.update((0.2, W), 7, [])
    pool._models[(0.2, W)].result()
    assert pool.builds == 3 and built[-1] == (0.2, W)
    pending.age += math.pi
    assert pool.blend_weight(pending) == 1.0
    pool.promote()
    assert pool.active is pending and pool.pending is None
    pool.close()


def test_a_failed_build_is_reported_and_not_retried():
    def build(key):
        raise ValueError('tau too large')

    pool, _ = _pool(delay=0, build=build)
    warnings = []
    pool.update((0.9, W), 0, warnings)
    assert any('tau too large' in m for m in warnings) and pool.active is None
    warnings.clear()
    pool.update((0.9, W), 1, warnings)
    assert warnings == ['no model for U = 0.9 m/s: tau too large'] and pool.builds == 1
    pool.close()


@pytest.mark.parametrize('tolerance, expected', [(0.05, (0.0, W)), (0.001, (0.0, 2.02))])
def test_close_tunings_are_reused(tolerance, expected):
    pool, _ = _pool(delay=0)
    pool.update((0.0, W), 0, [])
    assert pool.key_for(0.0, 2.02, tolerance) == expected
    pool.close()
