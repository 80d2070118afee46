"""`replay`: publish a bag's recorded messages onto their topics, for a running node.

What is published:

- a recording of ``wave_load_node`` (a bag holding its parameter record,
  `PARAMETERS_METADATA_NAME`) replays the node's inputs only, ``wave_elevation`` and
  ``current_speed``: its outputs would otherwise reach the subscribers twice, from the
  bag and from the node under test;
- any other bag replays every channel with messages that can be published here;
- ``topics`` chooses the channels explicitly.

Service-event channels and channels whose type has no importable message class are
skipped, each with its `ChannelInfo.skip_reason`. Messages are sent as recorded, as raw
CDR bytes (no re-serialisation), with the QoS recorded for the channel (reliability,
durability, keep-all history; or keep-last, depth at least 10).

Timing. With ``rate`` the messages keep their recorded log-time spacing divided by
``rate``. With ``as_fast_as_consumed``, each elevation sample waits for the node's answer
before the next message goes out: its ``wave_force/first_order`` wrench, or, for a sample
with no wrench (the estimate not ready yet, an estimator failure), its ``diagnostics``
status whose value ``first_order`` is ``withheld``. A bag without an elevation topic has
nothing to wait for, and is then published without pauses.

Clock. With ``clock``, a rosgraph_msgs/Clock message with a message's log time goes out on
``/clock`` before it whenever that time has advanced, as ``ros2 bag play --clock-topics-all``
does (and ``--clock`` at each message, not at a fixed rate): a node with
``use_sim_time`` then runs on the recording's time axis, and stamps its outputs with the
recorded sample times. DDS does not order messages across topics, so the message follows
its clock after a pause of `CLOCK_LEAD` s (on loopback, many times a delivery), lest a
subscriber take a sample before the clock of its time. A recorded ``/clock`` channel is
not replayed then.

Determinism. When a node's inputs are replayed, a ``current_speed`` message is sent
only once the node has answered every elevation sample sent before it (its wrenches
heard): the node is then idle, with no sample waiting. ``wave_load_node`` takes
``current_speed`` before ``wave_elevation`` when both are waiting (it creates that
subscription first), so the current applies from the sample after it, as recorded.
What remains is that the current reaches the node's reader no later than the sample
sent right after it; the two go from one participant to one participant, whose
transport delivers them in the order sent. (``Publisher.wait_for_all_acked`` would make
that explicit, but across processes on Jazzy's Fast DDS it waits for the writer's
heartbeat, seconds, and can overrun its timeout.) The estimator's outputs depend on
the samples only (``build_delay``), so the node gives the recorded outputs at any rate
it can follow; when it falls behind (waiting for a model), a replay at a rate waits
while `MAX_AHEAD` samples are unanswered, rather than fill the node's elevation
queue. A node that answers no more ends the replay with `ReplayError`.

All messages to be sent are read before the first is published, so a damaged bag
raises `BagError` before anything reaches a topic.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import PurePosixPath
from typing import Any

import rclpy
import yaml
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from cylinder_hydro.recording.definitions import message_class
from cylinder_hydro.recording.reader import Bag, BagError, BagMessage, ChannelInfo
from cylinder_hydro.recording.writer import PARAMETERS_METADATA_NAME
from cylinder_hydro.topics import CLOCK, CURRENT, DIAGNOSTICS, ELEVATION, FIRST_ORDER

NODE_INPUTS = (ELEVATION, CURRENT)
"""Names (last component) of wave_load_node's input topics."""

_MIN_DEPTH = 10
MAX_AHEAD = 50
"""Elevation samples a replay at a rate may have sent beyond the node's answers, well
within any keep-last depth of 100, so that a node waiting (e.g. for a model) delays the
replay instead of losing samples."""
_SETTLE_S = 0.25  # after matching: the other side's matching completes too
CLOCK_LEAD = 0.002  # s between a /clock message and the message it precedes


class ReplayError(RuntimeError):
    """The replay could not go on: nobody subscribed, or the node did not answer."""


@dataclass(frozen=True)
class ReplayResult:
    """What a replay did.

    Attributes
    ----------
    published : dict of str to int
        Messages published per topic.
    skipped : tuple of ChannelInfo
        Channels that could not be replayed (see `ChannelInfo.skip_reason`).
    not_selected : tuple of str
        Replayable topics with messages that were left out (a node recording's outputs,
        or topics outside ``topics``).
    consumed : int or None
        Samples the node answered while replaying its inputs (wrenches, and
        ``diagnostics`` for samples without one); None when no elevation topic was
        replayed.
    wall_time : float
        Wall time of the publishing (s), connection excluded.
    """

    published: dict[str, int]
    skipped: tuple[ChannelInfo, ...]
    not_selected: tuple[str, ...]
    consumed: int | None
    wall_time: float


