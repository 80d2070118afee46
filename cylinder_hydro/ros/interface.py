"""What the two nodes share: the QoS of their topics and how parameters are declared.

- ``wave_elevation`` (`ELEVATION_QOS`): reliable, keep-all. Each sample is a BEM step, so
  the subscription keeps every sample that has not been stepped yet, up to Fast DDS's
  default resource limit of 5,000 samples (so memory stays bounded); beyond it,
  the reader stops acknowledging and a keep-all publisher waits (its ``publish`` blocks)
  until the node has caught up. A keep-last publisher instead overwrites its oldest
  unacknowledged samples, which the node then counts as lost (publication sequence
  gaps, docs/robustness.md).
- ``current_speed`` (`CURRENT_QOS`): reliable, the latest value only.
- outputs (`OUTPUT_QOS`): reliable, keep-last 1,000: a subscriber may fall up to 1,000
  messages per topic behind (50 s at 20 Hz) before it loses one, and a slow subscriber
  never stalls the node. A subscriber should be reliable with keep-all (or keep-last with
  the number of messages it may fall behind): rclpy's default depth of 10 loses messages
  as soon as its executor is briefly busy.
- ``/clock`` (`CLOCK_QOS`): the latest time, reliable (which best-effort clock
  subscriptions, such as rclpy's, also match), so that a source publishing it before
  each sample loses none.
"""

from __future__ import annotations

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
)
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

ELEVATION_QOS = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE)
CURRENT_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE)
OUTPUT_QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
SUBSCRIBER_QOS = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE)
"""What a subscriber to the node's outputs should use (reliable, keep-all)."""
CLOCK_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE)


def declare_parameters(node: Node, floats: dict, integers: dict, strings: dict,
                       read_only: set[str] = frozenset()) -> None:
    """Declare float, integer and string parameters with descriptions and ranges.

    Parameters
    ----------
    node : rclpy.node.Node
        The node.
    floats : dict
        name -> (default, low, high, description), with a FloatingPointRange.
    integers : dict
        name -> (default, low, high, description), with an IntegerRange.
    strings : dict
        name -> (default, description).
    read_only : set of str
        Names that cannot change after start-up.
    """
    for name, (default, low, high, text) in floats.items():
        node.declare_parameter(name, float(default), ParameterDescriptor(
            name=name, type=ParameterType.PARAMETER_DOUBLE, description=text,
            read_only=name in read_only,
            floating_point_range=[FloatingPointRange(from_value=low, to_value=high, step=0.0)],
        ))
    for name, (default, low, high, text) in integers.items():
        node.declare_parameter(name, int(default), ParameterDescriptor(
            name=name, type=ParameterType.PARAMETER_INTEGER, description=text,
            read_only=name in read_only,
            integer_range=[IntegerRange(from_value=low, to_value=high, step=1)],
        ))
    for name, (default, text) in strings.items():
        node.declare_parameter(name, str(default), ParameterDescriptor(
            name=name, type=ParameterType.PARAMETER_STRING, description=text,
            read_only=name in read_only,
        ))


def parameter_help(floats: dict, integers: dict, strings: dict) -> str:
    """Return text listing the parameters, their defaults and ranges, for ``--help``."""
    lines = ["parameters (--ros-args -p name:=value or --params-file FILE):"]
    for name, (default, low, high, text) in {**floats, **integers}.items():
        lines.append(f"  {name} = {default}  [{low}, {high}]  {text}")
    for name, (default, text) in strings.items():
        lines.append(f"  {name} = {default!r}  {text}")
    return "\n".join(lines)
