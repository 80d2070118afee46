"""The node's time base: the time of each elevation sample, for stamps and log times.

A stamp is the time of the data. ``std_msgs/Float64`` carries no time, so the node gives
sample n of its estimator a time when it receives it:

- with ``use_sim_time``, the ROS clock (/clock) at its receipt: a source that publishes
  /clock before each sample (``cylinder-hydro demo``, ``cylinder-hydro replay --clock``,
  ``ros2 bag play --clock-topics``) has every output stamped with that sample's clock;
- without it, t_0 + n ``time_step``, t_0 the ROS (wall) time at the receipt of sample 0:
  the model's own time axis (the estimator counts samples; a gap in the stream pauses
  it), so the stamps are exactly ``time_step`` apart however bunched the samples arrive
  in a run faster than real time.

An estimator rebuilt for new parameters starts again at sample 0, and so does its time
base (`restart`); without ``use_sim_time`` its new t_0 is the receipt of that sample, or
one time step after the last sample's time if that is later, so that the stamps never go
back in a run faster than real time.
"""

from __future__ import annotations

from collections import deque

_HISTORY = 4096  # sample times kept for outputs that belong to an earlier sample


class TimeBase:
    """Times (ns) of the estimator's samples; see the module docstring.

    Parameters
    ----------
    time_step : float
        Time between samples (s).
    sim_time : bool
        Take each sample's time from the clock at its receipt (``use_sim_time``);
        otherwise from the first sample's receipt plus n ``time_step``.
    """

    def __init__(self, time_step: float, sim_time: bool):
        self._last: int | None = None
        self.restart(time_step, sim_time)

    def restart(self, time_step: float, sim_time: bool) -> None:
        """Make the next sample received sample 0, ``time_step`` (s) apart from the next."""
        self.time_step_ns = round(time_step * 1e9)
        self.sim_time = bool(sim_time)
        self.count = 0
        self._t0: int | None = None
        self._times: deque[int] = deque(maxlen=_HISTORY)

    def receive(self, now_ns: int) -> int:
        """Register the next sample, received at clock time ``now_ns``; return its time (ns)."""
        if self._t0 is None:
            self._t0 = now_ns if self._last is None else max(now_ns,
                                                             self._last + self.time_step_ns)
        t = now_ns if self.sim_time else self._t0 + self.count * self.time_step_ns
        self._times.append(t)
        self.count += 1
        self._last = t
        return t

    def unreceive(self) -> None:
        """Take back the last sample registered (the estimator did not step it)."""
        if self.count:
            self._times.pop()
            self.count -= 1
            self._last = self._times[-1] if self._times else None
            if not self.count:
                self._t0 = None

    def next_ns(self, now_ns: int) -> int:
        """Return the time (ns) of the sample to come, for an input that applies to it.

        Before the first sample, the clock time ``now_ns``.
        """
        if self.sim_time:
            return now_ns
        if self._t0 is None:
            return now_ns if self._last is None else max(now_ns, self._last + self.time_step_ns)
        return self._t0 + self.count * self.time_step_ns

    def time_ns(self, index: int) -> int:
        """Return the time (ns) of sample ``index`` (0-based, received already).

        Raises
        ------
        IndexError
            If the sample has not been received, or is older than the history kept.
        """
        age = self.count - 1 - index
        if not 0 <= age < len(self._times):
            raise IndexError(f"sample {index} is not among the {len(self._times)} kept")
        return self._times[-1 - age]
