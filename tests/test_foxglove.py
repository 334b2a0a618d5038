"""Live view: a Foxglove WebSocket client (the protocol, spoken here with `websockets`) watches a lockstep
`cpt launch --foxglove`; the mission's result equals the in-process runner's (the view is read-only).

Talks to 127.0.0.1 only. Messages are decoded with the schema the server advertised (as the Foxglove
app does), not with the installed classes, so a wrong or incomplete schema fails here.
"""

from __future__ import annotations

import json
import math
import socket
import struct
import subprocess
import sys
import time
from pathlib import Path

import pytest

from cpt_bringup import procs
from cpt_ros.waits import DEADLINE_S, wait_until

pytestmark = pytest.mark.graph
CPT = [sys.executable, "-m", "cpt_bringup.cli.main"]
SUBPROTOCOL = "foxglove.sdk.v1"  # foxglove-sdk's name for the Foxglove WebSocket protocol (was foxglove.websocket.v1)
OP_MESSAGE_DATA, OP_TIME = 0x01, 0x02


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _listening_addresses(port: int) -> set[str]:
    """Local addresses of the TCP sockets listening on ``port`` (Linux /proc/net/tcp{,6})."""
    out = set()
    for f, width in (("/proc/net/tcp", 8), ("/proc/net/tcp6", 32)):
        try:
            lines = Path(f).read_text().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            local, state = line.split()[1], line.split()[3]
            addr, p = local.split(":")
            if state == "0A" and int(p, 16) == port:  # 0A = LISTEN
                out.add(addr if len(addr) == width else "?")
    return out


def _wait_for_port(port: int, launch: subprocess.Popen) -> None:
    def accepts() -> bool:
        try:
            socket.create_connection(("127.0.0.1", port), timeout=1).close()
            return True
        except OSError:
            return False

    wait_until(accepts, "the Foxglove server accepting a connection", lambda: time.sleep(0.2), procs=[launch],
               detail=lambda: launch.communicate()[1][-2000:] if launch.poll() is not None else "")


