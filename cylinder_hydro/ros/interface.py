"""What the two nodes share: the QoS of their topics and how parameters are declared.

The topic names are in :mod:`cylinder_hydro.topics`, the parameters (defaults, ranges,
units) in :mod:`cylinder_hydro.parameters`; both are ROS-free.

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
from rclpy.parameter import Parameter
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

from cylinder_hydro.parameters import ParameterSpec

ELEVATION_QOS = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE)
CURRENT_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE)
OUTPUT_QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
SUBSCRIBER_QOS = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE)
"""What a subscriber to the node's outputs should use (reliable, keep-all)."""
CLOCK_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE)


def declare_parameters(node: Node, table: dict[str, ParameterSpec]) -> None:
    """Declare the parameters of a table (:mod:`cylinder_hydro.parameters`) on a node.

    Floats and integers are declared with their range, which rclpy then enforces; an
    array without a default is declared by type, unset.
    """
    for name, spec in table.items():
        descriptor = ParameterDescriptor(name=name, description=spec.text,
                                         read_only=spec.read_only)
        if spec.kind is float:
            descriptor.type = ParameterType.PARAMETER_DOUBLE
            descriptor.floating_point_range = [
                FloatingPointRange(from_value=spec.low, to_value=spec.high, step=0.0)]
        elif spec.kind is int:
            descriptor.type = ParameterType.PARAMETER_INTEGER
            descriptor.integer_range = [
                IntegerRange(from_value=spec.low, to_value=spec.high, step=1)]
        elif spec.kind is str:
            descriptor.type = ParameterType.PARAMETER_STRING
        else:
            descriptor.type = ParameterType.PARAMETER_DOUBLE_ARRAY
        if spec.default is None:
            node.declare_parameter(name, Parameter.Type.DOUBLE_ARRAY, descriptor)
        else:
            node.declare_parameter(name, spec.kind(spec.default), descriptor)


def parameter_help(table: dict[str, ParameterSpec]) -> str:
    """Return text listing a table's parameters, defaults, ranges and units, for ``--help``."""
    lines = ["parameters (--ros-args -p name:=value or --params-file FILE):"]
    for name, spec in table.items():
        if spec.kind in (float, int):
            unit = f" {spec.unit}" if spec.unit else ""
            lines.append(f"  {name} = {spec.default}  [{spec.low}, {spec.high}]{unit}  "
                         f"{spec.description}")
        elif spec.kind is str:
            lines.append(f"  {name} = {spec.default!r}  {spec.description}")
        else:
            lines.append(f"  {name} = unset  [float, ...]  {spec.description}")
    return "\n".join(lines)
