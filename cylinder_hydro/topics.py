"""Topic names of ``wave_load_node`` and ``wave_source``, ROS-free.

Names without a leading slash are relative to the node's namespace. The nodes, the
recording's offline check and replay, the demo and the soak all take them from here;
their QoS profiles are in :mod:`cylinder_hydro.ros.interface`.
"""

ELEVATION = "wave_elevation"
"""Input: the incident-wave elevation at the body (std_msgs/Float64, m), one per BEM step."""
CURRENT = "current_speed"
"""Input: the current speed along the waves (std_msgs/Float64, m/s)."""
FIRST_ORDER = "wave_force/first_order"
"""Output: the first-order wave force (geometry_msgs/WrenchStamped, N)."""
DRIFT = "wave_force/drift"
"""Output: the mean second-order force (geometry_msgs/WrenchStamped, N)."""
DIAGNOSTICS = "diagnostics"
"""Output: the node's status (diagnostic_msgs/DiagnosticArray)."""
POSE = "motion/pose"
"""Output of a free body: sway and heave (geometry_msgs/PoseStamped, m)."""
TWIST = "motion/twist"
"""Output of a free body: their rates (geometry_msgs/TwistStamped, m/s)."""
CLOCK = "/clock"
"""The time of each sample (rosgraph_msgs/Clock), absolute."""
LOST_SUFFIX = "lost"
"""Recording only: ``<elevation topic>/lost`` (std_msgs/UInt64) counts the samples lost
before the next one."""
