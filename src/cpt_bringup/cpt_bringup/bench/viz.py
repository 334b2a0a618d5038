"""Visualisation benchmark: what cpt_viz_node and a watched Foxglove view cost a lockstep mission.

``viz_overhead`` = relative slow-down of the graph with cpt_viz_node (the default, nobody
watching) against ``--no-viz``; ``foxglove_overhead`` = relative slow-down of the default graph when
``--foxglove`` serves it and a WebSocket client (on 127.0.0.1) is subscribed to /nav/odom, /tf,
/cpt/markers and /sim/filaments for the whole mission; ``live_view_overhead`` = that watched view
against no view at all (``--no-viz``): the figure the live view is bounded by (15 %). The three
configurations run the same fixed-length mission (graph_realtime_factor's) in turn, the order
rotated each rep so none always runs first; each figure is the ratio of the configurations' median
wall times (the per-rep ratios are listed too: on a shared 2-core machine single runs vary by
±30 %, so only a median says anything). ``*_cpu_overhead``: the same ratios of the graph's summed
CPU seconds (the run folders' cpu_seconds.json, start-up included), far less noisy than wall time.
``viz_cpu_share`` = the viz node's CPU seconds / the whole graph's.
"""

from __future__ import annotations

import json
import os
import socket
import tempfile
import threading
import time
from pathlib import Path

KEYS = ["viz_overhead", "foxglove_overhead", "live_view_overhead"]
WATCHED = ("/nav/odom", "/tf", "/cpt/markers", "/sim/filaments")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def watch(port: int, stop: threading.Event, counts: dict) -> None:
    """A Foxglove client: subscribe to ``WATCHED`` as soon as they are advertised, count the messages."""
    from websockets.sync.client import connect

    while not stop.is_set():
        try:
            socket.create_connection(("127.0.0.1", port), timeout=0.5).close()
            break
        except OSError:
            time.sleep(0.05)
    if stop.is_set():
        return
    with connect(f"ws://127.0.0.1:{port}", subprotocols=["foxglove.sdk.v1"], max_size=None) as ws:
        subscribed: set[str] = set()
        while not stop.is_set():
            try:
                frame = ws.recv(timeout=0.2)
            except TimeoutError:
                continue
            except Exception:  # noqa: BLE001 - the graph went down at the end of the mission
                return
            if isinstance(frame, str):
                msg = json.loads(frame)
                if msg.get("op") == "advertise":
                    subs = [{"id": c["id"], "channelId": c["id"]} for c in msg["channels"]
                            if c["topic"] in WATCHED and c["topic"] not in subscribed]
                    subscribed |= {c["topic"] for c in msg["channels"] if c["topic"] in WATCHED}
                    if subs:
                        ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
            elif frame[0] == 0x01:
                counts["messages"] = counts.get("messages", 0) + 1


def run(quick: bool) -> dict:
    from cpt_bringup.graph import run_graph
    from cpt_mission.scenario import load_scenario
    from cpt_ros import discovery

    os.environ.update(discovery.settings())
    t_mission = 60.0 if quick else 200.0
    scenario = load_scenario("paper", [f"t_max={t_mission}", "declare.n_dec=1000"])
    walls: dict[str, list[float]] = {"no_viz": [], "viz": [], "foxglove": []}
    cpus: dict[str, list[float]] = {k: [] for k in walls}
    received, cpu_share = [], []
    reps = 2 if quick else 7
    with tempfile.TemporaryDirectory(prefix="cpt-bench-viz-") as d:
        tmp = Path(d)
        for rep in range(reps):
            configs = list(walls)
            for cfg in configs[rep % 3:] + configs[:rep % 3]:
                fox, stop, counts, client = None, threading.Event(), {}, None
                if cfg == "foxglove":
                    fox = ("127.0.0.1", _free_port())
                    client = threading.Thread(target=watch, args=(fox[1], stop, counts), daemon=True)
                    client.start()
                result, run_dir = run_graph(scenario, 11, run_dir=tmp / f"{cfg}{rep}", log=lambda m: None,
                                            mission_timeout=600, viz=cfg != "no_viz", foxglove=fox)
                cpu = json.loads((run_dir / "cpu_seconds.json").read_text())
                cpus[cfg].append(sum(cpu.values()))
                if cfg == "viz":
                    cpu_share.append(cpu.get("viz", 0.0) / max(sum(cpu.values()), 1e-9))
                stop.set()
                if client is not None:
                    client.join(5)
                    received.append(counts.get("messages", 0))
                walls[cfg].append(result["wall_s"])
    from statistics import median

    viz = [a / b - 1.0 for a, b in zip(walls["viz"], walls["no_viz"], strict=True)]
    fox = [a / b - 1.0 for a, b in zip(walls["foxglove"], walls["viz"], strict=True)]
    live = [a / b - 1.0 for a, b in zip(walls["foxglove"], walls["no_viz"], strict=True)]
    med = {k: median(v) for k, v in walls.items()}
    cpu = {k: median(v) for k, v in cpus.items()}
    return {
        "viz_overhead": med["viz"] / med["no_viz"] - 1.0,
        "foxglove_overhead": med["foxglove"] / med["viz"] - 1.0,
        "live_view_overhead": med["foxglove"] / med["no_viz"] - 1.0,
        "live_view_overhead_runs": [round(v, 3) for v in live],
        "viz_cpu_overhead": cpu["viz"] / cpu["no_viz"] - 1.0,
        "live_view_cpu_overhead": cpu["foxglove"] / cpu["no_viz"] - 1.0,
        "viz_overhead_runs": [round(v, 3) for v in viz],
        "foxglove_overhead_runs": [round(v, 3) for v in fox],
        "viz_cpu_share": median(cpu_share),
        "viz_mission_wall_s": med["viz"],
        "viz_no_viz_wall_s": med["no_viz"],
        "viz_foxglove_wall_s": med["foxglove"],
        "viz_foxglove_client_messages": min(received) if received else 0,
        "viz_load_1min": os.getloadavg()[0],
    }
