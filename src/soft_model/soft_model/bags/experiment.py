"""A contract bag (CONTRACT section 4) as arrays: ``read_experiment``.

Messages become arrays through ``soft_model.conversions`` only. Reading is forgiving where data
can be saved and strict where it cannot, and says so in one line each (logged as a warning and
kept in ``Experiment.notes``):

- a bag cut short (recorder killed, disk full) is read up to the cut: ``bag cut at 14.2 s of
  30 s: 47 % of its messages read``;
- non-finite samples (NaN/inf) are dropped per topic, naming the topic, the count and the first
  times; the bag is refused only when less than ``MIN_VALID_FRACTION`` of a required topic is left;
- names in ``/joint_states`` that the description does not have are ignored (named);
- a missing ``/bellow<k>/pressure`` or ``/joint_states``, pressures that look like kPa (detected by
  their range), or a given description for another robot than the bag's: ``BagError``, one line.

Time base (CONTRACT section 2 and 6): every time is in seconds from the bag's first message (its
earliest receive time, ``Experiment.t0_ns``); a message's time is its ``header.stamp``, or its
receive time where the stamp is zero (and for the header-less ``/pressure/command``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from soft_model import conversions as cv
from soft_model.bags.errors import BagError
from soft_model.bags.raw import RawMessage
from soft_model.bags.reader import BagMessages, one_line, read_messages, warn
from soft_model.bags.typestore import BELLOW_RE, FLUID_PRESSURE, TOPIC_TYPES, deserialize, typestore
from soft_model.core.description import RobotDescription
from soft_model.sysid.experiment import Experiment

__all__ = ["KPA_LIKE_PEAK", "MIN_VALID_FRACTION", "Experiment", "read_experiment"]

MIN_VALID_FRACTION = 0.5
"""A required topic with fewer finite samples than this share of its messages is refused."""

KPA_LIKE_PEAK = (5.0, 250.0)
"""Peak |gauge pressure| [Pa] in this open range: the bag stores kPa (a real actuation in Pa is 1e3-1e5)."""


def _frozen(arr: np.ndarray | None) -> np.ndarray | None:
    """Mark an array read-only (an Experiment read from a bag is immutable)."""
    if arr is not None:
        arr.setflags(write=False)
    return arr


# --------------------------------------------------------------------------------------------------
# descriptions
# --------------------------------------------------------------------------------------------------
def _description_from_text(text: str, where: str) -> RobotDescription:
    """Robot description YAML (CONTRACT section 3, ``robot:`` at top or the mapping itself)."""
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise BagError(f"{where}: robot description is not valid YAML ({one_line(exc)})") from None
    if isinstance(data, Mapping) and "robot" in data:
        data = data["robot"]
    try:
        return RobotDescription.from_dict(data)
    except ValueError as exc:
        raise BagError(f"{where}: bad robot description: {one_line(exc)}") from None


def _as_description(description: RobotDescription | Mapping[str, Any]) -> RobotDescription:
    """Accept a RobotDescription or the mapping of the YAML file (with or without ``robot:``)."""
    if isinstance(description, RobotDescription):
        return description
    data = description["robot"] if "robot" in description else description
    return RobotDescription.from_dict(data)


def _robot(d: RobotDescription) -> str:
    """``'trunk1' (1 link, 3 bellows)``."""
    return f"{d.name!r} ({d.n_links} link{'s' if d.n_links != 1 else ''}, {d.n_bellows} bellows)"


def _choose_description(
    path: Path, given: RobotDescription | Mapping[str, Any] | None, text: str | None, notes: list[str]
) -> RobotDescription:
    """The description to read with: the given one (checked against the bag's) or the bag's."""
    if given is None:
        if text is None:
            raise BagError(f"no robot description: {path} has no /robot_description and none was given")
        return _description_from_text(text, f"{path}: /robot_description")
    try:
        desc = _as_description(given)
    except (ValueError, KeyError, TypeError) as exc:
        raise BagError(f"bad robot description given: {one_line(exc)}") from None
    if text is not None:
        bag = _description_from_text(text, f"{path}: /robot_description")
        if bag.joint_names() != desc.joint_names() or bag.n_bellows != desc.n_bellows:
            raise BagError(
                f"{path}: the given model is for robot {_robot(desc)}, the bag's /robot_description "
                f"is robot {_robot(bag)}"
            )
        notes.append("the given robot description replaces the bag's /robot_description")
    return desc


# --------------------------------------------------------------------------------------------------
# series with non-finite samples dropped
# --------------------------------------------------------------------------------------------------
class _Series:
    """Time-stamped rows of one topic; rows with NaN/inf are counted and dropped."""

    def __init__(self, topic: str) -> None:
        self.topic = topic
        self.t: list[int] = []
        self.rows: list[np.ndarray] = []
        self.bad_t: list[int] = []

    def add(self, t_ns: int, row: np.ndarray) -> None:
        if np.all(np.isfinite(row)):
            self.t.append(t_ns)
            self.rows.append(row)
        else:
            self.bad_t.append(t_ns)

    def __bool__(self) -> bool:
        return bool(self.t)

    def sorted(self) -> tuple[np.ndarray, np.ndarray]:
        """(t_ns sorted, rows stacked in the same order)."""
        return _sorted_series(self.t, self.rows)


def _report_dropped(topic: str, bad_t: Sequence[int], kept: int, t0_ns: int, required: bool,
                    path: Path, notes: list[str]) -> None:
    """One note on the non-finite samples of a topic; BagError if too little of a required one is left."""
    if not bad_t:
        return
    total = len(bad_t) + kept
    first = ", ".join(f"{(t - t0_ns) * 1e-9:.3f}" for t in sorted(bad_t)[:3])
    if required and kept < max(2, MIN_VALID_FRACTION * total):
        raise BagError(
            f"{path}: {topic}: {len(bad_t)} of {total} samples non-finite (first at {first} s): only "
            f"{kept} ({100.0 * kept / total:.0f} %) left, at least {100 * MIN_VALID_FRACTION:.0f} % needed"
        )
    notes.append(f"{topic}: {len(bad_t)} non-finite samples dropped of {total} (first at {first} s)")


def _msg_time(msg: Any, log_ns: int) -> int:
    """header.stamp [ns], or the receive time where the stamp is zero (CONTRACT section 2)."""
    stamp = cv.header_stamp_ns(msg)
    return stamp if stamp != 0 else log_ns


class _JointCollector:
    """Collects JointState messages; maps them onto the contract order once the names are known."""

    def __init__(self, topic: str) -> None:
        self.topic = topic
        self.t: list[int] = []
        self.rows: list[tuple[tuple[str, ...], np.ndarray, np.ndarray | None]] = []
        self.bad = 0
        self.bad_t: list[int] = []

    def add(self, msg: Any, log_ns: int) -> None:
        try:
            names, pos, vel = cv.joint_state_to_arrays(msg)
        except ValueError:
            self.bad += 1
            return
        t = _msg_time(msg, log_ns)
        if not (np.all(np.isfinite(pos)) and (vel is None or np.all(np.isfinite(vel)))):
            self.bad_t.append(t)
            return
        self.t.append(t)
        self.rows.append((tuple(names), pos, vel))

    def arrays(
        self, names: Sequence[str]
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, tuple[str, ...], set[str]]:
        """(t_ns (T,), q (T, nq), qd (T, nq) or None, measured names, unknown names)."""
        n = len(self.rows)
        q = np.full((n, len(names)), np.nan)
        qd = np.full((n, len(names)), np.nan)
        any_vel = False
        seen = np.zeros(len(names), dtype=bool)
        unknown: set[str] = set()
        known = set(names)
        cache: dict[tuple[str, ...], np.ndarray] = {}
        for i, (msg_names, pos, vel) in enumerate(self.rows):
            idx = cache.get(msg_names)
            if idx is None:
                try:
                    idx = cv.joint_index(msg_names, names)
                except ValueError:
                    idx = np.full(len(names), -1, dtype=np.int64)
                cache[msg_names] = idx
                unknown.update(n_ for n_ in msg_names if n_ not in known)
            have = idx >= 0
            q[i, have] = pos[idx[have]]
            seen |= have
            if vel is not None:
                qd[i, have] = vel[idx[have]]
                any_vel = True
        t = np.array(self.t, dtype=np.int64)
        order = np.argsort(t, kind="stable")
        measured = tuple(nm for nm, s in zip(names, seen, strict=True) if s)
        return t[order], q[order], (qd[order] if any_vel else None), measured, unknown


def _rel_s(t_ns: np.ndarray, t0_ns: int) -> np.ndarray:
    """Integer ns since epoch -> float seconds since ``t0_ns``."""
    return (t_ns - t0_ns).astype(np.float64) / cv.NS_PER_S


def _sorted_series(t: list[int], rows: list[Any]) -> tuple[np.ndarray, np.ndarray]:
    """(t_ns sorted, rows stacked in the same order)."""
    t_arr = np.array(t, dtype=np.int64)
    order = np.argsort(t_arr, kind="stable")
    return t_arr[order], np.asarray(rows, dtype=np.float64)[order]


# --------------------------------------------------------------------------------------------------
# decoding the messages
# --------------------------------------------------------------------------------------------------
@dataclass
class _Decoded:
    """Everything decoded from a bag's contract topics."""

    bellows: dict[int, _Series] = field(default_factory=dict)
    joints: _JointCollector = field(default_factory=lambda: _JointCollector("/joint_states"))
    sim: _JointCollector = field(default_factory=lambda: _JointCollector("/sim/joint_states"))
    cmd_t: list[int] = field(default_factory=list)
    cmd_raw: list[np.ndarray] = field(default_factory=list)
    tip: _Series = field(default_factory=lambda: _Series("/tip/position"))
    imu: _Series = field(default_factory=lambda: _Series("/imu/data"))
    desc_text: str | None = None
    undecodable: int = 0


def _check_types(path: Path, messages: list[RawMessage]) -> tuple[dict[str, str], dict[str, int]]:
    """(topic -> type, topic -> count); BagError for a contract topic of the wrong type."""
    topics: dict[str, str] = {}
    counts: dict[str, int] = {}
    for m in messages:
        topics.setdefault(m.topic, m.msgtype)
        counts[m.topic] = counts.get(m.topic, 0) + 1
    for topic, expected in TOPIC_TYPES.items():
        if topic in topics and topics[topic] != expected:
            raise BagError(f"{path}: topic {topic} has type {topics[topic]}, expected {expected}")
    for topic, msgtype in topics.items():
        if BELLOW_RE.match(topic) and msgtype != FLUID_PRESSURE:
            raise BagError(f"{path}: topic {topic} has type {msgtype}, expected {FLUID_PRESSURE}")
    return topics, counts


def _decode(messages: list[RawMessage]) -> _Decoded:
    """Decode the contract topics (a damaged payload is counted and skipped)."""
    out = _Decoded()
    store = typestore()
    for m in messages:
        bellow = BELLOW_RE.match(m.topic)
        if not bellow and m.topic not in TOPIC_TYPES:
            continue
        try:
            msg = deserialize(m.data, m.msgtype, store)
        except Exception:  # noqa: BLE001 - a damaged payload: skip the message, count it
            out.undecodable += 1
            continue
        if bellow:
            k = int(bellow.group(1))
            series = out.bellows.setdefault(k, _Series(m.topic))
            series.add(_msg_time(msg, m.log_time_ns), np.array([cv.fluid_pressure_to_array(msg)[0]]))
        elif m.topic == "/joint_states":
            out.joints.add(msg, m.log_time_ns)
        elif m.topic == "/sim/joint_states":
            out.sim.add(msg, m.log_time_ns)
        elif m.topic == "/pressure/command":
            out.cmd_t.append(m.log_time_ns)
            out.cmd_raw.append(np.array(msg.data, dtype=np.float64))
        elif m.topic == "/tip/position":
            out.tip.add(_msg_time(msg, m.log_time_ns), cv.point_stamped_to_array(msg))
        elif m.topic == "/imu/data":
            imu = cv.imu_to_arrays(msg)
            out.imu.add(_msg_time(msg, m.log_time_ns), np.concatenate([imu.quat_xyzw, imu.gyro, imu.acc]))
        elif m.topic == "/robot_description":
            out.desc_text = cv.string_data(msg)
    return out


def _pressures(path: Path, dec: _Decoded, nb: int, t0_ns: int, unit: str,
               notes: list[str]) -> tuple[np.ndarray, np.ndarray]:
    """(t_ns of bellow 1, pressures (T, nb) [Pa]) with the other bellows interpolated onto bellow 1."""
    for k in range(1, nb + 1):
        series = dec.bellows.get(k)
        if series is None or (not series and not series.bad_t):
            raise BagError(f"missing required topic: {path} has no {cv.bellow_topic(k)} messages")
        _report_dropped(series.topic, series.bad_t, len(series.t), t0_ns, True, path, notes)
    extra = sorted(k for k in dec.bellows if k > nb)
    if extra:
        notes.append(f"ignored pressure topics of bellows {extra} (the description has {nb} bellows)")
    base_ns, p1 = dec.bellows[1].sorted()
    pressures = np.empty((base_ns.shape[0], nb))
    pressures[:, 0] = p1[:, 0]
    for k in range(2, nb + 1):
        tk, pk = dec.bellows[k].sorted()
        if tk.shape == base_ns.shape and np.array_equal(tk, base_ns):
            pressures[:, k - 1] = pk[:, 0]
        else:
            pressures[:, k - 1] = np.interp(base_ns.astype(np.float64), tk.astype(np.float64), pk[:, 0])
    return base_ns, _pressure_unit(path, pressures, unit, notes)


def _pressure_unit(path: Path, pressures: np.ndarray, unit: str, notes: list[str]) -> np.ndarray:
    """Pressures in Pa; BagError when Pa is expected but the range says kPa."""
    if unit == "kPa":
        notes.append("pressures read as kPa (pressure_unit='kPa') and converted to Pa")
        return pressures * 1e3
    if unit != "Pa":
        raise ValueError(f"pressure_unit: got {unit!r}, expected 'Pa' or 'kPa'")
    peak = float(np.max(np.abs(pressures))) if pressures.size else 0.0
    lo, hi = KPA_LIKE_PEAK
    if lo < peak < hi:
        raise BagError(
            f"{path}: /bellow<k>/pressure peaks at {peak:.4g}, which looks like kPa (CONTRACT: gauge "
            "pressure in Pa; an actuation in Pa peaks at 1e3-1e5): record Pa, or read with "
            "pressure_unit='kPa'"
        )
    return pressures


def _commands(dec: _Decoded, nb: int, notes: list[str]) -> tuple[np.ndarray, np.ndarray]:
    """(t_ns, commands (Tc, nb)); invalid commands (NaN, wrong length) kept as NaN rows."""
    commands = np.full((len(dec.cmd_raw), nb), np.nan)
    bad = 0
    for i, row in enumerate(dec.cmd_raw):
        try:
            commands[i] = cv.pressure_command_to_array(row, nb)
        except cv.CommandError:
            bad += 1
    if bad:
        notes.append(f"{bad} invalid /pressure/command messages kept as NaN rows")
    return _sorted_series(dec.cmd_t, list(commands))


def _optional(dec: _Decoded, desc: RobotDescription, t0_ns: int, path: Path,
              notes: list[str]) -> dict[str, Any]:
    """The optional signals (commands, tip, IMU, simulated states) as Experiment fields."""
    kwargs: dict[str, Any] = {}
    if dec.cmd_t:
        t_c, commands = _commands(dec, desc.n_bellows, notes)
        kwargs.update(t_cmd=_rel_s(t_c, t0_ns), commands=commands)
    _report_dropped("/tip/position", dec.tip.bad_t, len(dec.tip.t), t0_ns, False, path, notes)
    if dec.tip:
        t_t, tip = dec.tip.sorted()
        kwargs.update(t_tip=_rel_s(t_t, t0_ns), tip=tip)
    _report_dropped("/imu/data", dec.imu.bad_t, len(dec.imu.t), t0_ns, False, path, notes)
    if dec.imu:
        t_i, imu = dec.imu.sorted()
        kwargs.update(t_imu=_rel_s(t_i, t0_ns), imu_quat=imu[:, 0:4].copy(),
                      imu_gyro=imu[:, 4:7].copy(), imu_acc=imu[:, 7:10].copy())
    _report_dropped("/sim/joint_states", dec.sim.bad_t, len(dec.sim.t), t0_ns, False, path, notes)
    if dec.sim.rows:
        ts_ns, sq, sqd, _, _ = dec.sim.arrays(desc.joint_names())
        kwargs.update(t_sim=_rel_s(ts_ns, t0_ns), sim_q=sq, sim_qd=sqd)
    return {k: (_frozen(v) if isinstance(v, np.ndarray) else v) for k, v in kwargs.items()}


def read_experiment(
    path: str | Path,
    description: RobotDescription | Mapping[str, Any] | None = None,
    *,
    pressure_unit: str = "Pa",
) -> Experiment:
    """Read a contract bag into arrays.

    Args:
        path: rosbag2 directory (or a bare ``.mcap``/``.db3`` file).
        description: robot description to use; when None, the bag's ``/robot_description``.
            When given, it wins over the bag's if both describe the same robot (same joints and
            bellows; a note records it), else BagError.
        pressure_unit: ``"Pa"`` (CONTRACT) or ``"kPa"`` for a bag recorded in kPa (converted).

    Returns:
        ``sysid.experiment.Experiment`` with the time bases of the module docstring. Every note is also logged as
        one warning line.

    Raises:
        BagError: one line, for a missing path, something that is not a bag, an unreadable bag, a
            missing required topic (``/bellow<k>/pressure`` for every bellow, ``/joint_states``),
            too few finite samples, kPa-like pressures, no or a mismatching robot description.
    """
    path = Path(path)
    src: BagMessages = read_messages(path)
    notes = list(src.notes)
    if not src.messages:
        raise BagError(f"empty bag: {path} has no readable messages")
    topics, counts = _check_types(path, src.messages)
    t0_ns = min(m.log_time_ns for m in src.messages)
    dec = _decode(src.messages)
    if dec.undecodable:
        notes.append(f"{dec.undecodable} messages could not be decoded and were skipped")
    desc = _choose_description(path, description, dec.desc_text, notes)
    base_ns, pressures = _pressures(path, dec, desc.n_bellows, t0_ns, pressure_unit, notes)

    joints = dec.joints
    if not joints.rows and not joints.bad_t:
        raise BagError(f"missing required topic: {path} has no /joint_states messages")
    _report_dropped("/joint_states", joints.bad_t, len(joints.t), t0_ns, True, path, notes)
    names = desc.joint_names()
    tq_ns, q, qd, measured, unknown = joints.arrays(names)
    if unknown:
        notes.append(f"/joint_states names not in the description ignored: {sorted(unknown)} "
                     f"(the description {desc.name!r} has {names})")
    if joints.bad:
        notes.append(f"{joints.bad} malformed /joint_states messages skipped")
    if not measured:
        raise BagError(f"{path}: /joint_states carries none of the joints {names}")
    kwargs = _optional(dec, desc, t0_ns, path, notes)
    for note in notes[len(src.notes):]:
        warn(f"{path}: {note}")
    return Experiment(
        name=path.name,
        path=path,
        description=desc,
        t0_ns=int(t0_ns),
        t_p=_frozen(_rel_s(base_ns, t0_ns)),
        pressures=_frozen(pressures),
        t_q=_frozen(_rel_s(tq_ns, t0_ns)),
        q=_frozen(q),
        qd=_frozen(qd),
        measured_joints=measured,
        topics=dict(topics),
        message_counts=dict(counts),
        truncated=src.truncated,
        notes=tuple(notes),
        **kwargs,
    )
