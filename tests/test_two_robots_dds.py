"""Two namespaced robots in one DDS graph (plant + estimator + pbac + state_publisher each), no crosstalk.

Every node uses node-relative names (docs/ros_graph.md, "TF, namespaces and layouts"): started with
``-r __ns:=/r1`` / ``/r2`` and no other remap, robot 1's controller bends it towards +x
(set-point kappa_x = 10 1/m), robot 2's towards +y (kappa_y = 10 1/m). If a robot heard the other's
commands or states, its truth (``/rN/sim/joint_states``) would not bend its own way only; the graph
itself must show one publisher per robot topic, in that robot's namespace; ``/tf`` carries both
robots' frames under their ``frame_prefix``.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import yaml

import _dds

CONFIG = _dds.ROOT / "config"
ROBOTS = {"r1": [0.01, 10.0, 0.0], "r2": [0.01, 0.0, 10.0]}

_PROBE = r'''
import json, sys, time
import rclpy
from sensor_msgs.msg import JointState
from tf2_msgs.msg import TFMessage
rclpy.init(); node = rclpy.create_node("probe")
truth = {r: [] for r in ("r1", "r2")}
frames = set()
for r in truth:
    node.create_subscription(
        JointState, f"/{r}/sim/joint_states", lambda m, r=r: truth[r].append(list(m.position)), 50)
node.create_subscription(
    TFMessage, "/tf", lambda m: frames.update(t.child_frame_id for t in m.transforms), 50)
t_end = time.monotonic() + float(sys.argv[2])
while time.monotonic() < t_end:
    rclpy.spin_once(node, timeout_sec=0.05)
graph = {}
for r in truth:
    for t in ("pressure/command", "joint_states", "robot_description", "bellow1/pressure", "imu/data"):
        infos = node.get_publishers_info_by_topic(f"/{r}/{t}")
        graph[f"/{r}/{t}"] = sorted(f"{i.node_namespace}/{i.node_name}" for i in infos)
root_topics = ("/joint_states", "/pressure/command", "/robot_description")
root = {t: len(node.get_publishers_info_by_topic(t)) for t in root_topics}
res = {"truth": {r: v[-20:] for r, v in truth.items()}, "n": {r: len(v) for r, v in truth.items()},
       "frames": sorted(frames), "graph": graph, "root": root}
open(sys.argv[1], "w").write(json.dumps(res))
rclpy.try_shutdown()
'''


def _namespaced(params: str, tmp: Path) -> Path:
    """The shipped params file keyed ``/**/<node>`` (a key ``plant:`` applies only to ``/plant``)."""
    data = yaml.safe_load((CONFIG / params).read_text())
    out = tmp / f"ns_{params}"
    out.write_text(yaml.safe_dump({f"/**/{k}": v for k, v in data.items()}))
    return out


def _node(module: str, ns: str, params: Path | None, *extra: str) -> list[str]:
    cmd = [_dds.PY, "-m", module, "--ros-args", "-r", f"__ns:=/{ns}"]
    if params:
        cmd += ["--params-file", str(params)]
    for e in extra:
        cmd += ["-p", e]
    return cmd


def test_two_namespaced_robots_do_not_talk_to_each_other(tmp_path: Path) -> None:
    procs = _dds.Procs(tmp_path, _dds.dds_env(tmp_path))
    out = tmp_path / "probe.json"
    script = tmp_path / "probe.py"
    script.write_text(_PROBE)
    plant, est, pbac = (_namespaced(f, tmp_path) for f in ("plant.yaml", "estimator.yaml", "pbac.yaml"))
    try:
        for ns, sp in ROBOTS.items():
            # a light plant (250 Hz) and a forgiving state timeout: two robots share 2 loaded cores here
            light = ("rate_hz:=250.0", "publish_rate_hz:=100.0", "imu_rate_hz:=100.0", "markers_rate_hz:=0.0")
            procs.start(f"{ns}_plant", _node("soft_model.ros.plant_node", ns, plant, *light))
            no_camera = ("use_camera:=false", "rate_hz:=50.0")
            procs.start(f"{ns}_estimator", _node("soft_perception.ros.estimator_node", ns, est, *no_camera))
            ctl = ("rate_hz:=100.0", "state_timeout:=0.5", "latch_after:=5.0", f"setpoint:={sp}")
            procs.start(f"{ns}_pbac", _node("soft_control.ros.pbac_node", ns, pbac, *ctl))
            tf = (f"frame_prefix:={ns}/", "max_rate_hz:=10.0")
            procs.start(f"{ns}_tf", _node("soft_model.ros.state_publisher_node", ns, None, *tf))
        probe = procs.start("probe", [_dds.PY, str(script), str(out), "22"])
        assert probe.wait(90) == 0, procs.log("probe")
        for name, p in procs.procs:
            assert p.poll() is None or name == "probe", f"{name} exited: " + procs.log(name)[-2000:]
    finally:
        procs.stop_all()
    res = json.loads(out.read_text())
    logs = "".join(procs.log(f"{ns}_pbac")[-800:] for ns in ROBOTS)
    # the graph: each robot topic has exactly its own robot's publisher; nothing in the root namespace
    g = res["graph"]
    for ns in ROBOTS:
        assert g[f"/{ns}/pressure/command"] == [f"/{ns}/pbac"], g
        assert g[f"/{ns}/joint_states"] == [f"/{ns}/estimator"], g
        assert g[f"/{ns}/robot_description"] == [f"/{ns}/plant"], g
        assert g[f"/{ns}/bellow1/pressure"] == [f"/{ns}/plant"], g
    assert res["root"] == {"/joint_states": 0, "/pressure/command": 0, "/robot_description": 0}, res["root"]
    assert {"r1/link1_tip", "r2/link1_tip"} <= set(res["frames"]), res["frames"]
    # behaviour: each robot bends its own way (truth, last samples), the other curvature stays small
    assert min(res["n"].values()) > 50, res["n"]
    k1 = np.mean(res["truth"]["r1"], axis=0)
    k2 = np.mean(res["truth"]["r2"], axis=0)
    print("r1 truth", k1, "r2 truth", k2)
    assert k1[1] > 3.0 and abs(k1[2]) < 0.5 * k1[1], (k1, logs)
    assert k2[2] > 3.0 and abs(k2[1]) < 0.5 * k2[2], (k2, logs)
