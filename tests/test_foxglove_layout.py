"""docs/foxglove/cpt.json: a Foxglove layout whose panels read topics cpt publishes (no drift from topics.py)."""

from __future__ import annotations

import json
import re
from pathlib import Path

from cpt_ros import topics as T

LAYOUT = Path(__file__).resolve().parents[1] / "docs" / "foxglove" / "cpt.json"


def _panels(node) -> list[str]:
    return [node] if isinstance(node, str) else _panels(node["first"]) + _panels(node["second"])


def test_layout_panels_exist_and_read_only_cpt_topics():
    layout = json.loads(LAYOUT.read_text())
    panels = _panels(layout["layout"])
    assert sorted(panels) == sorted(layout["configById"]), "every panel in the tree is configured, and only those"
    kinds = {p.split("!")[0] for p in panels}
    assert {"3D", "Plot", "RawMessages", "Image"} <= kinds
    cpt = {T.absolute(t) for t in vars(T).values() if isinstance(t, str) and re.fullmatch(r"[a-z_/]+", t)}
    cfg = layout["configById"]
    used = set(cfg["3D!cpt_map"]["topics"])
    used |= {p["value"].split(".")[0] for k, c in cfg.items() if k.startswith("Plot!") for p in c["paths"]}
    used |= {c["imageMode"]["imageTopic"] for k, c in cfg.items() if k.startswith("Image!")}
    used.add(cfg["RawMessages!cpt_behavior"]["topicPath"].split(".")[0])
    assert used <= cpt, f"not cpt topics: {sorted(used - cpt)}"
    assert {T.absolute(T.MARKERS), T.absolute(T.SIM_FILAMENTS), "/sensors/fluorometer", "/cpt/siz",
            "/cpt/active_behavior", "/camera/image_raw", "/cpt/verification/mask"} <= used
    assert cfg["3D!cpt_map"]["followTf"] == "map"
    assert cfg["3D!cpt_map"]["topics"][T.absolute(T.SIM_FILAMENTS)]["colorField"] == "concentration"
