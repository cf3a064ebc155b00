"""The shipped Foxglove and PlotJuggler layouts plot only topics that the graph publishes."""

from __future__ import annotations

import json
import re
import xml.etree.ElementTree as ET
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _published() -> set[str]:
    """Topics of the "publishes" column of docs/ros_graph.md's node table, bellows 1..3 (the trunk)."""
    topics: set[str] = set()
    rows = [r for r in (ROOT / "docs" / "ros_graph.md").read_text().splitlines() if r.startswith("| `")]
    for row in rows:
        cells = [c.strip() for c in row.strip("|").split("|")]
        for name in re.findall(r"`(/?[a-z][a-z0-9_<>/]*)`", cells[3]):  # absolute or node-relative
            name = "/" + name.lstrip("/")
            if "<k>" in name:
                topics.update(name.replace("<k>", str(k)) for k in (1, 2, 3))
            else:
                topics.add(name)
    if any(r.startswith("| `pbac`") for r in rows):  # pbac's private topics (~/*): error, reference
        topics.update({"/pbac/error", "/pbac/reference"})
    topics.update({"/camera/camera/color/image_raw"})  # the camera plug-in's
    return topics


def _topic_of(path: str, known: set[str]) -> str | None:
    """The longest published topic that ``path`` (a topic + field path) starts with."""
    hits = [t for t in known if path == t or path.startswith(t + "/") or path.startswith(t + ".")]
    return max(hits, key=len) if hits else None


def test_layout_topics_are_published_by_the_graph() -> None:
    known = _published()
    assert {"/joint_states", "/model/joint_states", "/bellow2/pressure", "/tf", "/robot_markers"} <= known
    fox = json.loads((ROOT / "layouts" / "soft_graph.foxglove.json").read_text())
    paths = [p["value"] for c in fox["configById"].values() for p in c.get("paths", [])]
    paths += [t for c in fox["configById"].values() for t in c.get("topics", {})]
    paths += [c["topicToRender"] for c in fox["configById"].values() if "topicToRender" in c]
    curves = [c.get("name") for c in ET.parse(ROOT / "layouts" / "soft_graph.plotjuggler.xml").iter("curve")]
    assert len(paths) > 20 and len(curves) > 20
    missing = sorted(p for p in paths + curves if _topic_of(p, known) is None)
    assert not missing, f"layouts plot topics the graph does not publish: {missing}"
    # every panel of the Foxglove layout tree exists in configById
    ids = re.findall(r'"([A-Za-z0-9]+![A-Za-z0-9_]+)"', json.dumps(fox["layout"]))
    assert ids and set(ids) <= set(fox["configById"])
