"""Test set-up for the whole run: ROS 2 traffic stays on this host, tests get their own domain."""

import itertools
import os
import sys

import pytest

# Before any test imports rclpy: discovery limited to this host, and the legacy variable
# (which would override the range) removed.
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.pop('ROS_LOCALHOST_ONLY', None)

# ament_index looks for the ROS wheels' resources under the interpreter's prefix; ./dev sets
# this too, but pytest may be started directly.
_ament_prefixes = [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
if sys.prefix not in _ament_prefixes:
    os.environ['AMENT_PREFIX_PATH'] = os.pathsep.join([*_ament_prefixes, sys.prefix])

# Domain IDs 0..101 keep Fast DDS's ports below Linux's ephemeral port range. ROS's default
# (0) and the caller's ROS_DOMAIN_ID are left to processes that did not ask for one.
# CYLINDER_HYDRO_TEST_DOMAINS=LOW-HIGH confines the tests to those domains instead (a
# machine shared with other test runs).
_DOMAIN_RANGE = os.environ.get('CYLINDER_HYDRO_TEST_DOMAINS')
_LOW, _HIGH = map(int, _DOMAIN_RANGE.split('-')) if _DOMAIN_RANGE else (0, 101)
_RESERVED_DOMAINS = {0, int(os.environ.get('ROS_DOMAIN_ID', '0'))}
# Start at a pid-dependent offset so that concurrent pytest runs rarely share a domain.
_free_domains = (
    domain
    for domain in (_LOW + (os.getpid() + step) % (_HIGH - _LOW + 1) for step in itertools.count())
    if domain not in _RESERVED_DOMAINS
)


@pytest.fixture
def ros_domain_id(monkeypatch):
    """Give the test a ROS_DOMAIN_ID of its own, set in os.environ for it and its children.

    Returns
    -------
    int
        The domain ID, in 1..101 (or CYLINDER_HYDRO_TEST_DOMAINS) and different from the
        caller's ROS_DOMAIN_ID.
    """
    domain = next(_free_domains)
    monkeypatch.setenv('ROS_DOMAIN_ID', str(domain))
    return domain


@pytest.fixture
def context(ros_domain_id):
    """Yield an rclpy context on the test's own domain, shut down afterwards."""
    import rclpy  # here, so that the numerical tests do not need ROS

    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=ros_domain_id)
    yield ctx
    rclpy.try_shutdown(context=ctx)
