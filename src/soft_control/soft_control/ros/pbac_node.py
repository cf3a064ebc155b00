"""Executable ``pbac``: passivity-based adaptive controller (or a baseline) as a ROS 2 node.

Subscribes ``/joint_states`` (contract names; velocity optional, else a filtered difference),
``/reference`` (``trajectory_msgs/JointTrajectory``, or ``sensor_msgs/JointState`` with
``reference_type:=joint_state``), ``/robot_description`` (transient local, used when
``model_file`` is empty) and ``/pbac/reset`` (``std_msgs/String``: ``""``/``fault`` clears a
latched fault, ``estimates`` resets the estimates, ``all`` both). Publishes, from a timer at
``rate_hz``: ``/pressure/command`` (``std_msgs/Float64MultiArray`` [Pa]); every
``monitor_every`` ticks ``/pbac/parameters`` (``Float64MultiArray``, one layout dim per
parameter, label = parameter name), ``/pbac/error`` (``JointState``: position e = q - q_d,
velocity e_dot, effort tau), ``/pbac/reference`` (``JointState``: q_d, qd_d, effort qdd_d)
and ``/pbac/status`` (``diagnostic_msgs/DiagnosticArray``). See docs/control.md.

Safety: no valid ``/joint_states`` for ``state_timeout`` s, or NaN/inf in it, latches a fault:
zero pressure is published until a reset (topic, or parameter ``reset:=true``) and a new state.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from typing import Any

import numpy as np

USAGE = """usage: pbac [--ros-args -p law:=pbac|pd_gravity|computed_torque -p model_file:=MODEL.yaml ...]