def _policy(value: Any, enum: type, names: dict[int, Any], default: Any) -> Any:
    """Return a QoS policy from a recorded name (metadata version 9) or rmw enum value."""
    if isinstance(value, str):
        try:
            policy = enum[value.upper()]
        except KeyError:
            return default
    elif isinstance(value, int) and not isinstance(value, bool):
        policy = names.get(value, default)
    else:
        return default
    return default if policy.name in ("SYSTEM_DEFAULT", "UNKNOWN") else policy


def qos_from_metadata(offered: str | None) -> QoSProfile:
    """Return the QoS to publish a recorded channel with.

    Parameters
    ----------
    offered : str or None
        The channel's ``offered_qos_profiles`` metadata: a YAML list of profiles, policies
        as names (rosbag2 metadata version 9) or as rmw enum values (older versions).

    Returns
    -------
    rclpy.qos.QoSProfile
        The first profile's history (keep-all, or keep-last of the recorded depth, at
        least 10), reliability and durability; keep-last, reliable and volatile where the
        recording has none, or "system_default" / "unknown".
    """
    profile: dict[str, Any] = {}
    try:
        profiles = yaml.safe_load(offered) if offered else None
        if isinstance(profiles, list) and profiles and isinstance(profiles[0], dict):
            profile = profiles[0]
    except yaml.YAMLError:
        pass
    reliability = _policy(
        profile.get("reliability"), ReliabilityPolicy,
        {1: ReliabilityPolicy.RELIABLE, 2: ReliabilityPolicy.BEST_EFFORT},
        ReliabilityPolicy.RELIABLE,
    )
    durability = _policy(
        profile.get("durability"), DurabilityPolicy,
        {1: DurabilityPolicy.TRANSIENT_LOCAL, 2: DurabilityPolicy.VOLATILE},
        DurabilityPolicy.VOLATILE,
    )
    depth = profile.get("depth")
    depth = depth if isinstance(depth, int) and not isinstance(depth, bool) else 0
    keep_all = profile.get("history") in ("keep_all", 2)  # metadata v9 name, rmw enum value
    return QoSProfile(
        history=HistoryPolicy.KEEP_ALL if keep_all else HistoryPolicy.KEEP_LAST,
        depth=max(depth, _MIN_DEPTH),
        reliability=reliability,
        durability=durability,
    )


def is_node_recording(bag: Bag) -> bool:
    """Whether the bag is a recording of wave_load_node (it holds the node's parameters)."""
    return PARAMETERS_METADATA_NAME in bag.metadata


def _name(topic: str) -> str:
    return PurePosixPath(topic).name


def select_channels(
    bag: Bag, topics: Iterable[str] | None = None
) -> tuple[list[ChannelInfo], tuple[str, ...]]:
    """Return the channels a replay publishes, and the replayable topics it leaves out.

    Parameters
    ----------
    bag : Bag
        The open bag.
    topics : iterable of str, optional
        Replay exactly these topics (each must be in the bag and replayable); by default
        a node recording's inputs, or every replayable channel of another bag.

    Returns
    -------
    (list of ChannelInfo, tuple of str)
        Channels to publish, with at least one message each, in the bag's topic order;
        replayable topics with messages not published.

    Raises
    ------
    BagError
        If a requested topic is not in the bag or cannot be replayed.
    """
    replayable = [c for c in bag.channels if c.skip_reason is None and c.message_count > 0]
    if topics is not None:
        wanted = list(dict.fromkeys(topics))
        known = {c.topic: c for c in bag.channels}
        for topic in wanted:
            if topic not in known:
                raise BagError(f"{bag.path}: no topic {topic} in the bag")
            if known[topic].skip_reason is not None:
                raise BagError(f"{bag.path}: {topic} cannot be replayed: "
                               f"{known[topic].skip_reason}")
        chosen = [c for c in replayable if c.topic in wanted]
    elif is_node_recording(bag):
        chosen = [c for c in replayable if _name(c.topic) in NODE_INPUTS]
    else:
        chosen = replayable
    names = {c.topic for c in chosen}
    return chosen, tuple(c.topic for c in replayable if c.topic not in names)


def _beside(elevation_topic: str, name: str) -> str:
    """Return the node's topic ``name`` beside its elevation topic (same namespace)."""
    parent = str(PurePosixPath(elevation_topic).parent)
    return f"{parent.rstrip('/')}/{name}"


def withheld(msg: DiagnosticArray) -> bool:
    """Whether a node's status answers a sample for which it published no wrench."""
    return any(kv.key == "first_order" and kv.value == "withheld"
               for status in msg.status for kv in status.values)


