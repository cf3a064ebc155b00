"""Separating experiment: the input that tells models apart which explain the same data equally.

When two fitted models (the baseline that absorbed a lag in its damping, and the baseline plus
the lag) reproduce the recordings within noise, the data cannot tell which physics is right. This
module searches a library of test inputs within the regulators' limits (narrow-band chirps per
bellow, large steps per bellow released into free oscillation, elongation steps, vacuum) for the
one where the models' predicted measurements differ most, measured in units of the measurement
noise, and says it in words ("a 6 Hz chirp on bellow 2 tells them apart").

Shapes: pressures (T, n_bellows) [Pa]; predictions (T, nq) in the joints' units; noise (nq,).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

INPUT_RATE = 1000.0
"""Sample rate [Hz] of the test inputs."""

OUTPUT_RATE = 100.0
"""Sample rate [Hz] at which the predictions are compared (a contract /joint_states rate)."""


@dataclass(frozen=True)
class ProgrammeLimits:
    """What an experiment may command: the robot's working range within the regulators' limits.

    Attributes:
        p_min, p_max: commanded pressure range [Pa] (gauge); the regulators of
            config/drivers/pressure_regulators.yaml clamp at +-100 kPa, the thesis trunk bends to
            about 0.7 rad at 50 kPa and its bellows are not made for more than -20 kPa of vacuum.
        time_constant: first-order response of the regulators [s] (config: 0.05 s).
        f_max: highest chirp frequency [Hz] (above about 3 Hz the regulators' response lowers
            the chirp's amplitude).
    """

    p_min: float = -20e3
    p_max: float = 50e3
    time_constant: float = 0.05
    f_max: float = 10.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.p_min) and math.isfinite(self.p_max) and self.p_min < 0 < self.p_max):
            raise ValueError(f"p_min, p_max: got {self.p_min}, {self.p_max}, expected p_min < 0 < p_max")
        if not self.time_constant > 0:
            raise ValueError(f"time_constant: got {self.time_constant}, expected > 0 s")
        if not self.f_max > 0:
            raise ValueError(f"f_max: got {self.f_max}, expected > 0 Hz")


LIMITS = ProgrammeLimits()
"""Limits of the generic programme and of the separating-experiment search."""


def regulator_response(cmd: np.ndarray, time_constant: float, rate: float = INPUT_RATE) -> np.ndarray:
    """Measured pressure (T, n) [Pa]: the command (T, n) through a first-order regulator, starting
    settled at the first command."""
    out = np.empty_like(cmd, dtype=float)
    a = 1.0 - math.exp(-1.0 / (rate * time_constant))
    y = np.array(cmd[0], dtype=float)
    for i in range(len(cmd)):
        y += a * (cmd[i] - y)
        out[i] = y
    return out


@dataclass(frozen=True)
class ProbeInput:
    """One test input: ``kind`` "chirp" (narrow band ``f0``-``f1`` [Hz]), "step" (``level`` held
    for half the duration, then released into free oscillation), "elongation" (equal ``level`` on
    all bellows) or "vacuum"; on ``bellows`` (0-based); ``duration`` [s] including 0.5 s of rest."""

    kind: str
    bellows: tuple[int, ...]
    level: float
    f0: float = 0.0
    f1: float = 0.0
    duration: float = 4.0

    def __post_init__(self) -> None:
        if self.kind not in ("chirp", "step", "elongation", "vacuum"):
            raise ValueError(f"kind: got {self.kind!r}, expected chirp, step, elongation or vacuum")
        if not self.duration > 1.0:
            raise ValueError(f"duration: got {self.duration}, expected > 1 s")

    def describe(self) -> str:
        """The input in words, bellows numbered from 1 as on the robot."""
        on = ", ".join(str(b + 1) for b in self.bellows)
        kpa = abs(self.level) / 1000.0
        if self.kind == "chirp":
            return (
                f"a {0.5 * (self.f0 + self.f1):.0f} Hz chirp ({self.f0:.1f}-{self.f1:.1f} Hz, "
                f"{kpa:.0f} kPa) on bellow {on}"
            )
        if self.kind == "step":
            return f"a {kpa:.0f} kPa step on bellow {on}, held {0.5 * self.duration:.1f} s and released"
        if self.kind == "elongation":
            return f"equal {kpa:.0f} kPa steps on all bellows"
        return f"{kpa:.0f} kPa of vacuum on all bellows"

    def command(self, n_bellows: int, rate: float = INPUT_RATE) -> tuple[np.ndarray, np.ndarray]:
        """(t (T,) [s], commanded pressures (T, n_bellows) [Pa]), 0.5 s of rest first."""
        t = np.arange(int(round(self.duration * rate))) / rate
        u = np.zeros((len(t), n_bellows))
        tt = t - 0.5
        on = tt >= 0
        if self.kind == "chirp":
            d = self.duration - 0.5
            ph = 2 * math.pi * (self.f0 * tt + 0.5 * (self.f1 - self.f0) / d * tt**2)
            sig = np.where(on, self.level * 0.5 * (1 - np.cos(ph)), 0.0)
        else:
            sig = np.where(on & (tt < 0.5 * self.duration), self.level, 0.0)
        for b in self.bellows:
            u[:, b] = sig
        return t, u


def probe_inputs(n_bellows: int, limits: ProgrammeLimits = LIMITS) -> list[ProbeInput]:
    """The searched inputs within ``limits``: narrow-band chirps (centres 1, 2, 4, 6, 8 Hz up to
    ``f_max``, +-25 %) and large steps on each bellow, elongation steps and vacuum on all."""
    amp = 0.4 * limits.p_max
    out: list[ProbeInput] = []
    for b in range(n_bellows):
        for fc in (1.0, 2.0, 4.0, 6.0, 8.0):
            if 1.25 * fc <= limits.f_max:
                out.append(ProbeInput("chirp", (b,), amp, 0.75 * fc, 1.25 * fc, 4.0))
        out.append(ProbeInput("step", (b,), 0.9 * limits.p_max, duration=4.0))
    every = tuple(range(n_bellows))
    out.append(ProbeInput("elongation", every, 0.8 * limits.p_max, duration=4.0))
    out.append(ProbeInput("vacuum", every, limits.p_min, duration=4.0))
    return out


def predict(model: Any, inp: ProbeInput, limits: ProgrammeLimits = LIMITS, f_s: float = 200.0) -> np.ndarray:
    """Predicted measurement (T, nq) of ``model`` at :data:`OUTPUT_RATE` for ``inp`` (through the
    regulators' response), from rest."""
    from soft_model.core.integrate import TimeSettings, simulate
    from soft_model.core.model import output
    from soft_model.core.statics import equilibrium

    n_b = sum(lk.bellows for lk in model.description.links)
    t, cmd = inp.command(n_b)
    u = regulator_response(np.clip(cmd, limits.p_min, limits.p_max), limits.time_constant)
    q0 = np.asarray(getattr(equilibrium(model, u[0]), "q", np.zeros(model.description.nq)), float)
    x0 = model.initial_state(q0, np.zeros_like(q0), u[0])
    t_out = np.arange(int(inp.duration * OUTPUT_RATE)) / OUTPUT_RATE
    res = simulate(model, t, u, x0, t_out, TimeSettings(f_s=f_s))
    return np.asarray(output(model, np.asarray(res.q)), float)


def separation(a: np.ndarray, b: np.ndarray, noise: np.ndarray) -> float:
    """RMS over time and signals of the difference of two predictions (T, nq) in units of the
    measurement noise (nq,) (signals without a noise figure are left out)."""
    ok = np.isfinite(noise) & (noise > 0)
    d = (a[:, ok] - b[:, ok]) / noise[ok]
    return float(np.sqrt(np.mean(d * d))) if d.size else 0.0


SEPARATES = 0.5
"""RMS prediction difference [noise std] from which a probe tells two models apart."""


@dataclass(frozen=True)
class SeparatingExperiment:
    """The input that separates competing models best: ``input``; ``separation`` is the smallest
    over model pairs of the RMS prediction difference in noise units; ``text`` says it."""

    input: ProbeInput
    separation: float
    text: str

    def to_json(self) -> str:
        return self.text


def separating_experiment(
    models: Mapping[str, Any],
    noise: np.ndarray,
    limits: ProgrammeLimits = LIMITS,
    f_s: float = 200.0,
    inputs: Sequence[ProbeInput] | None = None,
) -> SeparatingExperiment:
    """Search ``inputs`` (default :func:`probe_inputs`) for the one where the predictions of
    ``models`` (name -> fitted SoftModel, at least two) differ most (the worst-separated pair).

    Args:
        models: the competing fitted models.
        noise: (nq,) measurement noise std of each joint signal (diagnose's noise estimate).
        limits: the regulators' limits for the inputs.
        f_s: integrator rate [Hz] of the predictions.
    """
    if len(models) < 2:
        raise ValueError(f"models: got {len(models)}, expected at least two to separate")
    first = next(iter(models.values()))
    n_b = sum(lk.bellows for lk in first.description.links)
    cands = list(inputs) if inputs is not None else probe_inputs(n_b, limits)
    best: tuple[float, ProbeInput] | None = None
    for inp in cands:
        pred = {n: predict(m, inp, limits, f_s) for n, m in models.items()}
        s = min(separation(pred[x], pred[y], noise) for x, y in itertools.combinations(pred, 2))
        if best is None or s > best[0]:
            best = (s, inp)
    assert best is not None
    s, inp = best
    # 0.5 noise std RMS over the 400 samples of a 4 s probe: a chi-square of 100 between the models
    verdict = "tells them apart" if s >= SEPARATES else "separates them best, though hardly beyond noise"
    return SeparatingExperiment(
        inp, s, f"{inp.describe()} {verdict} (predictions differ by {s:.1f}x the measurement noise)"
    )


def parameter_contrast(candidate: str, cand_params: Mapping[str, Any], base_params: Mapping[str, Any]) -> str:
    """The competing explanations in words: the candidate's fitted parameters and how the model's
    own parameters differ without it ("an actuator_lag time_constant 0.08 s, or rayleigh_damping
    r_kappa 3.1x larger").

    Args:
        candidate: effect name.
        cand_params: effect -> parameters of the model with the candidate (refitted).
        base_params: effect -> parameters of the model without it (refitted).
    """
    own = cand_params.get(candidate, {})
    parts = []
    for p, v in own.items():
        arr = np.asarray(_numbers(v), float)
        if arr.size:
            parts.append(f"{p} {np.array2string(arr, precision=3, separator=', ')}")
    text = f"{candidate} ({', '.join(parts) or 'fitted'})"
    moved = []
    for eff, params in base_params.items():
        for p, v in params.items():
            a = np.asarray(_numbers(v), float)
            b = np.asarray(_numbers(cand_params.get(eff, {}).get(p, v)), float)
            if a.shape != b.shape or not a.size:
                continue
            with np.errstate(divide="ignore", invalid="ignore"):
                r = np.abs(a) / np.abs(b)
            r = r[np.isfinite(r) & (r > 0)]
            if r.size:
                f = float(r[np.argmax(np.abs(np.log(r)))])
                if abs(math.log(f)) > math.log(1.5):
                    moved.append((abs(math.log(f)), f"{eff}.{p} {f:.1f}x {'larger' if f > 1 else 'smaller'}"))
    moved.sort(reverse=True)
    alt = ", ".join(m for _, m in moved[:2]) or "the model's own parameters"
    return f"{text} or {alt} without it explain the data equally"


def _numbers(v: Any) -> list[float]:
    """Flatten nested lists / mappings of numbers."""
    if isinstance(v, Mapping):
        return [x for k in sorted(v) for x in _numbers(v[k])]
    if isinstance(v, (list, tuple, np.ndarray)):
        return [x for e in v for x in _numbers(e)]
    try:
        return [float(v)]
    except (TypeError, ValueError):
        return []
