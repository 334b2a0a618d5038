"""``run_node`` (init -> construct -> spin -> clean shutdown, as ros2/examples), composition
(``run_nodes``: several nodes on one executor in one process) and the I/O parameters."""

from __future__ import annotations

import contextlib
import faulthandler
import os
import re
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node

from cpt_ros import discovery, matched, node_options
from cpt_ros.blas import one_blas_thread
from cpt_ros.node_options import DEFAULT_EXECUTOR, DUMP_SIGNAL, EXECUTOR_ENV, EXECUTORS
from cpt_ros.params import ParameterError, declare_dataclass
from cpt_ros.types import IoParams


def lean_for_lockstep(node: Node) -> int:
    """Drop what a lockstep simulation never uses from a node's wait set; returns how many.

    rclpy rebuilds the wait set from every entity on each wake-up, and a lockstep tick wakes every
    node several times, so entities cost ticks (measured: ~20 % more ticks per second without
    them). Removed: the QoS-event handlers of the endpoints (every endpoint is cpt's own) but the
    liveliness ones the lockstep gates ask (``cpt_ros.liveliness``), and the
    parameter/type-description services (parameters are frozen at start-up and written in the run
    folder's params files). Never done outside lockstep: on a vehicle both are worth their cost.
    """
    from rclpy.event_handler import QoSSubscriptionEventType

    n = 0
    for endpoint in [*node.publishers, *node.subscriptions]:
        kept = []
        for h in endpoint.event_handlers:
            if h.event_type == QoSSubscriptionEventType.RCL_SUBSCRIPTION_LIVELINESS_CHANGED:
                kept.append(h)  # the lockstep waits need it (cpt_ros.liveliness)
                continue
            node.remove_waitable(h)
            h.destroy()
            n += 1
        endpoint.event_handlers = kept  # so destroy_node does not remove the others a second time
    services = list(node.services)
    for srv in services:
        node.destroy_service(srv)
    return n + len(services)


def declare_io_parameters(node: Node) -> IoParams:
    """Parameters every sensor-driven node has (``cpt_ros.types.IoParams``): timing mode, input QoS,
    the sensor adapters, the fluorometer's calibration and the sensors' maximum ages."""
    return declare_dataclass(node, IoParams())


def _program() -> str:
    return os.path.basename(sys.argv[0]) if sys.argv and sys.argv[0] else "cpt node"


#: the signals that stop a node; ``cpt launch`` starts its nodes with them blocked, so one that
#: arrives while the interpreter is still importing waits (pending) until ``run_nodes`` can handle it
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


class _StopRequest:
    """The signal handler of a node process: it only notes the signal. Raising from the handler would
    interrupt whatever runs — a callback half-way through a publish, or (EventsExecutor) C++ that logs
    the exception as FATAL; instead the loops (``running``) stop at their next check, at most one spin
    timeout later."""

    def __init__(self) -> None:
        self.signum: int | None = None

    def __call__(self, signum, _frame) -> None:
        if self.signum is None:
            self.signum = signum


STOP = _StopRequest()


