"""``python -m soft_model.tools.tf_view BAG [-o frames.png] [--at S]``: the TF tree of a bag, and a picture.

Prints every edge of the bag's ``/tf`` and ``/tf_static`` (parent -> child, static or moving, how many
transforms, the rate) and, with ``-o``, draws the frames at ``--at`` seconds into the bag (axes of
every frame: x red, y green, z blue, 1 cm) with the ``/robot_markers`` backbone nearest in time: what
Foxglove's 3D panel shows from the same bag, for a machine without a display. Exit status 1 when the
bag has no TF.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from soft_model.bags import BagError, deserialize, read_messages


@dataclass
class Edge:
    """One parent -> child edge: its transforms over time (stamp [s], (4, 4) pose of child in parent)."""

    parent: str
    child: str
    static: bool
    stamps: list[float] = field(default_factory=list)
    poses: list[np.ndarray] = field(default_factory=list)

    def at(self, t: float) -> np.ndarray:
        """The transform with the stamp nearest to t [s]."""
        return self.poses[int(np.argmin(np.abs(np.asarray(self.stamps) - t)))]


def read_tf(bag: str | Path) -> tuple[dict[str, Edge], list[tuple[float, np.ndarray]], float]:
    """Edges by child frame, the backbones of ``/robot_markers`` (stamp [s], (n, 3) [m]), bag start [s]."""
    edges: dict[str, Edge] = {}
    backbones: list[tuple[float, np.ndarray]] = []
    msgs = read_messages(bag).messages
    t0 = min((m.log_time_ns for m in msgs), default=0) * 1e-9
    for m in msgs:
        if m.topic in ("/tf", "/tf_static"):
            for tr in deserialize(m.data, m.msgtype).transforms:
                e = edges.setdefault(tr.child_frame_id, Edge(tr.header.frame_id, tr.child_frame_id, False))
                e.static = e.static or m.topic == "/tf_static"
                T = np.eye(4)
                q = tr.transform.rotation
                T[:3, :3] = Rotation.from_quat([q.x, q.y, q.z, q.w]).as_matrix()
                p = tr.transform.translation
                T[:3, 3] = (p.x, p.y, p.z)
                e.stamps.append(tr.header.stamp.sec + 1e-9 * tr.header.stamp.nanosec)
                e.poses.append(T)
        elif m.topic == "/robot_markers":
            for mk in deserialize(m.data, m.msgtype).markers:
                if mk.ns == "backbone" and len(mk.points):
                    pts = np.array([(p.x, p.y, p.z) for p in mk.points])
                    backbones.append((mk.header.stamp.sec + 1e-9 * mk.header.stamp.nanosec, pts))
    return edges, backbones, t0


def tree_text(edges: dict[str, Edge]) -> str:
    """The tree as indented text, roots first."""
    children: dict[str, list[Edge]] = {}
    for e in edges.values():
        children.setdefault(e.parent, []).append(e)
    roots = sorted({e.parent for e in edges.values()} - set(edges))
    lines: list[str] = []

    def walk(frame: str, depth: int) -> None:
        for e in sorted(children.get(frame, []), key=lambda x: x.child):
            span = (max(e.stamps) - min(e.stamps)) if len(e.stamps) > 1 else 0.0
            rate = f"{(len(e.stamps) - 1) / span:6.1f} Hz" if span > 0 else "static" if e.static else "once"
            lines.append(f"{'  ' * depth}{e.parent} -> {e.child}  ({len(e.stamps)} transforms, {rate})")
            walk(e.child, depth + 1)

    for r in roots:
        walk(r, 0)
    return "\n".join(lines)


def pose_in(edges: dict[str, Edge], frame: str, root: str, t: float) -> np.ndarray | None:
    """Pose (4, 4) of ``frame`` in ``root`` at t [s] by chaining the edges; None if not connected."""
    T = np.eye(4)
    seen = 0
    while frame != root:
        e = edges.get(frame)
        if e is None or seen > len(edges):
            return None
        T = e.at(t) @ T
        frame, seen = e.parent, seen + 1
    return T


def render(
    edges: dict[str, Edge], backbones: list[tuple[float, np.ndarray]], t: float, out: Path, t0: float = 0.0
) -> None:
    """Draw every frame connected to ``soft_base`` at stamp t [s] (and the backbone) into ``out``;
    the title gives t - t0 (the time into the bag)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(6.4, 6.4))
    ax = fig.add_subplot(projection="3d")
    pts = [np.zeros(3)]
    for child in sorted(edges):
        T = pose_in(edges, child, "soft_base", t)
        if T is None or child.startswith("camera"):
            continue  # the camera is ~0.3 m away: it would shrink the robot to a dot
        o = T[:3, 3]
        pts.append(o)
        for k, c in enumerate("rgb"):
            a = o + 0.01 * T[:3, k]
            ax.plot(*zip(o, a, strict=True), color=c, lw=2)
        ax.text(*o, f" {child}", fontsize=7)
    if backbones:
        _, bb = min(backbones, key=lambda b: abs(b[0] - t))
        ax.plot(bb[:, 0], bb[:, 1], bb[:, 2], color="#3399ff", lw=6, alpha=0.5, label="/robot_markers")
        pts.extend(bb)
    for k, c in enumerate("rgb"):
        ax.plot(*zip(np.zeros(3), 0.02 * np.eye(3)[k], strict=True), color=c, lw=3)
    ax.text(0, 0, 0, "soft_base ", fontsize=8, ha="right")
    P = np.array(pts)
    mid, half = (P.max(0) + P.min(0)) / 2, max(float(np.ptp(P, axis=0).max()) / 2, 0.02) * 1.2
    ax.set_xlim(mid[0] - half, mid[0] + half)
    ax.set_ylim(mid[1] - half, mid[1] + half)
    ax.set_zlim(mid[2] - half, mid[2] + half)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.set_title(f"TF of the bag, {t - t0:.2f} s after its first transform")
    ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=110)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit status (1: no TF in the bag or unreadable bag)."""
    ap = argparse.ArgumentParser(prog="tf_view", description=__doc__.split("\n")[0])
    ap.add_argument("bag")
    ap.add_argument("-o", "--output", help="PNG of the frames")
    ap.add_argument("--at", type=float, default=-1.0, help="seconds into the bag (default: the end)")
    args = ap.parse_args(argv)
    try:
        edges, backbones, _ = read_tf(args.bag)
    except BagError as exc:
        print(f"tf_view: {exc}", file=sys.stderr)
        return 1
    if not edges:
        print(f"tf_view: {args.bag}: no /tf or /tf_static", file=sys.stderr)
        return 1
    print(tree_text(edges))
    if args.output:
        stamps = [s for e in edges.values() if not e.static for s in e.stamps] or [0.0]
        t = max(stamps) if args.at < 0 else min(stamps) + args.at
        render(edges, backbones, t, Path(args.output), t0=min(stamps))
        print(f"tf_view: frames {t - min(stamps):.3f} s after the first transform -> {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
