"""Clean shutdown of every node: SIGINT or SIGTERM at any moment (importing, starting, mid-mission)
gives exit 0 and no traceback, in one process per node and composed; a launcher whose node exits
with a traceback exits non-zero."""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from cpt_bringup import graph as G
from cpt_bringup import procs
from cpt_ros.waits import DEADLINE_S, wait_until

pytestmark = pytest.mark.graph
TRACEBACK = "Traceback (most recent call last)"
#: every node type a graph runs: the obstacles scenario with the plume map, the geofence, the
#: verification visit, the viz node and the recorder
SETS = ["behaviors.plume_map.enabled=true", "behaviors.geofence.enabled=true", "mission.visit_declared=true",
        "t_max=120"]


def _graph(tmp: Path, domain: int, composed: bool, monkeypatch) -> G.Graph:
    from cpt_mission.scenario import load_scenario

    scenario = load_scenario("obstacles", SETS)
    params = G.node_parameters

    def autostart(*a, **kw):  # the simulator starts by itself: no launcher node in this process
        out = params(*a, **kw)
        out["sim"]["autostart"] = True
        return out

    monkeypatch.setattr(G, "node_parameters", autostart)
    # composed: with a live view too (the viz node and the Foxglove bridge in one process)
    return G.Graph(scenario, 3, tmp, domain, record=str(tmp / "run.mcap"), composed=composed,
                   foxglove=("127.0.0.1", 0) if composed else None)


def _stop_at_random_moments(g: G.Graph, keys: list[str], rng: random.Random, window: float) -> dict[str, str]:
    """Start the graph and stop each of ``keys`` once, at a random moment of the first ``window`` s."""
    g.start()
    t0 = time.monotonic()
    plan = sorted((rng.uniform(0.0, window), k, rng.choice((signal.SIGINT, signal.SIGTERM))) for k in keys)
    how = {}
    for at, key, sig in plan:
        time.sleep(max(0.0, at - (time.monotonic() - t0)))
        proc = g.procs[key]
        if proc.poll() is None:
            proc.send_signal(sig)
            how[key] = f"{signal.Signals(sig).name} at {at:.2f} s"
    end = time.monotonic() + DEADLINE_S  # for a hang: a stop's time is no claim of this test
    for key in keys:
        try:
            g.procs[key].wait(timeout=max(0.1, end - time.monotonic()))
        except subprocess.TimeoutExpired:
            pass
    alive = [f"{k} ({how[k]})" for k in keys if g.procs[k].poll() is None and k in how]
    assert not alive, f"still running {DEADLINE_S:g} s after their one signal: {alive}"
    return how


def _assert_clean(g: G.Graph, codes: dict, how: dict) -> None:
    for key, code in codes.items():
        log = g.logs[key].read_text(errors="replace")
        assert TRACEBACK not in log, f"{key} ({how.get(key, 'stopped at the end')}):\n{log[-3000:]}"
        assert code == 0, f"{key} ({how.get(key, 'stopped at the end')}) exited {code}:\n{log[-2000:]}"


def test_every_node_stops_cleanly_at_random_moments(ros_domain, tmp_path, monkeypatch):
    """20 stops: two graphs of 12 node processes, 10 of them stopped each, at random moments of the
    first 8 s (an interpreter still importing, a node starting, a lockstep mission running), the
    signal drawn between SIGINT and SIGTERM; the rest are stopped by the launcher's teardown."""
    seed = int(os.environ.get("CPT_SHUTDOWN_SEED", random.randrange(1 << 30)))
    rng = random.Random(seed)
    print(f"CPT_SHUTDOWN_SEED={seed}")
    for round_ in range(2):
        g = _graph(tmp_path / f"round{round_}", ros_domain, False, monkeypatch)
        keys = [s.key for s in g.specs]
        assert len(keys) == 12, keys
        victims = rng.sample(keys, 10)
        try:
            how = _stop_at_random_moments(g, victims, rng, window=8.0)
        finally:
            codes = g.stop()
        _assert_clean(g, codes, {k: f"{v}, CPT_SHUTDOWN_SEED={seed}" for k, v in how.items()})