Passivity-based adaptive controller of a pneumatic soft manipulator (seed eq. 3.53-3.55).
Topics: /joint_states, /reference, /robot_description -> /pressure/command, /pbac/parameters,
/pbac/error, /pbac/reference, /pbac/status; reset: /pbac/reset (std_msgs/String) or -p reset:=true.
Example config: config/pbac.yaml (section pbac: ros__parameters:). Parameters:
"""

try:  # the parameter helper of soft_model (H5); plain dataclass defaults otherwise
    from soft_model.ros.params import declare_and_read, describe, param
except ImportError:  # pragma: no cover - fallback when soft_model.ros is absent
    declare_and_read = None  # type: ignore[assignment]
    describe = None  # type: ignore[assignment]

    def param(default: Any, description: str, **_: Any) -> Any:  # type: ignore[no-redef]
        """Field with a default (no descriptor metadata)."""
        import dataclasses

        return dataclasses.field(default=default)


@dataclass(frozen=True)
class PbacParams:
    """Parameters of the ``pbac`` node (declared with descriptors)."""

    law: str = param("pbac", "control law", choices=("pbac", "pd_gravity", "computed_torque"))
    rate_hz: float = param(250.0, "controller timer rate", unit="Hz", range=(10.0, 2000.0))
    rt_priority: int = param(0, "run the controller process with SCHED_FIFO at this priority (0: normal; "
                             "needs CAP_SYS_NICE or an rtprio limit)", range=(0, 99))
    model_file: str = param(
        "", "model file YAML (robot + effects); empty: /robot_description + baseline guesses")
    adapt: tuple[str, ...] = param(("stiffness", "payload"), "estimated parameters: groups or full names")
    Lambda: tuple[float, ...] = param((3.0, 3.0, 3.0), "Lambda per joint of a link (or nq values)",
                                      unit="1/s", range=(0.0, 1e4))
    kp: tuple[float, ...] = param((0.5, 5e-5, 5e-5), "K_p per joint of a link (or nq values)",
                                  unit="J | N m^3", range=(0.0, 1e6))
    kd: tuple[float, ...] = param((0.0, 1e-5, 1e-5), "K_d per joint of a link (or nq values)",
                                  unit="J s | N m^3 s", range=(0.0, 1e6))
    kpi: tuple[float, ...] = param((-1.0,), "adaptation rate per parameter; [-1]: kpi_relative * theta0^2",
                                   unit="theta^2/W")
    kpi_relative: float = param(10.0, "automatic adaptation rate K_pi,i = kpi_relative * theta0_i^2",
                                unit="1/W", range=(0.0, 1e12))
    ct_omega: float = param(10.0, "computed torque: natural frequency", unit="rad/s", range=(0.01, 1e4))
    ct_zeta: float = param(1.0, "computed torque: damping ratio", range=(0.01, 100.0))
    u_min: float = param(-60e3, "lowest gauge pressure command", unit="Pa", range=(-101325.0, 1e6))
    u_max: float = param(100e3, "highest gauge pressure command", unit="Pa", range=(-101325.0, 1e6))
    compensation: str = param("desired", "model terms at the measured state (seed) or at the reference",
                              choices=("state", "desired"))
    composite_gain: float = param(
        0.0, "composite / concurrent-learning adaptation gain k_c (0: the seed's gradient law, eq. 3.55)",
        unit="J/(Pa^2 s^2)", range=(0.0, 1e6))
    composite_size: int = param(40, "slots of the concurrent-learning history stack", range=(1, 1000))
    composite_window: int = param(
        12, "control periods averaged per stack point (noisy measured velocities: 10-20)", range=(1, 10000))
    freeze_when_saturated: bool = param(True, "anti-windup: no adaptation while a pressure is clipped")
    state_timeout: float = param(0.1, "fault when no valid state for this long", unit="s", range=(1e-3, 10.0))
    velocity_cutoff_hz: float = param(20.0, "low-pass of the differentiated position (no velocity in state)",
                                      unit="Hz", range=(0.1, 1000.0))
    reference: str = param("setpoint", "built-in reference until a /reference message arrives",
                           choices=("setpoint", "circle_3_61", "tip_circle", "topic"))
    reference_type: str = param("trajectory", "message type on /reference",
                                choices=("trajectory", "joint_state"))
    setpoint: tuple[float, ...] = param((0.0, 0.0, 0.0), "set-point per link (or nq values)",
                                        unit="- | 1/m")
    eps0: float = param(0.01, "eq. 3.61 mean elongation", range=(-0.5, 1.0))
    eps_amp: float = param(0.01, "eq. 3.61 elongation amplitude", range=(0.0, 1.0))
    kappa_amp: float = param(30.0, "eq. 3.61 curvature amplitude", unit="1/m", range=(0.0, 1e3))
    omega: float = param(1.0, "angular frequency of the circles", unit="rad/s", range=(0.0, 100.0))
    tip_center: tuple[float, ...] = param((0.0, 0.0, 0.06), "tip circle centre in soft_base", unit="m")
    tip_radius: float = param(0.01, "tip circle radius", unit="m", range=(0.0, 1.0))
    ramp_time: float = param(2.0, "smooth blend from the measured state into the reference", unit="s",
                             range=(0.0, 100.0))
    monitor_every: int = param(5, "publish estimates, error, status every n controller ticks",
                               range=(1, 10000))
    reset: bool = param(False, "set true to clear a latched fault (writable)", read_only=False)


def _per_joint(values: tuple[float, ...], nq: int, what: str) -> np.ndarray:
    """Expand 3 values per link (or nq values) to (nq,)."""
    v = np.asarray(values, dtype=float)
    if v.size == nq:
        return v
    if v.size == 3 and nq % 3 == 0:
        return np.tile(v, nq // 3)
    if v.size == 1:
        return np.full(nq, float(v[0]))
    raise ValueError(f"parameter {what}: got {v.size} values, expected 1, 3 (per link) or {nq}")


def load_model_text(text: str, description_only: bool = False) -> Any:
    """Build a ``SoftModel`` from YAML text: a model file, or (description_only) a robot description.

    A bare description gets the baseline effects with their initial guesses (CONTRACT sec. 5).
    """
    import yaml

    from soft_model.core.description import RobotDescription
    from soft_model.core.effects import BASELINE, REGISTRY
    from soft_model.core.model import build_model

    data = yaml.safe_load(text)
    if not isinstance(data, dict):
        raise ValueError("model: expected a YAML mapping")
    robot = data.get("robot", data)
    desc = RobotDescription.from_dict(robot)
    effects = data.get("effects") if not description_only else None
    if not effects:
        effects = {n: REGISTRY[n].initial_guess(desc).to_params() for n in BASELINE}
    return build_model(desc, effects)


def build_controller(model: Any, p: PbacParams) -> Any:
    """The law of ``p.law`` on ``model`` with the node's gains."""
    from soft_control.core.baselines import ComputedTorque, CTGains, PDGains, PDGravity
    from soft_control.core.core_model import CoreControlModel
    from soft_control.core.pbac import PBAC, CompositeSettings, PBACGains, PressureLimits

    adapt = tuple(a for a in p.adapt if a)
    cm = CoreControlModel(model, adapt if p.law == "pbac" else adapt)
    nq = cm.nq
    limits = PressureLimits.uniform(cm.n_u, p.u_min, p.u_max)
    if p.law == "pd_gravity":
        return PDGravity(cm, PDGains(_per_joint(p.kp, nq, "kp"), _per_joint(p.kd, nq, "kd")), limits)
    if p.law == "computed_torque":
        return ComputedTorque(cm, CTGains(np.full(nq, p.ct_omega), np.full(nq, p.ct_zeta)), limits)
    th0 = cm.theta_nominal()
    if len(p.kpi) == 1 and p.kpi[0] < 0:
        kpi = p.kpi_relative * th0**2
    else:
        kpi = np.asarray(p.kpi, dtype=float)
        if kpi.size != th0.size:
            raise ValueError(
                f"parameter kpi: got {kpi.size} values, expected {th0.size} ({cm.param_names()})")
    gains = PBACGains(_per_joint(p.Lambda, nq, "Lambda"), _per_joint(p.kp, nq, "kp"),
                      _per_joint(p.kd, nq, "kd"), kpi)
    return PBAC(cm, gains, limits, freeze_when_saturated=p.freeze_when_saturated,
                compensation=p.compensation,
                composite=CompositeSettings(gain=p.composite_gain, size=p.composite_size,
                                            window=p.composite_window))


def _make_node() -> Any:
    """The node (rclpy and the messages are imported here, after ``--help``)."""
    from soft_control.ros._pbac_ros import PbacNode

    return PbacNode(PbacParams)


def main(argv: list[str] | None = None) -> int:
    """Entry point: prints usage on --help (before rclpy.init), else spins the node.

    ``argv`` includes the program name (default ``sys.argv``); ``-h`` / ``--help`` is honoured
    anywhere after it. A ``ValueError`` (at start or while spinning) exits 2 with one line; zero
    pressure is published on every exit after the node started.
    """
    from soft_model.ros.node_main import ExitOn, run_node

    args = list(sys.argv if argv is None else argv)
    usage = lambda: USAGE + (describe(PbacParams) if describe is not None else "")  # noqa: E731
    return run_node("pbac", _make_node, usage, args[1:], cleanup=lambda node: node.shutdown_safe(),
                    errors=(ExitOn((ValueError,), 2, during_spin=True),), help_anywhere=True,
                    prog=args[0] if args else None)


if __name__ == "__main__":
    sys.exit(main())
