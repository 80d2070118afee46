"""`recover_bag`: rewrite a cut recording (a killed writer's) as a complete MCAP file.

What ``mcap recover`` does, in rosbag2's layout: every complete message of the source
(what `reader.open_bag` reads of a file without a summary: the records before the first
incomplete one) is written again, in file order, with its topic, times and bytes, to a new
file with a summary, chunk and message indexes, statistics and the ``rosbag2`` metadata
record (and ``metadata.yaml`` when the target is a bag directory). Schemas and channel
metadata (QoS, type hash) are copied as recorded; so are the metadata records, the last
of each name (the node's parameters among them). A complete source is copied the same way.
"""

from __future__ import annotations

import os
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cylinder_hydro.recording.reader import BagError, open_bag
from cylinder_hydro.recording.writer import BagWriter

# Written by BagWriter.close for the new file itself.
_ROSBAG2_RECORD = "rosbag2"


@dataclass(frozen=True)
class RecoverResult:
    """What `recover_bag` wrote.

    Attributes
    ----------
    messages : int
        Messages written.
    topics : int
        Channels written.
    truncation : str or None
        The source's truncation (`Bag.truncation`), None if it was complete.
    target : Path
        The MCAP file written.
    """

    messages: int
    topics: int
    truncation: str | None
    target: Path


def recover_bag(source: str | os.PathLike[str], target: str | os.PathLike[str]) -> RecoverResult:
    """Copy every complete message of a (cut) bag into a new, complete one.

    Parameters
    ----------
    source : str or Path
        A ``.mcap`` file or rosbag2 bag directory, complete or cut short.
    target : str or Path
        ``*.mcap`` for a single file, anything else for a bag directory (`BagWriter`);
        must not exist.

    Returns
    -------
    RecoverResult

    Raises
    ------
    BagError
        If the source is missing, not MCAP, or damaged before its end.
    OSError
        If the target exists or cannot be written.
    """
    with open_bag(source) as bag:
        writer = BagWriter(target, flush_interval_s=None)
        with writer:
            for channel in bag.channels:
                writer.add_recorded_topic(channel.topic, channel.type_name,
                                          channel.schema_encoding, channel.definition,
                                          channel.metadata)
            for name, data in bag.metadata.items():
                if name != _ROSBAG2_RECORD:
                    writer.write_metadata(name, data)
            for message in bag.messages():
                writer.write_serialized(message.topic, message.data, message.log_time_ns,
                                        message.publish_time_ns)
        return RecoverResult(writer.message_count, len(bag.channels), bag.truncation,
                             writer.mcap_path)


def main(args: Any) -> int:
    """Run ``cylinder-hydro recover``: one line on what was written, or one error line.

    Parameters
    ----------
    args : argparse.Namespace
        ``source`` (the cut bag) and ``target`` (the new file or bag directory).

    Returns
    -------
    int
        0 when the target was written; 2 when the source cannot be read or the target
        cannot be written (one line on stderr).
    """
    try:
        result = recover_bag(args.source, args.target)
    except BagError as error:
        print(f"cylinder-hydro recover: error: {error}", file=sys.stderr)
        return 2
    except OSError as error:
        print(f"cylinder-hydro recover: error: {args.target}: {error.strerror or error}",
              file=sys.stderr)
        return 2
    state = f"cut ({result.truncation})" if result.truncation else "complete"
    print(f"{result.messages} messages on {result.topics} topics from {args.source}, {state}, "
          f"written to {result.target}")
    return 0
