"""ModelPool: one build in flight, a newer target replaces the queued one, cache hits, switch.

And the estimator's worker process: its model is the one built here, to the last bit, and
it ends with the process it builds for, even one killed by SIGKILL.
"""

import math
import os
import signal
import subprocess
import sys
import threading
import time
from concurrent.futures.process import BrokenProcessPool

import numpy as np
import pytest
from threadpoolctl import threadpool_limits

from cylinder_hydro.loads import EstimatorConfig
from cylinder_hydro.model_pool import PARENT_POLL_S, ModelPool, model_worker
from cylinder_hydro.model_slot import ModelSlot, build_model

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
    assert pool.time_to_take_over(pending) == pytest.approx(math.pi - 0.5, rel=1e-12)
    pool.update((0.2, W), 7, [])
    pool._models[(0.2, W)].result()
    assert pool.builds == 3 and built[-1] == (0.2, W)
    pending.age += math.pi
    assert pool.blend_weight(pending) == 1.0 and pool.time_to_take_over(pending) == 0.0
    pool.promote()
    assert pool.active is pending and pool.pending is None
    pool.close()


def test_a_warming_pending_slot_gives_way_to_a_settled_current_only():
    # After a step the filtered current passes 0.1 on its way to 0.3: the pending slot of
    # 0.1, not blended in yet, is replaced by the model of 0.3 once the filter has caught
    # up (settled), not while it moves (a ramp), and never once its blend has started.
    pool, built = _pool(delay=2)
    for n in range(3):
        pool.update((0.0, W), n, [], settled=True)
    for n in range(3, 6):
        pool.update((0.1, W), n, [])
    assert pool.pending.key == (0.1, W)
    for n in range(6, 10):
        pool.update((0.3, W), n, [])  # moving: queued behind the warming slot
    assert pool.pending.key == (0.1, W) and pool.builds == 2
    for n in range(10, 13):
        pool.update((0.3, W), n, [], settled=True)  # built, ready at sample 12
    assert pool.builds == 3 and built[-1] == (0.3, W)
    assert pool.pending.key == (0.3, W) and pool.pending.age == 0.0
    assert pool.active.key == (0.0, W)  # the output is the active model's throughout
    blending = pool.pending
    blending.age = blending.ramp_s + 3.0 * math.pi + 0.5
    assert pool.blend_weight(blending) > 0.0
    for n in range(13, 17):
        pool.update((0.5, W), n, [], settled=True)  # built, but the blend runs on
    assert pool.pending is blending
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


def test_a_build_lost_with_its_worker_process_is_asked_for_again():
    calls = []

    def build(key):
        calls.append(key)
        if len(calls) == 1:
            raise BrokenProcessPool('worker died')
        return key

    pool, _ = _pool(delay=0, build=build)
    warnings = []
    pool.update((0.1, W), 0, warnings)
    assert pool.active is None and not pool.failed
    pool.update((0.1, W), 1, warnings)
    assert pool.active.key == (0.1, W) and pool.builds == 2 and not warnings
    pool.close()


def test_the_estimator_builds_in_another_process_the_same_model_to_the_bit():
    config = EstimatorConfig(body='free')
    key = (0.2, 3.13)
    worker = model_worker()
    assert worker.submit(os.getpid).result() != os.getpid()
    remote = worker.submit(build_model, config, key).result()
    with threadpool_limits(limits=1, user_api='blas'):  # as the worker's initializer
        local = build_model(config, key)
    for name in ('folded', '_ring'):
        assert np.array_equal(getattr(remote.model.stepper, name),
                              getattr(local.model.stepper, name))
    for name in ('basis', 'taps'):
        assert np.array_equal(getattr(remote.incident.kernels, name),
                              getattr(local.incident.kernels, name))
    for name in ('response_phi', 'force', 'restoring'):
        assert np.array_equal(getattr(remote.coupling, name), getattr(local.coupling, name))
    # Stepped alike: the same forces, first and second order, to the last bit.
    eta = 0.1 * np.sin(3.13 * 0.05 * np.arange(400))
    slots = [ModelSlot(key, b, 4.0) for b in (remote, local)]
    span = slots[0].span
    for n in range(2 * span + 1, 2 * span + 61):
        window = eta[n - 2 * span - 1:n]
        (f1, s1), (f2, s2) = (s.step(s.kernels.taps @ window) for s in slots)
        assert np.array_equal(f1, f2) and np.array_equal(s1, s2)
    assert np.any(f1 != 0.0)


def _alive(pid: int) -> bool:
    """Whether process ``pid`` runs (a zombie, dead but not yet reaped, does not)."""
    try:
        with open(f'/proc/{pid}/stat') as stat:
            return stat.read().rsplit(')', 1)[1].split()[0] != 'Z'
    except FileNotFoundError:
        return False


_HOLDER = """
import os, sys, time
from cylinder_hydro.model_pool import model_worker
print(model_worker().submit(os.getpid).result(), flush=True)
time.sleep(120)
"""


@pytest.mark.skipif(not os.path.isdir('/proc/self'), reason='reads /proc')
def test_the_worker_exits_when_its_process_is_killed():
    # SIGKILL runs no clean-up in the parent: the worker must notice by itself.
    holder = subprocess.Popen([sys.executable, '-c', _HOLDER], stdout=subprocess.PIPE,
                              text=True)
    worker = None
    try:
        worker = int(holder.stdout.readline())
        time.sleep(2 * PARENT_POLL_S)
        assert _alive(worker), 'the worker must live while its parent does'
        holder.kill()
        holder.wait()
        deadline = time.monotonic() + 10 * PARENT_POLL_S + 5.0
        while _alive(worker) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert not _alive(worker)
    finally:
        holder.kill()
        holder.wait()
        if worker is not None and _alive(worker):  # no orphan left by a failure
            os.kill(worker, signal.SIGKILL)


def test_the_switch_note_says_when_the_new_model_is_ready_and_takes_over():
    pool, _ = _pool(delay=5)
    for n in range(6):
        pool.update((0.0, W), n, [])
    pool.update((0.1, W), 6, [])
    assert pool.switch_note(6, 0.05) == ('switching: the model for 0.1 m/s is built, '
                                         'ready in 0.25 s, then warmed up')
    for n in range(7, 12):
        pool.update((0.1, W), n, [])
    pool.pending.age = 0.5  # ramp 1 s, settle 3 and blend 1 period of pi s: 12.57 s left
    assert pool.switch_note(11, 0.05) == 'switching: the model for 0.1 m/s takes over in 13.1 s'
    pool.close()
