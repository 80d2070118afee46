"""Run one node until SIGINT or SIGTERM, finishing the callback in hand, for every executable."""

from __future__ import annotations

import argparse
import signal
import sys
import threading
from collections.abc import Callable

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from rclpy.utilities import remove_ros_args

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
"""The signals that stop a node cleanly."""

# How long (s) the executor waits for work before it looks at the stop flag again: the
# longest a stop takes on an idle node.
_POLL_S = 0.1


class UsageError(ValueError):
    """A start-up error in what the user asked for (e.g. a record path): exit status 2."""


def run(name: str, make_node: Callable[[], Node], parser: argparse.ArgumentParser,
        argv: list[str] | None) -> int:
    """Parse ``--help`` without ROS, then spin ``make_node()`` until SIGINT or SIGTERM.

    rclpy's own signal handlers are not installed: they shut the context down at once, so
    a callback interrupted half-way could no longer publish what it had computed. Here a
    signal only sets a flag; the callback in hand runs to its end (its outputs published
    and recorded), no further one starts, and the node is destroyed (which closes its
    recording) before rclpy shuts down.

    Parameters
    ----------
    name : str
        Executable name, for messages.
    make_node : callable
        Builds the node once rclpy is initialised.
    parser : argparse.ArgumentParser
        Parses the non-ROS arguments (``--help``).
    argv : list of str or None
        Arguments without the program name, ROS arguments included; ``sys.argv[1:]``
        when None.

    Returns
    -------
    int
        0 after a clean shutdown, 1 if the node could not start (bad parameters), 2 for a
        `UsageError` at start-up (one line on stderr for both).
    """
    argv = sys.argv[1:] if argv is None else list(argv)
    parser.parse_args(remove_ros_args([name, *argv])[1:])
    stop = threading.Event()
    previous = {s: signal.signal(s, lambda *_: stop.set()) for s in STOP_SIGNALS}
    rclpy.init(args=[name, *argv], signal_handler_options=SignalHandlerOptions.NO)
    node = None
    try:
        node = make_node()
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        while not stop.is_set():
            executor.spin_once(timeout_sec=_POLL_S)
    except ExternalShutdownException:
        pass
    except UsageError as error:
        print(f"{name}: error: {error}", file=sys.stderr)
        return 2
    except (ValueError, ParameterException) as error:
        print(f"{name}: error: {error}", file=sys.stderr)
        return 1
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
        for s, handler in previous.items():
            signal.signal(s, handler)
    return 0