def test_composed_process_stops_cleanly_at_random_moments(ros_domain, tmp_path, monkeypatch):
    """The composed process (every mission node) and the live view's process (viz + Foxglove bridge),
    stopped by SIGINT/SIGTERM while starting or mid-mission: exit 0, no traceback (the arbiter's
    hand-back runs inside it)."""
    seed = int(os.environ.get("CPT_SHUTDOWN_SEED", random.randrange(1 << 30)))
    rng = random.Random(seed)
    print(f"CPT_SHUTDOWN_SEED={seed}")
    for round_, window in enumerate((1.5, 8.0)):
        g = _graph(tmp_path / f"round{round_}", ros_domain, True, monkeypatch)
        assert [k for k, _ in g.units()] == ["composed", "viz", "recorder"]
        try:
            how = _stop_at_random_moments(g, ["composed", "viz"], rng, window=window)
        finally:
            codes = g.stop()
        _assert_clean(g, codes, how)


def test_a_node_that_exits_with_a_traceback_is_a_fault(tmp_path):
    """The launcher's check (``Graph.faults``): a traceback in a node's log or a non-zero exit is
    reported even when the process is gone by the teardown; a clean exit is not, nor is a teardown
    its watchdog ended (``Graph.stuck_teardowns`` reports that one)."""
    from cpt_mission.scenario import load_scenario

    g = G.Graph(load_scenario("paper"), 1, tmp_path, 150)
    codes = {}
    stuck = ("import ctypes; from cpt_ros import node, node_options; node_options.TEARDOWN_LIMIT_S = 0.5\n"
             "with node.teardown_watchdog():\n    ctypes.PyDLL(None).sleep(30)")
    for key, code in (("clean", "pass"), ("crash", "raise RuntimeError('context is invalid')"),
                      ("quits", "import sys; sys.exit(3)"), ("stuck", stuck)):
        g.logs[key] = tmp_path / f"{key}.log"
        with open(g.logs[key], "w") as fh:
            codes[key] = subprocess.run([sys.executable, "-c", code], stdout=fh, stderr=subprocess.STDOUT).returncode
    faults = g.faults(codes)
    assert len(faults) == 2
    assert faults[0].startswith("crash (exit 1): traceback") and "RuntimeError: context is invalid" in faults[0]
    assert faults[1].startswith("quits (exit 3)")
    assert g.faults(codes, skip=("crash", "quits")) == []
    # a teardown its watchdog ended (the work was done; the middleware hung): reported, with where, not a fault
    (line,) = g.stuck_teardowns(codes)
    assert line.startswith("stuck: its DDS teardown hung; its threads were in: <module> (<string>:3)")
    assert g.stuck_teardowns(codes, skip=("stuck",)) == []


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (OSError, IndexError):
        return False
    return state != "Z"  # a zombie has exited (its new parent may not reap it)


