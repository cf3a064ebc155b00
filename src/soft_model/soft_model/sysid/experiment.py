"""One recorded experiment as arrays: the type the bag reader returns and every fit consumes.

``soft_model.bags.read_experiment`` fills every field of a contract bag; identification
and diagnosis use the pressures, the configuration and the tip, and make new experiments from
parts of one (:meth:`Experiment.window`, :func:`split_in_time`) or from simulations.

Units: times [s] from the bag's first message, pressures [Pa] gauge, q link by link
(eps [-], kappa_x, kappa_y [1/m]), tip [m] in soft_base.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np


@dataclass(frozen=True)
class Experiment:
    """A recorded (or simulated) experiment. Optional signals are None when absent.

    Attributes:
        name: label (the bag's directory or file name).
        t_p: (Tp,) pressure sample times [s].
        pressures: (Tp, n_bellows) measured regulator pressures [Pa].
        t_q: (Tq,) configuration sample times [s].
        q: (Tq, nq) measured configuration, NaN where a joint is not measured.
        qd: (Tq, nq) measured joint velocities or None.
        t_tip, tip: (Tt,) times [s] and (Tt, 3) tip positions in soft_base [m], or None.
        description: the robot description (``RobotDescription``) or None.
        path: the bag it was read from, or None.
        t0_ns: receive time of the bag's first message [ns since epoch] (0 when not from a bag).
        measured_joints: joint names present in /joint_states, contract order.
        t_cmd, commands: (Tc,) [s] and (Tc, n_bellows) [Pa] of /pressure/command, or None.
        t_imu, imu_quat, imu_gyro, imu_acc: (Ti,) [s], (Ti, 4) xyzw, (Ti, 3) [rad/s], (Ti, 3)
            [m/s^2] of /imu/data, or None.
        t_sim, sim_q, sim_qd: (Ts,) [s], (Ts, nq) of /sim/joint_states, or None.
        topics, message_counts: topic -> message type, topic -> messages read.
        truncated: part of the bag could not be read (see notes).
        notes: what was repaired or ignored, one line each.
    """

    name: str
    t_p: np.ndarray
    pressures: np.ndarray
    t_q: np.ndarray
    q: np.ndarray
    qd: np.ndarray | None = None
    t_tip: np.ndarray | None = None
    tip: np.ndarray | None = None
    description: Any = None
    path: Path | None = None
    t0_ns: int = 0
    measured_joints: tuple[str, ...] = ()
    t_cmd: np.ndarray | None = None
    commands: np.ndarray | None = None
    t_imu: np.ndarray | None = None
    imu_quat: np.ndarray | None = None
    imu_gyro: np.ndarray | None = None
    imu_acc: np.ndarray | None = None
    t_sim: np.ndarray | None = None
    sim_q: np.ndarray | None = None
    sim_qd: np.ndarray | None = None
    topics: Mapping[str, str] = field(default_factory=dict)
    message_counts: Mapping[str, int] = field(default_factory=dict)
    truncated: bool = False
    notes: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if np.ndim(self.pressures) != 2 or len(self.t_p) != np.shape(self.pressures)[0]:
            raise ValueError(
                f"Experiment {self.name!r}: pressures {np.shape(self.pressures)} "
                f"do not match t_p ({len(self.t_p)},)"
            )
        if np.ndim(self.q) != 2 or len(self.t_q) != np.shape(self.q)[0]:
            raise ValueError(
                f"Experiment {self.name!r}: q {np.shape(self.q)} does not match t_q ({len(self.t_q)},)"
            )
        if (self.tip is None) != (self.t_tip is None):
            raise ValueError(f"Experiment {self.name!r}: tip and t_tip must be given together")

    @property
    def measured(self) -> np.ndarray:
        """(nq,) bool: joints with at least 3 finite samples."""
        return np.isfinite(self.q).sum(axis=0) >= 3

    @property
    def duration(self) -> float:
        """Length of the configuration record [s]."""
        return float(self.t_q[-1] - self.t_q[0]) if len(self.t_q) > 1 else 0.0

    @property
    def n_bellows(self) -> int:
        """Number of bellows (pressure columns)."""
        return int(self.pressures.shape[1])

    @property
    def nq(self) -> int:
        """Number of joints 3N."""
        return int(self.q.shape[1])

    @property
    def joint_names(self) -> list[str]:
        """Contract joint names in q order (needs the description)."""
        if self.description is None:
            raise ValueError(f"Experiment {self.name!r}: no robot description, joint names unknown")
        return self.description.joint_names()

    @property
    def has_tip(self) -> bool:
        """True when tip positions were measured."""
        return self.tip is not None and self.t_tip is not None and len(self.t_tip) > 0

    def window(self, t0: float, t1: float, name: str | None = None) -> Experiment:
        """The part with t0 <= t <= t1 (times kept as they are; pressures with 50 ms margins)."""
        s = (self.t_q >= t0) & (self.t_q <= t1)
        su = (self.t_p >= t0 - 0.05) & (self.t_p <= t1 + 0.05)
        tt, tp = None, None
        if self.has_tip:
            st = (self.t_tip >= t0) & (self.t_tip <= t1)  # type: ignore[operator]
            tt, tp = self.t_tip[st], self.tip[st]  # type: ignore[index]
        qd = None if self.qd is None else self.qd[s]
        return replace(
            self,
            name=name or self.name,
            t_p=self.t_p[su],
            pressures=self.pressures[su],
            t_q=self.t_q[s],
            q=self.q[s],
            qd=qd,
            t_tip=tt,
            tip=tp,
            t_cmd=None,
            commands=None,
            t_imu=None,
            imu_quat=None,
            imu_gyro=None,
            imu_acc=None,
            t_sim=None,
            sim_q=None,
            sim_qd=None,
        )

    def subsampled(self, step: int) -> Experiment:
        """Every ``step``-th pressure and configuration sample (tip kept)."""
        qd = None if self.qd is None else self.qd[::step]
        return replace(
            self,
            t_p=self.t_p[::step],
            pressures=self.pressures[::step],
            t_q=self.t_q[::step],
            q=self.q[::step],
            qd=qd,
        )


@dataclass(frozen=True)
class Split:
    """Training and held-out experiments and how they were chosen (plain words)."""

    train: list[Experiment]
    test: list[Experiment]
    text: str


def split_in_time(exps: Sequence[Experiment], train_frac: float = 0.6) -> Split:
    """Time split of each experiment into a training head (``train_frac``) and a held-out tail."""
    if not 0.0 < train_frac < 1.0:
        raise ValueError(f"train_frac={train_frac}: expected a fraction in (0, 1)")
    tr, te = [], []
    for e in exps:
        tc = e.t_q[0] + train_frac * e.duration
        tr.append(e.window(e.t_q[0], tc, e.name + "[train]"))
        te.append(e.window(tc, e.t_q[-1], e.name + "[test]"))
    return Split(tr, te, f"time split: first {100 * train_frac:.0f}% of each bag fitted, the rest held out")


def split_train_test(exps: Sequence[Experiment], train_frac: float = 0.6) -> Split:
    """Leave-the-last-bag-out with several experiments, else a time split of each."""
    if len(exps) >= 2:
        return Split(
            list(exps[:-1]),
            [exps[-1]],
            f"fitted on {', '.join(e.name for e in exps[:-1])}; held out {exps[-1].name}",
        )
    return split_in_time(exps, train_frac)
