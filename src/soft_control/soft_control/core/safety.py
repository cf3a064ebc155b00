"""Safety supervisor of the controller: what it does when the state stream stops, returns or lies.

Pure logic with explicit times (no clock): the node passes its own clock readings [s] (the ROS
clock, so ``use_sim_time`` and replays at ``--rate 2`` behave). The modes:

``waiting``  no valid state yet: zero pressure, no fault.
``ok``       the last valid state is at most ``state_timeout`` old: the law's command is applied.
``gap``      short gap (no valid state for more than ``state_timeout``, at most ``latch_after``):
             zero pressure at once, adaptation paused, no fault latched. When a valid state
             returns the controller resumes (``SafetyStatus.recovered`` is the gap length [s]; the
             node re-blends its reference from the measured state).
``fault``    long gap (more than ``latch_after``), a failed law or a non-finite command: zero
             pressure, latched until :meth:`SafetyMonitor.reset` *and* a fresh valid state.

A non-finite state sample (NaN/inf) is dropped and counted (``SafetyMonitor.dropped``): it is a
missing sample, so a stream of them ends in a gap, then a fault, like a silent sensor.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

WAITING, OK, GAP, FAULT = "waiting", "ok", "gap", "fault"


@dataclass(frozen=True)
class SafetyStatus:
    """ok: the command may be applied. mode: waiting | ok | gap | fault.

    fault: latched reason ('' unless mode is fault). message: one line for logs and diagnostics.
    gap: age of the last valid state [s]. recovered: length of the gap that just ended [s], else 0.
    """

    ok: bool
    fault: str
    mode: str = OK
    message: str = ""
    gap: float = 0.0
    recovered: float = 0.0


class SafetyMonitor:
    """Watches the state stream (modes in the module docstring).

    Args:
        n_u: number of bellows of the safe command.
        state_timeout: maximum age of the last valid state before zero pressure [s] (default 0.1).
        latch_after: a gap longer than this latches a fault [s] (default 1.0, > state_timeout).
    """

    def __init__(self, n_u: int, state_timeout: float = 0.1, latch_after: float = 1.0) -> None:
        if not state_timeout > 0.0:
            raise ValueError(f"state_timeout: got {state_timeout}, expected a number > 0 [s]")
        if not latch_after > state_timeout:
            raise ValueError(f"latch_after: got {latch_after}, expected > state_timeout {state_timeout} [s]")
        self.state_timeout = float(state_timeout)
        self.latch_after = float(latch_after)
        self.safe_command = np.zeros(n_u)
        self.fault = ""
        self.last_state_time: float | None = None
        self.dropped = 0  # non-finite state samples dropped
        self.gaps = 0  # short gaps so far
        self._in_gap = False
        self._gap_len = 0.0

    def on_state(self, t: float, q: np.ndarray, qd: np.ndarray) -> bool:
        """Record a state received at t [s]; a non-finite one is dropped (counted). Returns validity."""
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(qd))):
            self.dropped += 1
            return False
        if self._in_gap and self._gap_len == 0.0 and self.last_state_time is not None:
            self._gap_len = float(t) - self.last_state_time  # the first state after the gap ends it
        self.last_state_time = float(t)
        return True

    def trip(self, reason: str) -> None:
        """Latch a fault (the first reason is kept)."""
        if not self.fault:
            self.fault = reason

    def check(self, now: float) -> SafetyStatus:
        """Status at time ``now`` [s] (see the modes)."""
        if self.fault:
            return SafetyStatus(False, self.fault, FAULT, f"FAULT (zero pressure until reset): {self.fault}")
        if self.last_state_time is None:
            return SafetyStatus(False, "", WAITING, "waiting for a valid state")
        age = now - self.last_state_time
        if age > self.latch_after:
            self.trip(f"state lost: no valid state for {age:.3f} s > latch_after {self.latch_after:.3f} s")
            self._in_gap = False
            return SafetyStatus(False, self.fault, FAULT, f"FAULT (zero pressure until reset): {self.fault}",
                                age)
        if age > self.state_timeout:
            if not self._in_gap:
                self._in_gap, self._gap_len = True, 0.0
                self.gaps += 1
            msg = f"state gap: no valid state for {age:.3f} s > {self.state_timeout:.3f} s: zero pressure"
            return SafetyStatus(False, "", GAP, msg, age)
        if self._in_gap:
            self._in_gap = False
            gap = self._gap_len
            return SafetyStatus(True, "", OK, f"state back after a {gap:.3f} s gap: control resumed", age,
                                gap)
        return SafetyStatus(True, "", OK, "", age)

    def reset(self) -> None:
        """Clear the latched fault; the controller stays safe until a new valid state arrives."""
        self.fault = ""
        self.last_state_time = None
        self._in_gap = False

    def filter(self, status: SafetyStatus, u: np.ndarray | None) -> np.ndarray:
        """The command to send: u when ok and finite, else the safe command (latching non-finite u)."""
        if not status.ok or u is None:
            return self.safe_command.copy()
        if not np.all(np.isfinite(u)):
            self.trip("non-finite pressure command")
            return self.safe_command.copy()
        return u


class VelocityEstimator:
    """qdot from positions when the state carries none: backward difference plus a first-order low-pass.

    Args:
        cutoff_hz: low-pass cut-off [Hz].
    """

    def __init__(self, cutoff_hz: float = 20.0) -> None:
        self.tau = 1.0 / (2.0 * np.pi * cutoff_hz)
        self._t: float | None = None
        self._q: np.ndarray | None = None
        self.qd: np.ndarray | None = None

    def reset(self) -> None:
        """Forget the history."""
        self._t, self._q, self.qd = None, None, None

    def update(self, t: float, q: np.ndarray) -> np.ndarray:
        """Filtered rate (nq,) after a position sample at t [s] (zero on the first sample)."""
        q = np.asarray(q, dtype=float)
        if self._q is None or self._t is None or t <= self._t:
            if self._q is None:
                self.qd = np.zeros_like(q)
            self._t, self._q = t, q.copy()
            return self.qd.copy()  # type: ignore[union-attr]
        dt = t - self._t
        raw = (q - self._q) / dt
        a = dt / (self.tau + dt)
        self.qd = self.qd + a * (raw - self.qd)  # type: ignore[operator]
        self._t, self._q = t, q.copy()
        return self.qd.copy()