def replay(
    bag: Bag,
    context: Any,
    *,
    rate: float = 1.0,
    as_fast_as_consumed: bool = False,
    clock: bool = False,
    topics: Iterable[str] | None = None,
    connect_timeout: float = 10.0,
    consume_timeout: float = 30.0,
    log: Callable[[str], None] | None = None,
) -> ReplayResult:
    """Publish a bag's messages; see the module docstring for what, how fast, and why.

    Parameters
    ----------
    bag : Bag
        The open bag (`open_bag`); a truncated one is replayed as far as it is whole.
    context : rclpy.context.Context
        An initialised context; the replay makes its own node and executor in it.
    rate : float
        Speed-up of the recorded timing, > 0 (2 = twice as fast). Ignored with
        ``as_fast_as_consumed``.
    as_fast_as_consumed : bool
        Send each elevation sample once the node's answer to the previous one is heard,
        and the other messages without pauses.
    clock : bool
        Publish the log times on ``/clock`` (module docstring, Clock).
    topics : iterable of str, optional
        Topics to replay; see `select_channels`.
    connect_timeout : float
        Time (s) to wait for subscribers (and, for a node's inputs, for the node's wrench
        publisher) before the first message.
    consume_timeout : float
        Time (s) to wait for each wrench in ``as_fast_as_consumed`` mode.
    log : callable, optional
        Called with each line of notice (skipped channels, ...); stderr by default.

    Returns
    -------
    ReplayResult
        Counts per topic, skipped channels, wrenches heard, wall time.

    Raises
    ------
    BagError
        If the bag's messages cannot be read, or a requested topic cannot be replayed.
    ReplayError
        If no subscriber appears, or the node does not answer a sample in time.
    ValueError
        If ``rate`` is not > 0.
    """
    if not (rate > 0.0):
        raise ValueError(f"rate must be > 0, got {rate}")
    say = log if log is not None else (lambda line: print(line, file=sys.stderr))
    channels, not_selected = select_channels(bag, topics)
    if clock and any(c.topic == CLOCK for c in channels):
        channels = [c for c in channels if c.topic != CLOCK]
        not_selected = (*not_selected, CLOCK)
    # Read before saying anything: a damaged bag gives its one error line only.
    messages: list[BagMessage] = list(bag.messages([c.topic for c in channels]))
    for channel in bag.skipped_channels:
        say(f"replay: skipping {channel.topic}: {channel.skip_reason}")
    for topic in not_selected:
        reason = ": published from the log times (--clock)" if topic == CLOCK and clock \
            else ": an output of wave_load_node" if topics is None else ""
        say(f"replay: not replaying {topic}{reason}")
    if not channels:
        raise BagError(f"{bag.path}: no channel with messages that can be replayed")
    if as_fast_as_consumed and not any(_name(c.topic) == ELEVATION for c in channels):
        say("replay: no wave_elevation topic, nothing to wait for: publishing without pauses")

    node = rclpy.create_node("bag_replay", context=context, start_parameter_services=False)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    try:
        publishers = {
            c.topic: node.create_publisher(
                message_class(c.type_name), c.topic,
                qos_from_metadata(c.metadata.get("offered_qos_profiles")),
            )
            for c in channels
        }
        clock_publisher = None
        if clock:
            from cylinder_hydro.ros.interface import CLOCK_QOS

            clock_publisher = node.create_publisher(Clock, CLOCK, CLOCK_QOS)
        elevation = next((c.topic for c in channels if _name(c.topic) == ELEVATION), None)
        heard: list[Any] = []
        subscription = None
        if elevation is not None:
            answers = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
            subscription = node.create_subscription(
                WrenchStamped, _beside(elevation, FIRST_ORDER), heard.append, answers)
            node.create_subscription(
                DiagnosticArray, _beside(elevation, DIAGNOSTICS),
                lambda msg: heard.append(msg) if withheld(msg) else None, answers)
        _connect(executor, publishers, subscription, elevation, connect_timeout, say)

        published = dict.fromkeys(publishers, 0)
        start = time.monotonic()
        t0 = messages[0].log_time_ns
        samples = 0
        clock_ns = -1

        def answered(n: int) -> None:
            """Spin until the node has answered n samples; ReplayError after the timeout."""
            _spin_until(executor, lambda: len(heard) >= n, consume_timeout,
                        lambda: f"{_beside(elevation, FIRST_ORDER)}: {len(heard)} answers "
                        f"for {n} elevation samples after {consume_timeout} s")

        for message in messages:
            if not as_fast_as_consumed:
                due = start + (message.log_time_ns - t0) * 1e-9 / rate
                while (wait := due - time.monotonic()) > 0.0:
                    executor.spin_once(timeout_sec=min(wait, 0.05))
            if elevation is not None:
                if message.topic != elevation:
                    answered(samples)  # a barrier: the node has stepped every sample so far
                elif not as_fast_as_consumed:
                    answered(samples + 1 - MAX_AHEAD)  # never more unanswered than that
            if clock_publisher is not None and message.log_time_ns > clock_ns:
                clock_ns = message.log_time_ns
                clock_publisher.publish(Clock(clock=Time(
                    sec=clock_ns // 10**9, nanosec=clock_ns % 10**9)))
                time.sleep(CLOCK_LEAD)
            publishers[message.topic].publish(message.data)
            published[message.topic] += 1
            if message.topic == elevation:
                samples += 1
                if as_fast_as_consumed:
                    answered(samples)
        wall = time.monotonic() - start
        if elevation is not None:
            answered(samples)  # the node's last wrenches are still on their way
        return ReplayResult(
            published=published,
            skipped=bag.skipped_channels,
            not_selected=not_selected,
            consumed=None if elevation is None else len(heard),
            wall_time=wall,
        )
    finally:
        executor.remove_node(node)
        executor.shutdown()
        node.destroy_node()


def _spin_until(executor: Any, condition: Callable[[], bool], timeout: float,
                message: Callable[[], str]) -> None:
    """Spin the executor until the condition holds; ReplayError(message()) at timeout (s)."""
    end = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > end:
            raise ReplayError(message())
        executor.spin_once(timeout_sec=0.02)


def _connect(executor: Any, publishers: dict[str, Any], subscription: Any,
             elevation: str | None, timeout: float, say: Callable[[str], None]) -> None:
    """Wait until the replay's topics have subscribers (see `replay`)."""
    if elevation is not None:
        # A node's inputs: every input matched, and the node's wrench publisher too.
        _spin_until(
            executor,
            lambda: all(p.get_subscription_count() >= 1 for p in publishers.values())
            and subscription.get_publisher_count() >= 1,
            timeout,
            lambda: f"no wave_load_node on {', '.join(publishers)} within {timeout} s "
            "(subscribed to the inputs and publishing the wrench)",
        )
    else:
        end = time.monotonic() + timeout
        while not any(p.get_subscription_count() >= 1 for p in publishers.values()):
            if time.monotonic() > end:
                say(f"replay: no subscriber on {', '.join(publishers)} after {timeout} s: "
                    "publishing anyway")
                return
            executor.spin_once(timeout_sec=0.02)
    end = time.monotonic() + _SETTLE_S
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.02)


def main(args: Any) -> int:
    """Run ``cylinder-hydro replay`` in a context of its own; return the exit status.

    Parameters
    ----------
    args : argparse.Namespace
        ``file``, ``rate`` (> 0) or ``as_fast_as_consumed``, ``clock``, ``topic`` (list
        or None),
        ``domain_id`` (or None for ROS_DOMAIN_ID), ``allow_truncated``, ``wait`` (s),
        ``timeout`` (s).

    Returns
    -------
    int
        0 after the replay; 1 if no subscriber appeared or the node stopped answering;
        2 if the bag cannot be read, is truncated (without ``--allow-truncated``) or has
        nothing to replay; 130 on SIGINT. Errors are one line on stderr.
    """
    from rclpy.executors import ExternalShutdownException

    from cylinder_hydro.recording.reader import open_bag

    def error(status: int, text: str) -> int:
        print(f"cylinder-hydro replay: error: {text}", file=sys.stderr)
        return status

    try:
        bag = open_bag(args.file)
    except BagError as e:
        return error(2, str(e))
    context = None
    try:
        if bag.truncated and not args.allow_truncated:
            return error(2, f"{bag.truncation}; --allow-truncated replays what is there")
        context = rclpy.Context()
        rclpy.init(context=context, domain_id=args.domain_id)
        result = replay(
            bag, context, rate=args.rate, as_fast_as_consumed=args.as_fast_as_consumed,
            clock=args.clock, topics=args.topic, connect_timeout=args.wait,
            consume_timeout=args.timeout,
        )
    except BagError as e:
        return error(2, str(e))
    except ReplayError as e:
        return error(1, str(e))
    except (KeyboardInterrupt, ExternalShutdownException):
        return error(130, "interrupted")
    finally:
        bag.close()
        if context is not None:
            rclpy.try_shutdown(context=context)
    for topic, count in result.published.items():
        print(f"published {count} messages on {topic}")
    if result.consumed is not None:
        print(f"heard the node's answers to {result.consumed} elevation samples")
    print(f"wall time {result.wall_time:.3f} s")
    return 0