def _launch(tmp_path: Path, domain: int) -> tuple[subprocess.Popen, Path]:
    """`cpt launch` of a real-time mission that outlasts the test, once its nodes are running."""
    run = tmp_path / "run"
    p = subprocess.Popen([sys.executable, "-m", "cpt_bringup.cli.main", "launch", "--seed", "3", "--json",
                          "--domain", str(domain), "--run-dir", str(run), "--realtime", "1", "--isolated"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    sim = run / "logs" / "sim.log"
    try:
        wait_until(lambda: sim.exists() and "mission started" in sim.read_text(errors="replace"), "the mission started",
                   lambda: time.sleep(0.2), procs=[p])
    except AssertionError as exc:
        procs.stop(p)
        pytest.fail(f"graph not up ({exc}): {p.communicate()[1][-2000:]}")
    return p, run


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL], ids=["SIGTERM", "SIGKILL"])
def test_a_stopped_launcher_leaves_no_node_behind(sig, ros_domain, tmp_path):
    """SIGTERM (systemd, `timeout`) stops the launcher as Ctrl-C does: it tears the graph down (each
    node exits 0) and exits 130. SIGKILL gives it no chance: each node gets SIGTERM as its parent
    dies (the parent-death signal) and stops on its own, without a traceback."""
    import json

    p, run = _launch(tmp_path, ros_domain)
    pids = json.loads((run / "pids.json").read_text())
    p.send_signal(sig)
    try:
        p.wait(timeout=DEADLINE_S)
    except subprocess.TimeoutExpired:
        p.kill()
        pytest.fail(f"launcher still running {DEADLINE_S:g} s after {signal.Signals(sig).name}")
    end = time.monotonic() + DEADLINE_S
    while any(_alive(pid) for pid in pids.values()) and time.monotonic() < end:
        time.sleep(0.1)
    left = [k for k, pid in pids.items() if _alive(pid)]
    for pid in pids.values():
        if _alive(pid):
            os.kill(pid, signal.SIGKILL)
    assert not left, f"nodes still running {DEADLINE_S:g} s after the launcher's {signal.Signals(sig).name}: {left}"
    for log in (run / "logs").glob("*.log"):
        assert TRACEBACK not in log.read_text(errors="replace"), log
    if sig == signal.SIGTERM:
        assert p.returncode == 130, p.stderr.read()
        codes = json.loads((run / "exit_codes.json").read_text())
        assert set(codes.values()) == {0}, codes


def test_ctrl_c_during_the_launchers_spin_is_a_keyboard_interrupt_never_a_conversion_error(ros_domain, ros_context):
    """The CI failure of stop 32: a Ctrl-C raised from the signal handler while rclpy built a received
    message in Python (``take_message``) came out as pybind11's ``RuntimeError: Unable to convert call
    argument '0'`` and ``cpt launch`` ended in a traceback. The launcher's spin only notes the signal and
    raises it once out of rclpy (``cpt_ros.node.stop_signals_noted``). Here diagnostics (2000 key-values
    each: much Python per conversion) flood the observer while SIGINT arrives every 0.2 ms; 500
    interrupts must all come out as KeyboardInterrupt. With a raising handler inside the spin this
    failed in 4 runs of 4, each with that RuntimeError."""
    import threading

    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from rclpy import create_node

    from cpt_ros import topics as T
    from cpt_ros.qos import RELIABLE

    assert threading.current_thread() is threading.main_thread()
    obs = G.Observer(ros_domain, watch_mission=True)
    node = create_node("diagnostics_flood", context=ros_context)
    pub = node.create_publisher(DiagnosticArray, T.DIAGNOSTICS, RELIABLE)
    filler = [DiagnosticStatus(name="filler", values=[KeyValue(key="k", value="v")] * 20)] * 99
    done, go = threading.Event(), threading.Event()
    surfaced = []
    noted = []

    def flood():
        go.wait()
        k = 0
        while not done.is_set():  # each with a new "... rate" note, so the observer's notes count them
            k += 1
            rate = DiagnosticStatus(name="flood", values=[KeyValue(key="fluorometer rate", value=f"slow {k}")] * 10)
            pub.publish(DiagnosticArray(status=[rate, *filler]))
            time.sleep(0.0005)

    def interrupt():
        go.wait()
        while not done.is_set():
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.0002)

    # outside the observer's spin a SIGINT is only counted: a KeyboardInterrupt there would stop pytest
    old = signal.signal(signal.SIGINT, lambda *_: noted.append(1))
    threads = [threading.Thread(target=f, daemon=True) for f in (flood, interrupt)]
    try:
        for t in threads:
            t.start()
        wait_until(lambda: pub.get_subscription_count() >= 1, "the observer's diagnostics reader", lambda: obs.spin(0.05))
        go.set()
        deadline = time.monotonic() + 10 * DEADLINE_S
        while (len(surfaced) < 500 or len(obs.notes) < 200) and time.monotonic() < deadline:
            try:
                obs.spin(0.05)
            except KeyboardInterrupt:
                surfaced.append(1)
    finally:
        done.set()
        for t in threads:
            t.join()
        signal.signal(signal.SIGINT, old)
        node.destroy_node()
    assert len(surfaced) >= 500 and len(obs.notes) >= 200, (len(surfaced), len(obs.notes))
