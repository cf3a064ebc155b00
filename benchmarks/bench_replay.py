"""Wall-clock accuracy of ``soft-bag play`` (moved out of CI: it depends on the machine, not the player).

Run: ``nice python benchmarks/bench_replay.py [--runs N]`` from the repository root (venv active).
Writes ``benchmarks/results/replay.json`` and ``benchmarks/results/replay.md``.

Per run: 600 JointStates with a 1:2:3 period pattern (4 ms mean) are published over DDS, recorded
with ``soft-bag record``, played back with ``soft-bag play --rt-priority 20 --report`` while a
listener records receive times and a SCHED_FIFO sleep loop on each CPU logs the VM's stalls
(``tests/_dds.py stalls``). Figures: receive-time error of the replayed stream against the bag
(median, p95, p99, max [ms]), the player's own send error (``sent - due`` of ``--report``), the
number of messages more than 1 ms off and how many of them fall outside any measured stall.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"
sys.path.insert(0, str(ROOT / "tests"))
import _dds  # noqa: E402


def _run(tmp: Path) -> dict[str, Any]:
    """One record-and-replay; returns the figures of the module docstring."""
    from rosbags.rosbag2 import Reader

    procs = _dds.Procs(tmp, _dds.dds_env(tmp))
    bag, out, report = tmp / "rec", tmp / "got.json", tmp / "play.json"
    cpus = sorted(__import__("os").sched_getaffinity(0))
    try:
        rec = procs.start(
            "record", [_dds.PY, "-m", "soft_model.tools.bag_cli", "record", "-o", str(bag), "/joint_states"]
        )
        pub = procs.start("pub", [_dds.PY, str(_dds.HERE / "_dds.py"), "pattern", "600", "0.004"])
        pub.wait(60)
        time.sleep(0.3)
        procs.stop(rec, signal.SIGTERM)
        listen = procs.start(
            "listen",
            [
                _dds.PY,
                str(_dds.HERE / "_dds.py"),
                "listen",
                str(out),
                "14",
                "/joint_states:sensor_msgs/msg/JointState",
            ],
        )
        _dds.wait_for(lambda: "listening" in procs.log("listen"), 10)
        probes = [
            procs.start(
                f"stalls{c}",
                [_dds.PY, str(_dds.HERE / "_dds.py"), "stalls", str(tmp / f"stalls{c}.json"), "15", str(c)],
            )
            for c in cpus
        ]
        play = procs.start(
            "play",
            [
                _dds.PY,
                "-m",
                "soft_model.tools.bag_cli",
                "play",
                str(bag),
                "--wait-for-subscribers",
                "10",
                "--delay",
                "1.0",
                "--rt-priority",
                "20",
                "--report",
                str(report),
            ],
        )
        play.wait(60)
        listen.wait(60)
        for p in probes:
            p.wait(60)
    finally:
        procs.stop_all()
    with Reader(bag) as r:
        bag_t = np.array([t for c, t, _d in r.messages() if c.topic == "/joint_states"], dtype=np.int64)
    recv = np.array(
        [rt for topic, rt, _st, _h in json.loads(out.read_text()) if topic == "/joint_states"], dtype=np.int64
    )
    rep = json.loads(report.read_text())
    n = min(len(bag_t), len(recv))
    err = ((recv[:n] - recv[0]) - (bag_t[:n] - bag_t[0])) * 1e-6
    err -= np.median(err)
    send = (np.array(rep["sent_ns"]) - np.array(rep["due_ns"])) * 1e-6
    stalls = np.array(
        [s for c in cpus for s in json.loads((tmp / f"stalls{c}.json").read_text())], dtype=np.int64
    ).reshape(-1, 2)
    late = np.flatnonzero(np.abs(err) > 1.0)
    unexplained = 0
    for i in late:
        due = recv[i] - int(err[i] * 1e6)
        hit = (stalls[:, 0] <= recv[i] + 1_000_000) & (stalls[:, 0] + stalls[:, 1] >= due - 1_000_000)
        unexplained += int(not hit.any())
    return {
        "messages": int(n),
        "lost": int(len(bag_t) - len(recv)),
        "median_abs_ms": float(np.median(np.abs(err))),
        "p95_ms": float(np.percentile(np.abs(err), 95)),
        "p99_ms": float(np.percentile(np.abs(err), 99)),
        "max_ms": float(np.abs(err).max()),
        "send_p99_ms": float(np.percentile(send, 99)),
        "send_max_ms": float(send.max()),
        "late_over_1ms": int(late.size),
        "unexplained_over_1ms": unexplained,
        "probe_stalls": int(len(stalls)),
        "load1": float(__import__("os").getloadavg()[0]),
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=3)
    args = ap.parse_args()
    rows = []
    for i in range(args.runs):
        with tempfile.TemporaryDirectory() as d:
            rows.append(_run(Path(d)))
        print(f"run {i + 1}/{args.runs}: {rows[-1]}", flush=True)
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "replay.json").write_text(json.dumps(rows, indent=1))
    keys = [
        "messages",
        "lost",
        "median_abs_ms",
        "p95_ms",
        "p99_ms",
        "max_ms",
        "send_p99_ms",
        "late_over_1ms",
        "unexplained_over_1ms",
        "probe_stalls",
        "load1",
    ]
    lines = [
        "# soft-bag play: wall-clock accuracy",
        "",
        "`nice python benchmarks/bench_replay.py "
        f"--runs {args.runs}` ({time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())})",
        "",
        "| run | " + " | ".join(keys) + " |",
        "|" + "---|" * (len(keys) + 1),
    ]
    for i, r in enumerate(rows, 1):
        lines.append(
            f"| {i} | "
            + " | ".join(f"{r[k]:.3g}" if isinstance(r[k], float) else str(r[k]) for k in keys)
            + " |"
        )
    (RESULTS / "replay.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
