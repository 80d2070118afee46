"""wave_load_node's diagnostics in a current that changes: filtered current, builds, WARN."""

import math

import pytest

rclpy = pytest.importorskip('rclpy')

from diagnostic_msgs.msg import DiagnosticStatus  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from std_msgs.msg import Float64  # noqa: E402

from cylinder_hydro.ros.wave_load_node import WaveLoadNode  # noqa: E402

W, DT = 3.0, 0.05  # encounter frequency (rad/s), time step (s)


def test_diagnostics_warn_with_both_currents_while_the_model_lags(context):
    node = WaveLoadNode(context=context, parameter_overrides=[
        Parameter('wave_frequency', value=W), Parameter('time_step', value=DT),
        Parameter('identification_window', value=6.0),
        Parameter('current_time_constant', value=0.5),
    ])
    try:
        node._on_current(Float64(data=0.0))
        statuses = []
        for n in range(1200):
            if n == 300:
                node._on_current(Float64(data=0.2))
            node.estimator.wait_for_workers()
            node._on_sample(Float64(data=0.1 * math.cos(W * n * DT)), {})
            status = node._diagnostics(node.last_output, node.get_clock().now().to_msg(),
                                       []).status[0]
            statuses.append((node.last_output.diagnostics, status))
        assert node.samples == 1200
        lagging = [(d, s) for d, s in statuses
                   if abs(d.model_current - d.filtered_current) > 0.01]
        assert lagging  # the step is followed with the build delay and the warm-up
        for d, s in lagging:
            assert s.level == DiagnosticStatus.WARN
            assert f'model current {d.model_current:.6g} m/s' in s.message
            assert f'filtered current {d.filtered_current:.6g} m/s' in s.message
        d, s = statuses[-1]
        values = {kv.key: kv.value for kv in s.values}
        # Settled: no current warning (the samples come as fast as the loop runs, so an
        # 'elevation burst' WARN may stand in the last status, depending on the timing).
        assert d.model_current == pytest.approx(0.2)
        assert not any(w.startswith('model current') for w in d.warnings)
        assert s.level == DiagnosticStatus.OK or all(
            w.startswith('elevation burst') for w in d.warnings)
        assert float(values['filtered current (m/s)']) == pytest.approx(0.2, abs=1e-6)
        assert float(values['target current (m/s)']) == pytest.approx(0.2)
        assert int(values['model builds']) == d.builds >= 2
        assert int(values['model cache hits']) == d.cache_hits
    finally:
        node.destroy_node()