def test_foxglove_client_sees_channels_and_decodes_odom_and_markers(ros_domain, tmp_path):
    from mcap_ros2._dynamic import generate_dynamic
    from websockets.sync.client import connect

    port = _free_port()
    bag = tmp_path / "run.mcap"
    launch = subprocess.Popen(CPT + ["launch", "--seed", "2", "--json", "--domain", str(ros_domain),
                                     "--foxglove", str(port), "--timeout", "200",
                                     "--run-dir", str(tmp_path / "run"), "--record", str(bag)], stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True, env=procs.ros_env(ros_domain))
    try:
        _wait_for_port(port, launch)
        with connect(f"ws://127.0.0.1:{port}", subprotocols=[SUBPROTOCOL], open_timeout=5, max_size=None) as ws:
            assert ws.subprotocol == SUBPROTOCOL
            assert _listening_addresses(port) == {"0100007F"}, "the server must listen on 127.0.0.1 only"
            infos, channels = [], {}

            def announcement():  # one frame; binary ones (time, data) may come before the channels are complete
                frame = ws.recv(timeout=DEADLINE_S)
                if isinstance(frame, str):
                    msg = json.loads(frame)
                    if msg["op"] == "serverInfo":
                        infos.append(msg)
                    elif msg["op"] == "advertise":
                        channels.update({c["topic"]: c for c in msg["channels"]})

            wait_until(lambda: {"/nav/odom", "/cpt/markers", "/tf", "/tf_static"} <= channels.keys(),
                       "the channels advertised", announcement, detail=lambda: f"so far: {sorted(channels)}")
            assert infos and "time" in infos[-1]["capabilities"]
            for topic, schema in (("/nav/odom", "nav_msgs/msg/Odometry"), ("/cpt/markers", "visualization_msgs/msg/MarkerArray"),
                                  ("/tf", "tf2_msgs/msg/TFMessage"), ("/tf_static", "tf2_msgs/msg/TFMessage")):
                c = channels[topic]
                assert (c["encoding"], c["schemaName"], c["schemaEncoding"]) == ("cdr", schema, "ros2msg"), c
            assert "MSG: geometry_msgs/Pose" in channels["/nav/odom"]["schema"]  # the whole definition, as in a bag
            decode = {t: generate_dynamic(channels[t]["schemaName"], channels[t]["schema"])[channels[t]["schemaName"]]
                      for t in ("/nav/odom", "/cpt/markers")}
            ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                {"id": 1, "channelId": channels["/nav/odom"]["id"]}, {"id": 2, "channelId": channels["/cpt/markers"]["id"]}]}))
            odoms, markers, times = [], [], []

            def data():  # one frame: time or a subscribed message
                frame = ws.recv(timeout=DEADLINE_S)
                if isinstance(frame, str):
                    return
                if frame[0] == OP_TIME:
                    times.append(struct.unpack_from("<Q", frame, 1)[0])
                elif frame[0] == OP_MESSAGE_DATA:
                    sub, log_time = struct.unpack_from("<IQ", frame, 1)
                    m = decode["/nav/odom" if sub == 1 else "/cpt/markers"](frame[13:])
                    (odoms if sub == 1 else markers).append((log_time, m))

            wait_until(lambda: len(odoms) >= 20 and markers, "20 odometry messages and markers", data,
                       detail=lambda: (len(odoms), len(markers)))
        stamps = [o.header.stamp.sec * 10**9 + o.header.stamp.nanosec for _, o in odoms]
        assert stamps == sorted(stamps) and stamps[-1] > stamps[0]  # ticks go forward
        for _, o in odoms:
            assert (o.header.frame_id, o.child_frame_id) == ("map", "base_link")
            p = o.pose.pose.position
            assert 0.0 <= p.x <= 100.0 and -50.0 <= p.y <= 50.0, (p.x, p.y)  # the paper's area
        assert times and max(times) >= 120 * 10**9  # the server broadcasts sim time (after the 120 s spin-up)
        latest = markers[-1][1].markers
        assert latest[0].action == 3  # DELETEALL: each array is the whole picture
        by_ns = {m.ns: m for m in latest[1:]}
        assert {"vehicle", "home"} <= by_ns.keys()
        home = [m for m in latest if m.ns == "home" and m.type == 1][0].pose.position  # CUBE at home
        assert (home.x, home.y) == (80.0, -30.0)
        assert by_ns["vehicle"].header.frame_id == "base_link" and by_ns["vehicle"].frame_locked

        out, err = launch.communicate(timeout=240)
        assert launch.returncode == 0, err[-2000:]
    finally:
        if launch.poll() is None:
            procs.stop(launch)
    launched = json.loads(out)
    mission = subprocess.run(CPT + ["mission", "--seed", "2", "--json"], capture_output=True, text=True, timeout=120)
    assert mission.returncode == 0, mission.stderr
    ref = json.loads(mission.stdout)
    for key in ("outcome", "t_declare_s", "t_d_s", "t_mission_s", "lcdp_count"):
        assert launched[key] == ref[key], key
    assert math.dist(launched["declared"], ref["declared"]) <= 1e-9
    # the recording opens ready to look at: frames, markers, the plume; and cpt renders it
    from cpt_bag.reader import BagReader

    topics = BagReader(bag).topics
    assert {"/tf", "/tf_static", "/cpt/markers", "/sim/filaments", "/sim/flow"} <= topics.keys()
    assert topics["/tf"].type == "tf2_msgs/msg/TFMessage" and topics["/tf"].count > 100
    # the cloverleaf: Reacquire-Plume's own plan (cpt/plan/<layer>), drawn by the viz node as petals
    reader = BagReader(bag)
    plans = [m for _, m in reader.deserialized(["/cpt/plan/reacquire_plume"])]
    assert any(len(p.poses) > 8 for p in plans), [len(p.poses) for p in plans]
    petals = [m for _, arr in BagReader(bag).deserialized(["/cpt/markers"]) for m in arr.markers if m.ns == "petals"]
    assert petals and max(len(m.points) for m in petals) > 8
    png = tmp_path / "run.png"
    r = subprocess.run(CPT + ["bag", "render", str(bag), "--png", str(png)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_foxglove_port_in_use_is_one_line_exit_2(ros_domain):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        for args in (["launch", "--seed", "1", "--domain", str(ros_domain), "--foxglove", str(port)],
                     ["view", "--port", str(port)]):
            r = subprocess.run(CPT + args, capture_output=True, text=True, timeout=60, env=procs.ros_env(ros_domain))
            assert r.returncode == 2, r.stderr
            assert len(r.stderr.strip().splitlines()) == 1 and "in use" in r.stderr, r.stderr