@contextlib.contextmanager
def stop_signals_noted(raise_after: bool = True) -> Iterator[None]:
    """Within the block SIGINT/SIGTERM are only noted (``STOP``); the block's loop checks
    ``STOP.signum`` and ends at its next check. On leaving, the previous handlers are back and, with
    ``raise_after``, a noted signal is raised as KeyboardInterrupt — here, between callbacks.

    Why: a handler that raises interrupts whatever Python code runs, including code C++ runs while
    it converts a message (rclpy's ``take_message`` building the Python message): pybind11 then turns
    the KeyboardInterrupt into ``RuntimeError: Unable to convert call argument '0' to Python object``
    and a Ctrl-C in ``cpt launch`` ended in a traceback instead of the abort. For a CLI command that
    spins an executor (the launcher's observer, the recorder, the replayer). Outside the main thread
    (no handlers can be installed there) the block runs as it is."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    outer = STOP.signum
    STOP.signum = None
    old = {s: signal.signal(s, STOP) for s in STOP_SIGNALS}
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)
        got = STOP.signum
        if got is None or raise_after:  # a raised signal is the exception's; a noted one stays for the caller
            STOP.signum = outer
    if got is not None and raise_after:
        raise KeyboardInterrupt


def running() -> bool:
    """The loop condition of a node process (``run_nodes``' spin, the simulator's tick loop): False
    once the context is shut down; raises KeyboardInterrupt once SIGINT/SIGTERM arrived, so the
    process stops here, between callbacks, and never inside one."""
    if STOP.signum is not None:
        raise KeyboardInterrupt
    return rclpy.ok()


def spin_paced(executor, rate: float) -> None:
    """Spin at most ``rate`` wake-ups per wall second (0 = as messages come), each taking what is
    ready: a node whose stream subscriptions keep only their newest message then costs the graph
    a bounded CPU share however fast a lockstep mission runs."""
    period = 1.0 / rate if rate > 0 else 0.0
    while running():
        start = time.monotonic()
        end = start + (min(0.005, period / 4) if period else 0.2)
        while running():  # what is ready now, then out
            executor.spin_once(timeout_sec=max(0.0, end - time.monotonic()))
            if time.monotonic() >= end:
                break
        rest = start + period - time.monotonic()
        if rest > 0:
            time.sleep(rest)


def _ignore_stop_signals() -> None:
    if threading.current_thread() is threading.main_thread():
        for s in STOP_SIGNALS:
            signal.signal(s, signal.SIG_IGN)


@contextlib.contextmanager
def teardown_watchdog() -> Iterator[None]:
    """Around the destruction of a process's nodes: a teardown longer than ``TEARDOWN_LIMIT_S``
    writes every thread's stack to stderr (``faulthandler``'s C thread) and ends the process by
    ``TEARDOWN_SIGNAL`` half a second later (the kernel's default action: nothing in the process has
    to run, as the stuck thread holds the GIL). No-op without a real stderr or off the main thread
    (run in-process)."""
    armed = False
    previous = None
    with contextlib.suppress(OSError, ValueError, AttributeError, RuntimeError):
        faulthandler.dump_traceback_later(node_options.TEARDOWN_LIMIT_S, exit=False)
        previous = signal.signal(node_options.TEARDOWN_SIGNAL, signal.SIG_DFL)
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {node_options.TEARDOWN_SIGNAL})
        signal.setitimer(signal.ITIMER_REAL, node_options.TEARDOWN_LIMIT_S + 0.5)
        armed = True
    try:
        yield
    finally:
        if armed:
            signal.setitimer(signal.ITIMER_REAL, 0.0)
            if previous is not None:
                signal.signal(node_options.TEARDOWN_SIGNAL, previous)
        with contextlib.suppress(Exception):
            faulthandler.cancel_dump_traceback_later()


def dump_stacks_on_signal() -> None:
    """On ``DUMP_SIGNAL`` (what the launcher sends a process still running after its stop deadlines)
    write every thread's stack to stderr, the process's log, from C: even a main thread blocked in a
    DDS call answers. No-op without a real stderr or off the main thread (run in-process)."""
    if threading.current_thread() is threading.main_thread():
        with contextlib.suppress(OSError, ValueError, AttributeError, RuntimeError):
            faulthandler.register(DUMP_SIGNAL, all_threads=True)


def keep_participant(context=None) -> Node | None:
    """A hidden node with no endpoints that holds this process's DDS participant until the process
    ends (``end_node_process``); None if it cannot be made (the process then shuts down as usual).

    Why: Fast DDS 2.14 (the Jazzy wheels) can deadlock while it destroys a participant, which rmw
    does when a process's last node is destroyed. ``DomainParticipant::set_listener(nullptr)`` takes
    the participant's mutex and waits for the discovery callbacks in progress, in a loop that never
    lets the mutex go (its condition-variable wait until ``time_point::max()`` returns at once in
    that build); a callback in progress needs that mutex to finish. So a process whose participant
    is destroyed while a peer's endpoint removal is being handled never exits — every node of a graph
    stops, and removes its endpoints, at the same moment. Found with gdb on nodes stuck at exit
    (about one graph teardown in 100 on two loaded cores), and made certain by holding a discovery
    callback open across that call (``tests/test_teardown.py``).

    ``use_global_arguments=False``: the process's ``-r __node:=...`` must not rename it.
    """
    from rclpy.parameter import Parameter

    try:
        node = rclpy.create_node(f"_cpt_participant_{os.getpid()}", context=context, use_global_arguments=False,
                                 enable_rosout=False, start_parameter_services=False,
                                 parameter_overrides=[Parameter("start_type_description_service", value=False)])
    except Exception:  # noqa: BLE001 - the ordinary shutdown is the fallback
        return None
    # rclpy gives every node a /parameter_events publisher; the keeper sets no parameters, and its
    # publisher would stay in peers' graphs for the lease (20 s) after the process ended
    with contextlib.suppress(Exception):
        node.destroy_publisher(node._parameter_event_publisher)
        node._parameter_event_publisher = None
    return node


def end_node_process(code: int) -> None:
    """End a node process whose nodes are destroyed without destroying its DDS participant
    (``keep_participant``): flush what the process wrote, then ``os._exit``. The nodes' endpoints and
    graph entries left the graph with their nodes; peers drop the participant itself when its lease
    runs out, as they do for a process that was killed."""
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(Exception):
            stream.flush()
    with contextlib.suppress(Exception):  # and C's stdio buffers (rcutils, Fast DDS logging)
        import ctypes

        ctypes.CDLL(None).fflush(None)
    remove_own_shm_segments()
    os._exit(int(code) & 0xFF)


#: a Fast DDS shared-memory segment of a participant (its ``_el`` file is the segment's lock)
_SHM_SEGMENT = re.compile(r"^/dev/shm/fastrtps_[0-9a-f]{16}$")


def remove_own_shm_segments() -> list[str]:
    """Unlink the Fast DDS shared-memory segments this process has mapped and created, as
    ``DomainParticipant`` destruction would: a process that ends without destroying its participant
    otherwise leaves each (about 0.5 MB of RAM) in /dev/shm until the machine restarts — 1664 of
    them, 0.9 GB, after a day of tests. Only segments whose lock file this process holds are its own.
    cpt's profile keeps user data off shared memory (``cpt_ros.discovery.PROFILE``), so no peer
    reads from them; the mappings stay valid to the ``os._exit`` that follows. The paths removed."""
    removed = []
    try:
        with open("/proc/self/maps") as fh:
            paths = {line.split()[-1] for line in fh if "/dev/shm/fastrtps_" in line}
        held = {os.path.realpath(os.path.join("/proc/self/fd", fd)) for fd in os.listdir("/proc/self/fd")}
    except OSError:
        return removed
    for path in sorted(p for p in paths if _SHM_SEGMENT.match(p) and p + "_el" in held):
        for name in (path, path + "_el"):
            with contextlib.suppress(OSError):
                os.unlink(name)
                removed.append(name)
    return removed


#: participants this process holds to its end (``ros_session`` on a command's own command line)
_held: list[Node] = []


@contextlib.contextmanager
def ros_session(own: bool | None = None, **init_kwargs) -> Iterator[list[Node]]:
    """rclpy for one command (``cpt record``, ``replay``, ``view``, ``doctor``, the recorder's
    process): ``discovery.init`` with ``init_kwargs``, then the nodes the command appends to the
    yielded list are destroyed when the block ends, whatever ends it. On the process's own command
    line (``own``, default ``node_options.own_command_line()``) the participant is kept
    (``keep_participant`` says why) for ``end_command``, and a teardown stuck anyway ends the process
    (``teardown_watchdog``); inside another program the context is shut down as usual."""
    discovery.init(**init_kwargs)
    keeper = keep_participant() if (node_options.own_command_line() if own is None else own) else None
    if keeper is not None:
        dump_stacks_on_signal()
    nodes: list[Node] = []
    try:
        yield nodes
    finally:
        with teardown_watchdog() if keeper is not None else contextlib.nullcontext():
            for node in reversed(nodes):
                with contextlib.suppress(Exception):
                    node.destroy_node()
        if keeper is not None:
            _held.append(keeper)
        else:
            rclpy.try_shutdown()


def end_command(code: int) -> int:
    """A command's exit code; a process that holds a participant (``ros_session``) ends here with it
    (``end_node_process``), after everything it wrote is flushed."""
    if _held:
        end_node_process(code)
    return code


@dataclass(frozen=True)
class NodeEntry:
    """One node of a process: how to build it, and what it does besides being spun.

    ``body(node, executor) -> int`` replaces the plain spin (the simulator runs its own loop; in a
    composed process that loop spins every node of the process). ``before_shutdown(node)`` runs on
    SIGINT/SIGTERM while the node can still publish (the arbiter's final hold command).
    """

    factory: Callable[[], Node]
    body: Callable | None = None
    before_shutdown: Callable[[Node], None] | None = None


_collected: list[NodeEntry] | None = None


@contextlib.contextmanager
def collect_nodes() -> Iterator[list[NodeEntry]]:
    """Within this block ``run_node`` records its node instead of running it: how a composed process
    (``cpt_bringup.composed``) learns what an executable's ``main`` would run, from that ``main`` itself."""
    global _collected
    previous, _collected = _collected, []
    try:
        yield _collected
    finally:
        _collected = previous


def run_node(factory: Callable[[], Node], args=None, body: Callable | None = None,
             before_shutdown: Callable[[Node], None] | None = None) -> int:
    """init → construct → spin → clean shutdown on SIGINT/SIGTERM; one-line errors, no traceback.

    ``body`` and ``before_shutdown``: ``NodeEntry``. Inside ``collect_nodes`` the node is only recorded.
    A parameter out of its declared range or unparsable ``--ros-args`` exit 2 with one line.
    """
    entry = NodeEntry(factory, body, before_shutdown)
    if _collected is not None:
        _collected.append(entry)
        return 0
    return run_nodes([entry], args)


def make_executor(kind: str | None = None):
    """The executor of a node process (``cpt_ros.node_options``): rclpy's SingleThreadedExecutor, or
    with ``CPT_EXECUTOR=events`` (``cpt launch`` sets it in simulation) rclpy's C++ EventsExecutor."""
    kind = kind or os.environ.get(EXECUTOR_ENV) or DEFAULT_EXECUTOR
    if kind not in EXECUTORS:
        raise SystemExit(f"{_program()}: {EXECUTOR_ENV}={kind!r}: expected one of {', '.join(EXECUTORS)}")
    if kind == "events":
        from rclpy.experimental import EventsExecutor

        return EventsExecutor()
    return SingleThreadedExecutor()


def run_nodes(entries: list[NodeEntry], args=None, end_process: bool | None = None) -> int:
    """Run one or more nodes in this process on one executor (ROS 2 composition when several):
    init, construct each, spin (or the one ``body``), and shut down cleanly on SIGINT/SIGTERM at any
    moment, with exit 0 and no traceback.

    rclpy's own signal handlers are not installed: they shut the context down from another thread
    while a callback may still be publishing (``RCLError: publisher's context is invalid``, ``failed to
    initialize wait set``). Instead SIGINT/SIGTERM are noted (``STOP``) and the spin (or the body's
    loop, through ``running``) stops at its next check — it wakes at least every 0.2 s, so a signal is
    handled even when no message arrives — with the context still valid for the ``before_shutdown``
    hooks. Exit code: the body's, 2 for bad parameters or
    arguments, else the largest ``exit_code`` attribute a node set (the simulator: 1 if its mission
    failed).

    ``end_process`` (default: when ``args`` is None, i.e. the nodes run on the process's own command
    line, as a console script does): the process ends here once its nodes are destroyed, without
    destroying its DDS participant (``keep_participant``: Fast DDS can deadlock there), so this
    returns only if the process could not start. A caller that goes on (a test calling a node's
    ``main(args)`` in its own process) gets the ordinary shutdown and the exit code back.
    """
    from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
    from rclpy.signals import SignalHandlerOptions

    STOP.signum = None
    one_blas_thread()
    if threading.current_thread() is threading.main_thread():
        dump_stacks_on_signal()
        for s in STOP_SIGNALS:
            signal.signal(s, STOP)
        signal.pthread_sigmask(signal.SIG_UNBLOCK, STOP_SIGNALS)  # a signal pending since start-up lands here
    nodes: list[Node] = []
    executor = keeper = None
    code = 0
    prof = None
    try:
        try:
            discovery.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
        except RuntimeError as exc:  # RCLError: e.g. a -p value that is not valid YAML
            print(f"{_program()}: invalid arguments: {str(exc).splitlines()[0]}", file=sys.stderr)
            return 2
        keeper = keep_participant() if (args is None if end_process is None else end_process) else None
        for entry in entries:
            running()  # stopped while starting: no further node
            try:
                nodes.append(entry.factory())
            except (InvalidParameterValueException, InvalidParameterTypeException) as exc:
                raise SystemExit(f"{_program()}: invalid parameters: {exc}") from None
            # what the launcher waits for before the mission starts (``cpt_ros.matched``)
            nodes[-1].ready_report = matched.attach(nodes[-1])
        bodies = [(e.body, n) for e, n in zip(entries, nodes, strict=True) if e.body is not None]
        if len(bodies) > 1:
            raise SystemExit(f"{_program()}: {len(bodies)} nodes with their own loop cannot share one executor")
        executor = make_executor()
        for node in nodes:
            if getattr(node, "lockstep", False):
                lean_for_lockstep(node)
            executor.add_node(node)
        prof_dir = os.environ.get("CPT_PROFILE_DIR")  # developer aid: per-process cProfile dumps
        if prof_dir:
            import cProfile

            prof = cProfile.Profile()
            prof.enable()
        try:
            if bodies:
                body, node = bodies[0]
                code = body(node, executor)
            else:
                while running():
                    executor.spin_once(timeout_sec=0.2)
        finally:
            if prof is not None:
                prof.disable()
                name = "+".join(n.get_name() for n in nodes)
                prof.dump_stats(os.path.join(prof_dir, f"{name}.prof"))
    except (KeyboardInterrupt, ExternalShutdownException):
        _ignore_stop_signals()  # one hand-back, not interrupted by a second signal
        code = max([int(getattr(n, "exit_code", 0) or 0) for n in nodes] + [code])
        for entry, node in zip(entries, nodes, strict=False):
            if entry.before_shutdown is not None and node.context.ok():
                try:
                    entry.before_shutdown(node)
                except Exception as exc:  # the shutdown goes on whatever the hook did
                    print(f"{_program()}: {node.get_name()}: hand-back failed: {exc}", file=sys.stderr)
    except ParameterError as exc:  # "<param>: <body>", the same body as a scenario's --set gets
        print(f"{_program()}: invalid parameter {exc.code}", file=sys.stderr)
        code = 2
    except SystemExit as exc:
        if isinstance(exc.code, str):
            print(exc.code, file=sys.stderr)
            code = 2
        else:
            code = int(exc.code or 0)
    finally:
        _ignore_stop_signals()  # nothing interrupts the teardown
        # a node process's teardown is bounded (the watchdog ends it); inside another program (a test
        # calling main(args)) that program's own bounds hold, and its SIGALRM is left alone
        with teardown_watchdog() if keeper is not None else contextlib.nullcontext():
            if executor is not None:
                # the executor goes first, while its nodes and the context are valid: left to the end of
                # this frame, the EventsExecutor was destroyed after the context's shutdown and now and
                # then never returned (a node stuck at exit, its stack dump in run_node; 1 in ~100 launches)
                with contextlib.suppress(Exception):
                    executor.shutdown(timeout_sec=5.0)
                for node in nodes:
                    with contextlib.suppress(Exception):
                        executor.remove_node(node)
                executor = None
            for node in reversed(nodes):
                with contextlib.suppress(Exception):
                    node.destroy_node()
        if keeper is not None and sys.exc_info()[1] is None:  # not while a traceback is on its way out
            end_node_process(code)  # the participant is never destroyed: keep_participant says why
        with contextlib.suppress(Exception):
            rclpy.try_shutdown()
    return code
