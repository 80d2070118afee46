"""`SequenceGaps`: lost samples of a stream, from the publication sequence numbers.

DDS numbers each publisher's samples 1, 2, 3, ...; rclpy hands them to a subscription
callback that takes the message info (``publication_sequence_number``). A number more
than one past the previous one means the samples between were published but never
delivered (a queue overflowed on the way). rclpy's message info does not name the
publisher, so the numbers are taken as one publisher's: a number at or below the previous
one is a new (or restarted) publisher, and counting goes on from it. A topic with several
publishers at once is reported by the same rule (`Gap.restarted`), not counted as lost.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Gap:
    """What arrived out of sequence before a sample.

    Attributes
    ----------
    lost : int
        Samples published but not received just before this one (0 for a restart).
    first, last : int
        The missing publication sequence numbers, first to last (``lost > 0``), or the
        previous and the new number (a restart).
    restarted : bool
        The number went back: a new or restarted publisher (or several publishers).
    """

    lost: int
    first: int
    last: int
    restarted: bool


class SequenceGaps:
    """Count the samples lost in a stream from their publication sequence numbers.

    Attributes
    ----------
    lost : int
        Samples lost so far.
    gaps : int
        Places where samples were lost.
    """

    def __init__(self) -> None:
        self._previous: int | None = None
        self.lost = 0
        self.gaps = 0

    def arrived(self, sequence: int | None) -> Gap | None:
        """Take the publication sequence number of a sample just received.

        Parameters
        ----------
        sequence : int or None
            Its ``publication_sequence_number``; None when the middleware gives none
            (nothing is checked then).

        Returns
        -------
        Gap or None
            The gap before this sample, or None when it follows the previous one (or is
            the first).
        """
        if sequence is None:
            return None
        previous, self._previous = self._previous, sequence
        if previous is None or sequence == previous + 1:
            return None
        if sequence <= previous:
            return Gap(0, previous, sequence, restarted=True)
        lost = sequence - previous - 1
        self.lost += lost
        self.gaps += 1
        return Gap(lost, previous + 1, sequence - 1, restarted=False)
