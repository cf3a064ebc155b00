"""``soft-make-bags``: regenerate the example bags of ``bags/`` (simulated data with a hidden effect).

For each effect of the library that the baseline model lacks, a "true" model = baseline +
that effect is simulated offline with the core model (``soft_model.core.integrate.simulate``,
no ROS graph), driven by two different pressure programmes (train and validation), and
written as contract bags with realistic measurement noise. A control pair has nothing
hidden. ``--programme generic`` instead runs one programme for every effect (the experiment a
lab runs once on a new robot: steps, holds, releases, sweeps, chirps, elongation and vacuum in an
order and at levels drawn from ``--seed``), with the true parameters drawn from the seed too.
The bags are what the simulated plant would publish for the same inputs: measured
pressures ``/bellow<k>/pressure``, the noisy estimate ``/joint_states``, ``/tip/position`` at
camera rate, the ground truth ``/sim/joint_states`` and ``/robot_description`` (latched), whose
robot name ends in ``_SIMULATED`` and whose YAML and bag metadata say what is hidden.

Usage::

    soft-make-bags --out bags/                       # all effects + control
    soft-make-bags --out bags/ --effect viscoelastic_creep --effect none
    soft-make-bags --out /tmp/g3 --programme generic --seed 3 --effect tip_payload
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
import sys
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from soft_model.core.description import LinkDescription, RobotDescription
from soft_model.sysid.separation import LIMITS, ProgrammeLimits

NOISE = {"curvature": 0.2, "elongation": 0.001, "pressure": 100.0, "tip": 0.0005}
"""Measurement noise std: curvature [1/m], elongation [-], pressure [Pa], tip [m] (like the estimator's)."""

BASELINE_PARAMS: dict[str, dict[str, Any]] = {
    "gravity": {},
    "linear_elasticity": {"k_e": [15.0], "k_b": [0.05]},
    "rayleigh_damping": {"r_eps": [3.0e-3], "r_kappa": [3.0e-7]},
    "pneumatic_actuation": {"a_eps": [6.5e-6], "a_kappa": [8.0e-8]},
}
"""The true baseline of every bag (CONTRACT section 5 names): not the registry's start values, so the
fit has to move (a_* about 10 % below the geometric gains of the description)."""

HIDDEN: dict[str, dict[str, Any]] = {
    "hyperelastic_stiffening": {"alpha": [[22.0, 7.0, 10.0, 0.15, 0.10, 3.0]]},
    "radial_asymmetry": {"gain": [1.0]},
    "viscoelastic_creep": {"a1": [[0.4, 0.4, 0.4]], "a2": [[1.0, 1.0, 1.0]], "K": [[5.0, 1.0e-4, 1.0e-4]]},
    "tip_payload": {"mass": 0.030},
    "actuator_lag": {"time_constant": 0.25},
    "sensor_bias": {
        "offset": {"link1_elongation": 0.003, "link1_curvature_x": 0.8, "link1_curvature_y": -0.5}
    },
    "sensor_misalignment": {"angle": [0.25]},
    "coulomb_friction": {"mu": [[0.04, 2.5e-4, 2.5e-4]], "slip": [[1.5e-3, 0.2, 0.2]]},
}
"""The hidden effect of each bag pair and its true parameters."""

WHAT = {
    "none": "nothing (control: the baseline is the truth)",
    "hyperelastic_stiffening": "stiffness grows with strain (k_b 0.05 at rest, 0.14 N m/rad at beta 0.6 rad)",
    "radial_asymmetry": "stiffer between bellows (gain 1, seed eq. 3.47)",
    "viscoelastic_creep": "Kelvin-Voigt creep, time constant 2.5 s (CONTRACT example values)",
    "tip_payload": "30 g point mass at the tip (1.7 x the body mass), trunk mounted horizontally",
    "actuator_lag": (
        "chamber pressure lags the measured pressure (time constant 250 ms); declared 50 g tip mass"
    ),
    "sensor_bias": "offsets 0.003 / 0.8 1/m / -0.5 1/m on elongation / kappa_x / kappa_y",
    "sensor_misalignment": "estimated curvature axes rotated by 0.25 rad (14 deg) about z",
    "coulomb_friction": "dry friction with pre-sliding (mu 0.04 J, 2.5e-4 N m^2; slip 1.5e-3, 0.2 1/m)",
}


DESIGN_NOTES: dict[str, str] = {
    "actuator_lag": (
        "programme `dynamic` (fast step trains with 0.4-0.6 s holds, chirps 1 -> 12 Hz, elongation "
        "steps 35-40 kPa and -15 kPa), the trunk carrying a **declared** 50 g tip mass (a weighed "
        "calibration mass, 2.9x the body, in `robot.payload_mass`: known to every model, not fitted). "
        "On the bare trunk the bending mode (about 15 Hz) is 20x faster than the lag (corner 0.64 Hz): "
        "pressure -> curvature is then first order and a lag tau is exactly a damping "
        "r = tau K (measured on bare-trunk bags of this programme: the refitted baseline reaches the noise "
        "floor for tau 0.25, 0.1 and 0.05 s). The known mass brings the bending mode down to about 5 Hz, "
        "where a lagged input and a damped body differ (ringing after steps, resonance in the chirps): "
        "the usual way to separate an actuator's dynamics from the structure's. tau stays 0.25 s (long "
        "supply tubing)"
    ),
    "radial_asymmetry": (
        "programme `heading`: full heading sweeps at constant large bending (40-45 kPa peak, bending angle "
        "about 0.6 rad, constant sum of pressures), single-bellow steps, elongation steps 35-40 / -15 kPa. "
        "A heading-dependent stiffness shows as a bending angle modulated at 3x the heading rate, which no "
        "constant k_b reproduces. Gain 1 is the seed's (eq. 3.47)"
    ),
    "tip_payload": (
        "programme `payload`, trunk mounted **horizontally** (gravity +x in soft_base, towards bellow 1): "
        "hanging along gravity, the payload's weight and inertia scale like the body's and a refitted "
        "baseline absorbs them in k_b, a_kappa. Horizontal, the payload's torque (0.019 N m at rest, "
        "the trunk sags about 0.4 rad) changes with the pose: large single-bellow bends against, along and "
        "across gravity (40-45 kPa) with releases into free oscillation, heading sweeps at large bending, "
        "elongation steps. Mass 30 g (a marker plate with a camera target or a small gripper)"
    ),
    "hyperelastic_stiffening": (
        "programme `staircase`: single-bellow pressure staircases, heading sweeps and an elongation "
        "staircase; train climbs to large bends (12-50 kPa on bellows 1 and 2, sweeps to 40 kPa), val "
        "stays mostly at small bends (40 kPa once, then 20-4 kPa on bellows 3 and 2, sweeps of 2-16 "
        "kPa): the regimes a researcher checks a stiffness law on. In the standard programme most bends "
        "sit near one level, where a refitted constant k_b (0.107 instead of 0.05) absorbs the "
        "stiffening; fitted on large bends, a constant k_b is about twice too stiff at small ones "
        "(k_b is 0.05 N m/rad at rest). True alpha unchanged"
    ),
    "coulomb_friction": (
        "programme `slow`: slow ramps up and down (hysteresis), holds after the ramps (stick phases), "
        "small-amplitude ramps inside the stick band, elongation ramps. The friction law has a "
        "pre-sliding state (docs/effects.md): a model driven by the measured pressures reproduces "
        "the bag (the earlier smoothed tanh law amplified the pressure noise in its stick phases, "
        "so no model could). mu is about twice the earlier value (stick band about 0.0027 "
        "elongation, 1.2 1/m curvature), so that the friction dominates the noise"
    ),
}
"""Why each effect has its own experiment (bags/README.md)."""


def sim_description(hidden: str) -> RobotDescription:
    """The thesis trunk (one link, 64.4 mm, 17.3 g, 3 bellows), named as simulated; hanging down
    unless GRAVITY mounts it otherwise for ``hidden``."""
    tag = hidden if hidden != "none" else "control"
    return RobotDescription(
        name=f"trunk1_{tag}_SIMULATED",
        gravity=GRAVITY.get(hidden, (0.0, 0.0, 9.81)),
        links=(LinkDescription(length=0.0644, mass=0.0173, radius=0.02),),
        payload_mass=KNOWN_PAYLOAD.get(hidden, 0.0),
    )


def true_effects(hidden: str) -> dict[str, dict[str, Any]]:
    """Effects mapping of the true model: baseline + the hidden effect ("none": baseline only)."""
    eff = {k: dict(v) for k, v in BASELINE_PARAMS.items()}
    if hidden != "none":
        eff[hidden] = HIDDEN[hidden]
    return eff


# ----------------------------------------------------------------------------------------------
# pressure programmes
# ----------------------------------------------------------------------------------------------


class _Programme:
    """Builds a commanded pressure signal (T, 3) [Pa] segment by segment on a fine grid."""

    def __init__(self, rate: float = 1000.0, offset: int = 0) -> None:
        self.rate = rate
        self.parts: list[np.ndarray] = []
        self.t_end = 0.0
        self.offset = offset

    def samples(self) -> int:
        """Samples so far (plus ``offset``, the samples of a programme this one continues)."""
        return self.offset + sum(len(p) for p in self.parts)

    def _grid(self, dur: float) -> np.ndarray:
        n = int(round(dur * self.rate))
        return np.arange(n) / self.rate

    def hold(self, dur: float, p: Sequence[float]) -> _Programme:
        tt = self._grid(dur)
        self.parts.append(np.tile(np.asarray(p, float), (len(tt), 1)))
        self.t_end += dur
        return self

    def sweep(
        self, dur: float, p0: float, pa: float, freq: float, direction: float = 1.0, ramp: float = 0.15
    ) -> _Programme:
        """Heading sweep (seed eq. 3.56): p_i = p0 + pa (1/2 + 1/2 sin(w t + phi_i)) min(ramp t, 1)."""
        tt = self._grid(dur)
        phi = np.arange(3) * 2 * math.pi / 3
        env = np.minimum(ramp * tt, 1.0)[:, None]
        p = p0 + pa * (0.5 + 0.5 * np.sin(direction * 2 * math.pi * freq * tt[:, None] + phi[None, :])) * env
        self.parts.append(p)
        self.t_end += dur
        return self

    def ramp(self, dur: float, p_from: Sequence[float], p_to: Sequence[float]) -> _Programme:
        """Linear ramp of every bellow from ``p_from`` to ``p_to`` [Pa]."""
        tt = self._grid(dur)
        a, b = np.asarray(p_from, float), np.asarray(p_to, float)
        self.parts.append(a[None, :] + (b - a)[None, :] * (tt / dur)[:, None])
        self.t_end += dur
        return self

    def steps(self, dur: float, levels: Sequence[Sequence[float]]) -> _Programme:
        """Holds of ``dur`` [s] at each pressure vector of ``levels`` in turn (a fast step train)."""
        for p in levels:
            self.hold(dur, p)
        return self

    def chirp(self, dur: float, bellow: int, amp: float, f0: float, f1: float) -> _Programme:
        """Chirp on one bellow: amp (1 - cos(phase)) / 2, frequency f0 -> f1 [Hz]."""
        tt = self._grid(dur)
        phase = 2 * math.pi * (f0 * tt + 0.5 * (f1 - f0) / dur * tt**2)
        p = np.zeros((len(tt), 3))
        p[:, bellow] = amp * 0.5 * (1 - np.cos(phase))
        self.parts.append(p)
        self.t_end += dur
        return self

    def signal(self, tau_reg: float = 0.02) -> tuple[np.ndarray, np.ndarray]:
        """(t (T,), measured regulator pressure (T, 3)): the command through a first-order regulator."""
        cmd = np.concatenate(self.parts)
        t = np.arange(len(cmd)) / self.rate
        out = np.empty_like(cmd)
        a = 1.0 - math.exp(-1.0 / (self.rate * tau_reg))
        y = cmd[0].copy()
        for i in range(len(cmd)):
            y += a * (cmd[i] - y)
            out[i] = y
        return t, out


DESIGN: dict[str, str] = {
    "actuator_lag": "dynamic",
    "radial_asymmetry": "heading",
    "tip_payload": "payload",
    "coulomb_friction": "slow",
    "hyperelastic_stiffening": "staircase",
}
"""Experiment design (input programme) of the bags of an effect; the others use "standard"."""

DESIGNS = ("standard", "dynamic", "heading", "payload", "slow", "staircase")

KNOWN_PAYLOAD: dict[str, float] = {"actuator_lag": 0.05}
"""Declared (known) tip mass [kg] of the experiment per hidden effect (robot.payload_mass)."""

GRAVITY: dict[str, tuple[float, float, float]] = {"tip_payload": (9.81, 0.0, 0.0)}
"""Mounting of the simulated robot per hidden effect (gravity in soft_base); default hanging down."""


def programme(kind: str, duration: float = 30.0, design: str = "standard") -> tuple[np.ndarray, np.ndarray]:
    """Pressure programme "train" or "val" (different inputs) of a ``design``, scaled to ``duration`` [s].

    standard (every effect without its own design):
    train: rest; step bellow 1 (30 kPa), release into free oscillation; step bellow 2; heading
    sweep (growing, 0.4 Hz); chirp on bellow 3 (0.3 -> 3 Hz); elongation step (all 20 kPa).
    val: rest; step bellow 3 (35 kPa), release; bellows 1+2; reverse sweep (0.3 Hz, larger);
    chirp on bellow 1 (0.2 -> 2.5 Hz); vacuum elongation step (-10 kPa).

    dynamic (actuator_lag): fast step trains (0.5-0.8 s holds: every step and release rings the
    bending mode, which a damping that mimics the lag would kill), chirps through the bending
    resonance (up to 6-7 Hz), elongation steps up to 35-40 kPa and vacuum -15 kPa.

    heading (radial_asymmetry): full heading sweeps at constant large bending (pa 40-45 kPa, the
    sum of the pressures and so the elongation constant: a heading-dependent stiffness shows as a
    bending angle modulated at 3x the heading rate), single-bellow steps, elongation steps.

    payload (tip_payload, robot mounted horizontally, see GRAVITY): large single-bellow bends
    (40-45 kPa) against, along and across gravity with releases into free oscillation, heading
    sweeps at large bending (the payload's gravity torque changes with the pose), elongation steps.

    slow (coulomb_friction): slow ramps up and down (hysteresis), holds after the ramps (stick
    phases), small-amplitude ramps (inside the stick band), elongation ramps.

    staircase (hyperelastic_stiffening): single-bellow pressure staircases (each level held until
    the robot rests), heading sweeps, an elongation staircase; train climbs to large bends (12-50 kPa,
    sweeps to 40 kPa), val stays mostly at small bends (40 kPa once, then 20-4 kPa, sweeps of 2-16
    kPa): a strain-dependent stiffness makes the bend per kPa shrink with the level, so a constant
    k_b fitted on large bends is too stiff at small ones.

    Returns (t (T,) [s] at 1 kHz, pressures (T, 3) [Pa]).
    """
    if kind not in ("train", "val"):
        raise ValueError(f"kind: got {kind!r}, expected 'train' or 'val'")
    if design not in DESIGNS:
        raise ValueError(f"design: got {design!r}, expected one of {DESIGNS}")
    s = duration / 30.0
    k = 1000.0
    z = [0.0, 0.0, 0.0]
    pr = _Programme()
    if design == "standard" and kind == "train":
        pr.hold(1.0 * s, [0, 0, 0]).hold(3.0 * s, [30 * k, 0, 0]).hold(2.0 * s, [0, 0, 0])
        pr.hold(3.0 * s, [0, 25 * k, 0]).hold(1.5 * s, [0, 0, 0])
        pr.sweep(8.0 * s, 5 * k, 30 * k, 0.4 / s, 1.0, 0.15 / s).hold(1.5 * s, [0, 0, 0])
        pr.chirp(5.0 * s, 2, 25 * k, 0.3 / s, 3.0 / s)
        pr.hold(3.0 * s, [20 * k] * 3).hold(2.0 * s, [0, 0, 0])
    elif design == "standard":
        pr.hold(1.0 * s, [0, 0, 0]).hold(3.0 * s, [0, 0, 35 * k]).hold(2.0 * s, [0, 0, 0])
        pr.hold(3.0 * s, [20 * k, 20 * k, 0]).hold(1.5 * s, [0, 0, 0])
        pr.sweep(8.0 * s, 3 * k, 35 * k, 0.3 / s, -1.0, 0.2 / s).hold(1.5 * s, [0, 0, 0])
        pr.chirp(5.0 * s, 0, 20 * k, 0.2 / s, 2.5 / s)
        pr.hold(3.0 * s, [-10 * k] * 3).hold(2.0 * s, [0, 0, 0])
    elif design == "dynamic" and kind == "train":
        pr.hold(0.5 * s, z)
        pr.steps(
            0.5 * s,
            [
                [30 * k, 0, 0],
                z,
                [0, 30 * k, 0],
                z,
                [0, 0, 30 * k],
                z,
                [25 * k, 25 * k, 0],
                z,
                [0, 25 * k, 25 * k],
                z,
                [35 * k, 0, 0],
                [0, 35 * k, 0],
                [0, 0, 35 * k],
                z,
            ],
        )
        pr.chirp(6.0 * s, 0, 20 * k, 1.0 / s, 12.0 / s).hold(0.5 * s, z)
        pr.hold(1.5 * s, [35 * k] * 3).hold(1.5 * s, z).hold(1.5 * s, [-15 * k] * 3).hold(1.0 * s, z)
        pr.steps(
            0.4 * s,
            [
                [20 * k, 0, 0],
                [40 * k, 0, 0],
                z,
                [0, 0, 20 * k],
                [0, 0, 40 * k],
                z,
                [20 * k, 0, 20 * k],
                z,
                [0, 30 * k, 0],
                [15 * k] * 3,
                z,
                z,
            ],
        )
        pr.chirp(4.7 * s, 2, 15 * k, 2.0 / s, 12.0 / s).hold(1.0 * s, z)
    elif design == "dynamic":
        pr.hold(0.5 * s, z)
        pr.steps(
            0.6 * s,
            [
                [0, 0, 35 * k],
                z,
                [30 * k, 0, 0],
                z,
                [0, 25 * k, 25 * k],
                z,
                [0, 40 * k, 0],
                z,
                [20 * k, 0, 20 * k],
                z,
            ],
        )
        pr.chirp(6.0 * s, 1, 18 * k, 0.8 / s, 11.0 / s).hold(0.5 * s, z)
        pr.hold(1.5 * s, [40 * k] * 3).hold(1.5 * s, z).hold(1.5 * s, [-15 * k] * 3).hold(1.0 * s, z)
        pr.steps(
            0.45 * s,
            [
                [0, 20 * k, 0],
                [0, 40 * k, 0],
                z,
                [35 * k, 0, 0],
                [15 * k, 0, 0],
                z,
                [0, 0, 30 * k],
                [25 * k, 25 * k, 0],
                z,
                z,
            ],
        )
        pr.chirp(5.0 * s, 0, 15 * k, 1.5 / s, 10.0 / s).hold(2.0 * s, z)
    elif design == "heading" and kind == "train":
        pr.hold(1.0 * s, z).hold(2.0 * s, [35 * k, 0, 0]).hold(1.5 * s, z)
        pr.sweep(9.0 * s, 0.0, 40 * k, 0.25 / s, 1.0, 1.0 / s).hold(1.5 * s, z)
        pr.sweep(7.0 * s, 5 * k, 25 * k, 0.35 / s, -1.0, 1.0 / s).hold(1.0 * s, z)
        pr.hold(2.5 * s, [35 * k] * 3).hold(1.5 * s, z).hold(1.5 * s, [-15 * k] * 3).hold(1.5 * s, z)
    elif design == "heading":
        pr.hold(1.0 * s, z).hold(2.0 * s, [0, 30 * k, 0]).hold(1.5 * s, z)
        pr.sweep(9.0 * s, 0.0, 45 * k, 0.2 / s, -1.0, 1.0 / s).hold(1.5 * s, z)
        pr.sweep(6.0 * s, 3 * k, 30 * k, 0.3 / s, 1.0, 1.0 / s).hold(1.0 * s, z)
        pr.hold(2.5 * s, [40 * k] * 3).hold(1.5 * s, z).hold(2.0 * s, [-15 * k] * 3).hold(2.0 * s, z)
    elif design == "payload" and kind == "train":
        pr.hold(1.0 * s, z)
        for p in ([40 * k, 0, 0], [0, 40 * k, 0], [0, 0, 40 * k]):
            pr.hold(2.5 * s, p).hold(2.0 * s, z)
        pr.sweep(8.0 * s, 0.0, 40 * k, 0.25 / s, 1.0, 1.0 / s).hold(1.5 * s, z)
        pr.hold(2.5 * s, [35 * k] * 3).hold(1.5 * s, z).hold(1.0 * s, [20 * k, 20 * k, 0]).hold(1.0 * s, z)
    elif design == "payload":
        pr.hold(1.0 * s, z)
        for p in ([0, 0, 35 * k], [30 * k, 30 * k, 0], [45 * k, 0, 0]):
            pr.hold(2.5 * s, p).hold(2.0 * s, z)
        pr.sweep(8.0 * s, 0.0, 45 * k, 0.2 / s, -1.0, 1.0 / s).hold(1.5 * s, z)
        pr.hold(2.5 * s, [40 * k] * 3).hold(1.5 * s, z).hold(1.0 * s, [0, 25 * k, 25 * k]).hold(1.0 * s, z)
    elif design == "slow" and kind == "train":
        b1, b2 = [30 * k, 0, 0], [0, 30 * k, 0]
        pr.hold(1.0 * s, z).ramp(3.0 * s, z, b1).hold(1.5 * s, b1).ramp(3.0 * s, b1, z).hold(1.5 * s, z)
        pr.ramp(1.0 * s, z, [8 * k, 0, 0]).ramp(1.0 * s, [8 * k, 0, 0], z)
        pr.ramp(1.0 * s, z, [0, 8 * k, 0]).ramp(1.0 * s, [0, 8 * k, 0], z).hold(1.0 * s, z)
        pr.ramp(2.5 * s, z, [25 * k] * 3).hold(1.5 * s, [25 * k] * 3).ramp(2.5 * s, [25 * k] * 3, z)
        pr.hold(1.0 * s, z).ramp(2.0 * s, z, b2).hold(1.0 * s, b2).ramp(1.0 * s, b2, [0, 15 * k, 0])
        pr.hold(1.0 * s, [0, 15 * k, 0]).ramp(1.5 * s, [0, 15 * k, 0], z).hold(1.0 * s, z)
    elif design == "staircase":
        up = kind == "train"
        lv = [12, 20, 28, 36, 44, 50] if up else [40, 20, 14, 10, 7, 4]
        bellows = (0, 1) if up else (2, 1)
        pr.hold(0.5 * s, z)
        for b in bellows:
            pr.steps(0.9 * s, [[lvl * k if j == b else 0.0 for j in range(3)] for lvl in lv] + [z])
        if up:
            pr.sweep(4.0 * s, 2 * k, 10 * k, 0.5 / s, 1.0, 1.0 / s)
            pr.sweep(5.0 * s, 10 * k, 40 * k, 0.4 / s, 1.0, 1.0 / s)
        else:
            pr.sweep(5.0 * s, 2 * k, 16 * k, 0.35 / s, -1.0, 1.0 / s)
            pr.sweep(5.0 * s, 5 * k, 35 * k, 0.45 / s, -1.0, 1.0 / s)
        pr.hold(0.5 * s, z)
        elong = (8, 16, 24, 32, 40) if up else (36, 20, 12, -10)
        pr.steps(0.8 * s, [[v * k] * 3 for v in elong] + [z])
        pr.hold(30.0 * s - pr.t_end, z)  # rest until the common duration
    else:
        b3, b12 = [0, 0, 35 * k], [20 * k, 20 * k, 0]
        pr.hold(1.0 * s, z).ramp(3.0 * s, z, b3).hold(1.5 * s, b3).ramp(3.0 * s, b3, z).hold(1.5 * s, z)
        pr.ramp(1.0 * s, z, [0, 0, 10 * k]).ramp(1.0 * s, [0, 0, 10 * k], z)
        pr.ramp(1.0 * s, z, [10 * k, 0, 0]).ramp(1.0 * s, [10 * k, 0, 0], z).hold(1.0 * s, z)
        pr.ramp(2.5 * s, z, [30 * k] * 3).hold(1.5 * s, [30 * k] * 3).ramp(2.5 * s, [30 * k] * 3, z)
        pr.hold(1.0 * s, z).ramp(2.0 * s, z, b12).hold(1.0 * s, b12).ramp(1.0 * s, b12, [10 * k, 10 * k, 0])
        pr.hold(1.0 * s, [10 * k, 10 * k, 0]).ramp(1.5 * s, [10 * k, 10 * k, 0], z).hold(1.0 * s, z)
    return pr.signal()


# ----------------------------------------------------------------------------------------------
# the generic programme: one experiment a lab runs once on a new robot, for every effect
# ----------------------------------------------------------------------------------------------


SEGMENT_KINDS: tuple[str, ...] = (
    "step_one",
    "step_all",
    "hold",
    "release",
    "sweep_one",
    "sweep_all",
    "chirp",
    "elongation",
    "vacuum",
)
"""Segments of the generic programme: a pressure staircase on one bellow; a fast step train over
all bellows; a long hold of one bellow then rest; a large bend released into free oscillation; a
slow ramp up and down of one bellow; a heading sweep of all bellows; a chirp on one bellow; equal
pressures on all bellows (elongation steps); vacuum on all bellows."""

GENERIC_DURATION = {"train": 60.0, "val": 40.0}
"""Default duration [s] of the generic train and validation bags."""


@dataclass(frozen=True)
class Segment:
    """One segment of the generic programme: ``kind`` from ``start`` [s] for ``duration`` [s]."""

    kind: str
    start: float
    duration: float
    bellows: tuple[int, ...]
    level: float

    def __post_init__(self) -> None:
        if self.kind not in SEGMENT_KINDS:
            raise ValueError(f"kind: got {self.kind!r}, expected one of {SEGMENT_KINDS}")
        if not self.duration > 0:
            raise ValueError(f"duration: got {self.duration}, expected > 0 s")


@dataclass(frozen=True)
class GenericProgramme:
    """The generic programme of one bag: t (T,) [s] at 1 kHz, measured regulator pressures (T, 3)
    [Pa], the command (T, 3) [Pa] and the segments in order."""

    t: np.ndarray
    pressures: np.ndarray
    command: np.ndarray
    segments: tuple[Segment, ...]


def _segment(pr: _Programme, kind: str, rng: np.random.Generator, lim: ProgrammeLimits) -> Segment:
    """Append one segment of ``kind`` with random bellows and levels to ``pr``; returns it."""
    k, z = 1000.0, [0.0, 0.0, 0.0]
    top = min(lim.p_max, 50 * k)
    n0 = pr.samples()
    b = int(rng.integers(3))

    def one(level: float) -> list[float]:
        return [level if j == b else 0.0 for j in range(3)]

    if kind == "step_one":
        lv = np.sort(rng.uniform(10 * k, top, 3))[:: 1 if rng.random() < 0.5 else -1]
        level = float(lv.max())
        pr.steps(float(rng.uniform(0.8, 1.1)), [one(float(v)) for v in lv]).hold(1.0, z)
    elif kind == "step_all":
        level = 0.0
        for _ in range(5):
            p = rng.uniform(0.0, 0.8 * top, 3) * (rng.random(3) < 0.6)
            level = max(level, float(p.max()))
            pr.hold(float(rng.uniform(0.4, 0.6)), p)
        pr.hold(0.6, z)
    elif kind == "hold":
        level = float(rng.uniform(25 * k, 0.9 * top))
        pr.hold(float(rng.uniform(2.5, 3.5)), one(level)).hold(float(rng.uniform(1.5, 2.0)), z)
    elif kind == "release":
        level = float(rng.uniform(0.8 * top, top))
        pr.hold(float(rng.uniform(1.2, 1.6)), one(level)).hold(2.2, z)
    elif kind == "sweep_one":
        level = float(rng.uniform(25 * k, 0.9 * top))
        up = float(rng.uniform(1.5, 2.2))
        pr.ramp(up, z, one(level)).ramp(up, one(level), z).hold(0.5, z)
    elif kind == "sweep_all":
        level = float(rng.uniform(25 * k, 0.9 * top))
        b = -1
        pr.sweep(
            float(rng.uniform(4.0, 5.0)),
            0.0,
            level,
            float(rng.uniform(0.25, 0.4)),
            1.0 if rng.random() < 0.5 else -1.0,
            1.0,
        ).hold(0.5, z)
    elif kind == "chirp":
        level = float(rng.uniform(12 * k, 25 * k))
        f1 = float(rng.uniform(0.6, 1.0)) * lim.f_max
        pr.chirp(float(rng.uniform(3.5, 4.5)), b, level, float(rng.uniform(0.3, 0.8)), f1).hold(0.5, z)
    elif kind == "elongation":
        b = -1
        lv = rng.uniform(12 * k, 0.8 * top, 2)
        level = float(lv.max())
        pr.steps(float(rng.uniform(1.0, 1.4)), [[float(v)] * 3 for v in lv]).hold(0.8, z)
    else:  # vacuum
        b = -1
        level = float(rng.uniform(0.5, 1.0) * lim.p_min)
        pr.hold(float(rng.uniform(1.5, 2.0)), [level] * 3).hold(1.2, z)
    bellows = (0, 1, 2) if b < 0 else (b,)
    return Segment(kind, n0 / pr.rate, (pr.samples() - n0) / pr.rate, bellows, level)


def generic_programme(
    kind: str, seed: int, duration: float | None = None, limits: ProgrammeLimits = LIMITS
) -> GenericProgramme:
    """The generic programme of a ``kind`` ("train" or "val") bag from ``seed``.

    Every segment kind of :data:`SEGMENT_KINDS` once, in random order, each with random bellows
    and levels; then further random segments while they fit; rest until ``duration`` (default
    :data:`GENERIC_DURATION`). Train and validation draw from different streams of the seed, so
    their inputs differ. Commands stay within ``limits``; the measured pressure is the command
    through the regulators' first-order response.
    """
    if kind not in GENERIC_DURATION:
        raise ValueError(f"kind: got {kind!r}, expected 'train' or 'val'")
    dur = GENERIC_DURATION[kind] if duration is None else float(duration)
    if not dur >= 40.0:
        raise ValueError(f"duration: got {dur} s, expected >= 40 s (every segment kind once)")
    rng = np.random.default_rng([int(seed), 0 if kind == "train" else 1])
    pr = _Programme()
    pr.hold(0.5, [0.0, 0.0, 0.0])
    segs = [_segment(pr, str(kd), rng, limits) for kd in rng.permutation(SEGMENT_KINDS)]
    n_end = int(round((dur - 0.5) * pr.rate))
    while True:
        trial = _Programme(pr.rate, pr.samples())
        state = rng.bit_generator.state
        seg = _segment(trial, str(rng.choice(SEGMENT_KINDS)), rng, limits)
        if trial.samples() > n_end:
            rng.bit_generator.state = state
            break
        pr.parts += trial.parts
        segs.append(seg)
    n = int(round(dur * pr.rate))
    if pr.samples() > n:
        raise ValueError(f"duration: {dur} s is too short for the segments ({pr.samples() / pr.rate:.1f} s)")
    pr.parts.append(np.zeros((n - pr.samples(), 3)))
    cmd = np.clip(np.concatenate(pr.parts), limits.p_min, limits.p_max)
    pr.parts = [cmd]
    t, u = pr.signal(tau_reg=limits.time_constant)
    return GenericProgramme(t, u, cmd, tuple(segs))


DRAW_SPREAD = 0.2
"""Relative spread of the drawn true baseline parameters (uniform in log, +-20 %)."""


def _scaled(v: Any, f: float) -> Any:
    return [_scaled(x, f) for x in v] if isinstance(v, list) else float(v) * f


def draw_hidden(hidden: str, rng: np.random.Generator, base: Mapping[str, Any]) -> dict[str, Any]:
    """Random true parameters of ``hidden`` around :data:`HIDDEN` (stiffening relative to the
    drawn baseline stiffness ``base["linear_elasticity"]``)."""
    u = rng.uniform
    if hidden == "hyperelastic_stiffening":
        k_e, k_b = base["linear_elasticity"]["k_e"][0], base["linear_elasticity"]["k_b"][0]
        a1, a4 = k_e * u(1.2, 1.8), k_b * u(2.0, 4.0)
        return {"alpha": [[a1, a1 - k_e, u(6.0, 14.0), a4, a4 - k_b, u(2.0, 4.0)]]}
    if hidden == "radial_asymmetry":
        return {"gain": [u(0.6, 1.5)]}
    if hidden == "viscoelastic_creep":
        a1 = u(0.25, 0.8)
        kb = u(0.6, 1.5) * 1e-4
        return {"a1": [[a1] * 3], "a2": [[1.0] * 3], "K": [[u(3.0, 7.0), kb, kb]]}
    if hidden == "tip_payload":
        return {"mass": u(0.015, 0.04)}
    if hidden == "actuator_lag":
        return {"time_constant": float(math.exp(u(math.log(0.05), math.log(0.25))))}
    if hidden == "sensor_bias":
        s = rng.choice([-1.0, 1.0], 3)
        return {
            "offset": {
                "link1_elongation": float(s[0] * u(0.002, 0.004)),
                "link1_curvature_x": float(s[1] * u(0.4, 1.0)),
                "link1_curvature_y": float(s[2] * u(0.4, 1.0)),
            }
        }
    if hidden == "sensor_misalignment":
        return {"angle": [float(rng.choice([-1.0, 1.0]) * u(0.15, 0.35))]}
    if hidden == "coulomb_friction":
        return {
            "mu": _scaled(HIDDEN[hidden]["mu"], u(0.7, 1.4)),
            "slip": _scaled(HIDDEN[hidden]["slip"], u(0.7, 1.4)),
        }
    raise ValueError(f"hidden: got {hidden!r}, expected one of {sorted(HIDDEN)} or 'none'")


def hidden_parts(hidden: str) -> list[str]:
    """The effects of a hidden label: "none", one effect, or a pair "a+b"; ValueError otherwise."""
    parts = [] if hidden == "none" else hidden.split("+")
    bad = [h for h in parts if h not in HIDDEN]
    if bad or len(set(parts)) != len(parts) or len(parts) > 2:
        raise ValueError(f"hidden: got {hidden!r}, expected 'none', one of {sorted(HIDDEN)} or a pair 'a+b'")
    return parts


def _case_index(hidden: str) -> int:
    """A stable number of a hidden label (random streams per case)."""
    names, parts = sorted(WHAT), hidden_parts(hidden)
    if len(parts) < 2:
        return names.index(hidden)
    return 100 + 16 * names.index(parts[0]) + names.index(parts[1])


def draw_truth(hidden: str, seed: int) -> dict[str, dict[str, Any]]:
    """True effects of a generic case: the baseline of :data:`BASELINE_PARAMS` with every parameter
    scaled by a random factor within +-:data:`DRAW_SPREAD`, plus the hidden effect (or both of a
    pair "a+b") drawn by :func:`draw_hidden` ("none": baseline only). Deterministic given ``seed``."""
    parts = hidden_parts(hidden)
    rng = np.random.default_rng([int(seed), 7, _case_index(hidden)])
    eff: dict[str, dict[str, Any]] = {}
    for name, params in BASELINE_PARAMS.items():
        eff[name] = {
            p: _scaled(v, math.exp(rng.uniform(-DRAW_SPREAD, DRAW_SPREAD))) for p, v in params.items()
        }
    for h in parts:
        eff[h] = draw_hidden(h, rng, eff)
    return eff


# ----------------------------------------------------------------------------------------------
# simulation and writing
# ----------------------------------------------------------------------------------------------


def simulate_truth(
    hidden: str, kind: str, duration: float = 30.0, rate: float = 100.0, f_s: float = 100.0, seed: int = 0
) -> dict[str, Any]:
    """Simulate the true model of a designed bag (``programme``) and add measurement noise.

    Returns arrays: t (T,) at ``rate``; U_true, U_meas (T, 3) [Pa]; q_true, qd_true (T, nq);
    q_meas (T, nq) (measurement effects + noise); t_tip (Tt,), tip_meas (Tt, 3) [m]; plus the
    description and the effects mapping.
    """
    t_fine, U_fine = programme(kind, duration, DESIGN.get(hidden, "standard"))
    rng = np.random.default_rng(seed + (0 if kind == "train" else 1000) + 17 * sorted(WHAT).index(hidden))
    return _simulate(sim_description(hidden), true_effects(hidden), t_fine, U_fine, rate, f_s, rng)


def generic_description(hidden: str) -> RobotDescription:
    """The thesis trunk of :func:`sim_description`, hanging down, nothing declared: the generic
    programme uses one mounting for every effect."""
    tag = hidden if hidden != "none" else "control"
    return RobotDescription(
        name=f"trunk1_{tag}_generic_SIMULATED",
        gravity=(0.0, 0.0, 9.81),
        links=(LinkDescription(length=0.0644, mass=0.0173, radius=0.02),),
    )


GENERIC_F_S = 1000.0
"""Integrator rate [Hz] of the generic truth: the trapezoid's error then stays well below the
measurement noise (issue 11: at 200 Hz it reaches 3 % of the curvature's spread with a payload)."""


def simulate_generic(
    hidden: str,
    kind: str,
    seed: int,
    duration: float | None = None,
    rate: float = 100.0,
    f_s: float = GENERIC_F_S,
) -> dict[str, Any]:
    """Simulate a generic case: the true model of :func:`draw_truth` (``hidden``, ``seed``) on the
    generic programme of ``kind`` from ``seed``, with the noise of :data:`NOISE`.

    Returns the arrays of :func:`simulate_truth` plus ``segments`` (the programme's segments).
    """
    prog = generic_programme(kind, seed, duration)
    rng = np.random.default_rng([int(seed), 11, 0 if kind == "train" else 1, _case_index(hidden)])
    data = _simulate(
        generic_description(hidden), draw_truth(hidden, seed), prog.t, prog.pressures, rate, f_s, rng
    )
    data["segments"] = prog.segments
    return data


def _simulate(
    desc: RobotDescription,
    effects: dict[str, Any],
    t_fine: np.ndarray,
    U_fine: np.ndarray,
    rate: float,
    f_s: float,
    rng: np.random.Generator,
) -> dict[str, Any]:
    """Simulate ``effects`` on ``desc`` driven by ``U_fine`` (T, 3) [Pa] on ``t_fine`` (1 kHz) from
    the static pose of the first pressures, sample at ``rate`` and add the noise of :data:`NOISE`."""
    from soft_model.core.integrate import TimeSettings, simulate
    from soft_model.core.model import build_model, output
    from soft_model.sysid.simulation import static_q, tip_positions

    model = build_model(desc, effects)
    duration = len(t_fine) / 1000.0
    t = np.arange(int(round(duration * rate))) / rate
    U_true = np.stack([np.interp(t, t_fine, U_fine[:, b]) for b in range(3)], axis=1)
    q0 = static_q(model, U_true[0])
    x0 = model.initial_state(q0, np.zeros(desc.nq), U_true[0])
    res = simulate(model, t_fine, U_fine, x0, t, TimeSettings(f_s=f_s))
    q_true = np.asarray(res.q)
    qd_true = np.asarray(res.qd)
    y = np.asarray(output(model, q_true), float)
    sd = np.array([NOISE["elongation"], NOISE["curvature"], NOISE["curvature"]] * desc.n_links)
    q_meas = y + rng.normal(size=y.shape) * sd
    U_meas = U_true + rng.normal(size=U_true.shape) * NOISE["pressure"]
    t_tip = np.arange(0.0, duration, 1.0 / 30.0)
    q_tip = np.stack([np.interp(t_tip, t, q_true[:, j]) for j in range(desc.nq)], axis=1)
    tip = tip_positions(model, q_tip) + rng.normal(size=(len(t_tip), 3)) * NOISE["tip"]
    return {
        "t": t,
        "U_true": U_true,
        "U_meas": U_meas,
        "q_true": q_true,
        "qd_true": qd_true,
        "q_meas": q_meas,
        "t_tip": t_tip,
        "tip_meas": tip,
        "description": desc,
        "effects": effects,
    }


def _what(hidden: str) -> str:
    return WHAT.get(hidden) or " and ".join(f"{h} drawn from the seed" for h in hidden_parts(hidden))


def write_bag(
    path: Path, data: dict[str, Any], hidden: str, kind: str, programme_name: str = "designed"
) -> None:
    """Write the simulated experiment as a contract bag (mcap) at ``path`` (replaced if it exists).

    ``programme_name`` ("designed", or "generic seed N") goes into the note and the YAML."""
    from soft_model.bags import ContractBagWriter

    if path.exists():
        shutil.rmtree(path)
    desc: RobotDescription = data["description"]
    t0_ns = 1_700_000_000_000_000_000
    note = (
        f"SIMULATED data (soft-make-bags), not a recording. Hidden effect: {hidden} ({_what(hidden)}). "
        f"Programme: {programme_name}, {kind}. True model effects: {json.dumps(data['effects'])}"
    )
    text = (
        "# "
        + note.replace("\n", " ")
        + "\n"
        + yaml.safe_dump(
            {
                "robot": desc.to_dict(),
                "simulated": True,
                "hidden_effect": hidden,
                "programme": programme_name,
                "true_effects": data["effects"],
            },
            sort_keys=False,
        )
    )
    names = desc.joint_names()
    bag = ContractBagWriter(path)
    inner = getattr(bag, "_writer", None)
    if inner is not None and hasattr(inner, "set_compression"):
        # mcap chunk compression (zstd): standard mcap, read by ros2 bag, Foxglove and soft_model.bags
        from rosbags.rosbag2 import CompressionFormat, CompressionMode

        inner.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
    with bag as w:
        if inner is not None and hasattr(inner, "set_custom_data"):
            inner.set_custom_data("simulated", "true")
            inner.set_custom_data("hidden_effect", hidden)
            inner.set_custom_data("note", note)
        w.write_description(text, t0_ns)
        t = data["t"]
        for i in range(len(t)):
            tn = t0_ns + int(round(t[i] * 1e9))
            w.write_pressures(tn, data["U_meas"][i], variance=NOISE["pressure"] ** 2)
            w.write_joint_state(tn, names, data["q_meas"][i])
            w.write_joint_state(tn, names, data["q_true"][i], data["qd_true"][i], topic="/sim/joint_states")
        for i, tt in enumerate(data["t_tip"]):
            w.write_tip(t0_ns + int(round(tt * 1e9)), data["tip_meas"][i])


def make_pair(
    out: Path, hidden: str, duration: float = 30.0, rate: float = 100.0, seed: int = 0
) -> list[Path]:
    """Write ``<out>/<hidden>_train`` and ``<out>/<hidden>_val``; returns their paths."""
    paths = []
    for kind in ("train", "val"):
        data = simulate_truth(hidden, kind, duration, rate, seed=seed)
        p = out / f"{hidden}_{kind}"
        write_bag(p, data, hidden, kind)
        paths.append(p)
    return paths


def make_generic_pair(
    out: Path, hidden: str, seed: int, duration: float | None = None, rate: float = 100.0
) -> list[Path]:
    """Write ``<out>/<hidden>_train`` and ``<out>/<hidden>_val`` of the generic programme (train
    :data:`GENERIC_DURATION` or ``duration``, val 2/3 of it), truth drawn from ``seed``."""
    paths = []
    for kind in ("train", "val"):
        d = None if duration is None else (duration if kind == "train" else max(40.0, duration * 2 / 3))
        data = simulate_generic(hidden, kind, seed, d, rate)
        p = out / f"{hidden}_{kind}"
        write_bag(p, data, hidden, kind, f"generic seed {seed}")
        paths.append(p)
    return paths


def write_readme(out: Path, effects: Sequence[str], duration: float, rate: float) -> None:
    """bags/README.md: what is hidden in each bag pair."""
    lines = [
        "# Example bags (SIMULATED)",
        "",
        "Every bag here is **simulated** (robot name ends in `_SIMULATED`; the `/robot_description`",
        "YAML and the bag metadata `custom_data` say so and name the hidden effect). They were generated",
        "offline with the core model (`soft_model.core.integrate.simulate`, implicit trapezoid at 100 Hz),",
        "i.e. they are what the simulated plant would publish for the same pressure programme, with",
        f"measurement noise like the estimator's (curvature {NOISE['curvature']} 1/m, elongation "
        f"{NOISE['elongation']}, pressure {NOISE['pressure']:.0f} Pa, tip {1000 * NOISE['tip']:.1f} mm).",
        "",
        f"Each pair: `<effect>_train` and `<effect>_val`, {duration:.0f} s at {rate:.0f} Hz (/joint_states,",
        "pressures), tip at 30 Hz, `/sim/joint_states` = ground truth. train: steps and holds of single",
        "bellows, releases into free oscillation, a growing heading sweep, a chirp, an elongation step;",
        "val: other bellows and levels,",
        "a reverse sweep, another chirp, a vacuum step.",
        "",
        "The true model of every bag is the baseline",
        "`" + json.dumps(BASELINE_PARAMS) + "`",
        "plus the hidden effect:",
        "",
        "| bags | hidden effect | true parameters | what it does |",
        "|---|---|---|---|",
    ]
    for h in effects:
        params = "-" if h == "none" else "`" + json.dumps(HIDDEN[h]) + "`"
        lines.append(f"| `{h}_train`, `{h}_val` | {h} | {params} | {WHAT[h]} |")
    lines += [
        "",
        "## Experiment design per effect",
        "",
        "The bags above use the programme described first (programme `standard`, trunk hanging down),",
        "except where an effect needs its own experiment to be told apart from the baseline (a researcher",
        "designs the experiment that exposes what is looked for; see `programme()` in",
        "`soft_model/tools/make_bags.py`):",
        "",
    ]
    for h in effects:
        if h in DESIGN_NOTES:
            lines.append(f"- `{h}`: {DESIGN_NOTES[h]}.")
    lines += [
        "",
        "These designed pairs are examples of good experiment design: each exposes one effect. A",
        "researcher whose model fails does not yet know which effect is missing, so the diagnosis is",
        "benchmarked on one **generic programme** instead (`soft-make-bags --programme generic --seed N`):",
        "what a lab runs once on a new robot. Every segment kind once, in an order and at levels drawn",
        "from the seed, then more random segments until the bag is full: a pressure staircase on one",
        "bellow, a fast step train over all bellows, a long hold then rest, a large bend released into",
        "free oscillation, a slow ramp up and down of one bellow, a heading sweep, a chirp on one bellow",
        "(up to 6-10 Hz), equal pressures on all bellows (elongation) and vacuum. Commands stay within",
        f"{LIMITS.p_min / 1e3:.0f}..{LIMITS.p_max / 1e3:.0f} kPa and pass the regulators' first-order",
        f"response ({1e3 * LIMITS.time_constant:.0f} ms); train {GENERIC_DURATION['train']:.0f} s, val "
        f"{GENERIC_DURATION['val']:.0f} s (other draws), the trunk hanging down with nothing declared.",
        "The seed also draws the true baseline (every parameter within",
        f"+-{100 * DRAW_SPREAD:.0f} % of the one above) and the hidden effect's parameters (`draw_hidden`",
        "in `soft_model/tools/make_bags.py`: e.g. a lag of 50-250 ms, a payload of 15-40 g); the truth",
        f"is integrated at {GENERIC_F_S:.0f} Hz (payload case of seed 1: its curvature is 0.006 1/m RMS",
        "from a 2 kHz run, 3 % of the noise). `--effect a+b` hides a pair of effects.",
        "`benchmarks/bench_diagnose_generic.py` runs the",
        "documented loop on it for every effect and seed (`benchmarks/results/diagnose_generic.md`).",
        "",
        "```",
        "soft-make-bags --out /tmp/g --programme generic --seed 3 --effect tip_payload",
        "```",
        "",
        "Regenerate (a few minutes; one pair with `--effect NAME`, repeatable; the README lists every",
        "pair found in the directory). The core's numerics have moved by rounding since the standard",
        "pairs were made (regenerated, their curvatures differ by ~1e-4 1/m): regenerate only the pairs",
        "you change, so that the others stay byte-identical:",
        "",
        "```",
        "soft-make-bags --out bags/",
        "soft-make-bags --out bags/ --effect radial_asymmetry",
        "```",
        "",
        "Try the loop (see docs/tutorial.md):",
        "",
        "```",
        "soft-identify bags/viscoelastic_creep_train --out /tmp/base.yaml",
        "soft-diagnose bags/viscoelastic_creep_train bags/viscoelastic_creep_val --model /tmp/base.yaml"
        " --report /tmp/report",
        "soft-identify bags/viscoelastic_creep_train --model /tmp/base.yaml --add viscoelastic_creep"
        " --out /tmp/creep.yaml",
        "soft-diagnose bags/viscoelastic_creep_val --model /tmp/base.yaml --model /tmp/creep.yaml",
        "```",
        "",
    ]
    (out / "README.md").write_text("\n".join(lines))


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``soft-make-bags``."""
    ap = argparse.ArgumentParser(prog="soft-make-bags", description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", required=True, help="output directory (e.g. bags/)")
    ap.add_argument(
        "--effect",
        action="append",
        default=None,
        help=f"hidden effect (repeatable), one of {sorted(HIDDEN)} or 'none'; default: all and none",
    )
    ap.add_argument(
        "--programme",
        choices=("designed", "generic"),
        default="designed",
        help="designed: the example bags, an experiment per effect (bags/README.md); generic: one "
        "programme for every effect, segments, levels and true parameters drawn from --seed",
    )
    ap.add_argument(
        "--duration",
        type=float,
        default=None,
        help="seconds per bag (designed: 30; generic: train 60, val 40 = 2/3 of it)",
    )
    ap.add_argument(
        "--rate", type=float, default=100.0, help="joint-state and pressure rate [Hz] (default 100)"
    )
    ap.add_argument("--seed", type=int, default=0, help="noise seed; generic: also programme and truth")
    args = ap.parse_args(argv)
    effects = args.effect or (["none"] + list(HIDDEN))
    for e in effects:
        try:
            parts = hidden_parts(e)
        except ValueError:
            print(
                f"soft-make-bags: unknown effect {e!r}, expected one of {sorted(HIDDEN)} or 'none'"
                f" (or a pair 'a+b' with --programme generic)",
                file=sys.stderr,
            )
            return 2
        if len(parts) > 1 and args.programme != "generic":
            print(
                f"soft-make-bags: --effect {e}: pairs of hidden effects need --programme generic",
                file=sys.stderr,
            )
            return 2
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    if args.programme == "generic":
        if args.duration is not None and args.duration < 60.0:
            print(
                f"soft-make-bags: --duration {args.duration}: the generic programme needs >= 60 s",
                file=sys.stderr,
            )
            return 2
        for e in effects:
            t0 = time.perf_counter()
            paths = make_generic_pair(out, e, args.seed, args.duration, args.rate)
            truth = json.dumps({h: v for h, v in draw_truth(e, args.seed).items() if h in hidden_parts(e)})
            print(
                f"{e} (seed {args.seed}, {truth}): {', '.join(str(p) for p in paths)} "
                f"({time.perf_counter() - t0:.1f} s)"
            )
        return 0
    for e in effects:
        t0 = time.perf_counter()
        paths = make_pair(out, e, args.duration or 30.0, args.rate, args.seed)
        print(f"{e}: {', '.join(str(p) for p in paths)} ({time.perf_counter() - t0:.1f} s)")
    all_effects = sorted(
        {
            p.name.rsplit("_", 1)[0]
            for p in out.iterdir()
            if p.is_dir() and (p.name.endswith("_train") or p.name.endswith("_val"))
        }
        & (set(HIDDEN) | {"none"}),
        key=lambda n: (n != "none", n),
    )
    write_readme(out, all_effects, args.duration or 30.0, args.rate)
    return 0


if __name__ == "__main__":
    sys.exit(main())
