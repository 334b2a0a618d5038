"""How a node process is run, ROS-free (the launcher sets it before any rclpy exists in the child).

``EXECUTOR_ENV`` names the environment variable ``cpt_ros.node.run_nodes`` reads to pick the rclpy
executor of its process; ``cpt launch --executor`` sets it for every process of a graph.
"""

import signal

EXECUTOR_ENV = "CPT_EXECUTOR"
#: a node process writes the stack of every thread to stderr (its log) on this signal (``faulthandler``,
#: in C: even a main thread blocked in a DDS call answers); the launcher sends it to a node still
#: running at the end of its stop deadlines, just before SIGKILL, so the log says where it hung
DUMP_SIGNAL = signal.SIGUSR1
#: seconds the teardown of a node process (the destruction of its nodes' DDS entities, after its work
#: and its hand-back are done) may take before the process writes its threads' stacks and is ended by
#: ``TEARDOWN_SIGNAL`` (``cpt_ros.node.teardown_watchdog``): a node must never outlive its stop,
#: holding a vehicle's topics, whatever the middleware does. Below the launcher's first stop deadline
#: (``cpt_bringup.procs.STOP_DEADLINES``), so the launcher sees it and says where it was stuck
TEARDOWN_LIMIT_S = 10.0
#: the signal, left at its default action (terminate), that ends a teardown stuck past its limit: the
#: kernel delivers it while the stuck thread holds the GIL, and no other part of cpt uses it, so an
#: exit by it means "stuck in the middleware's teardown, ended by the watchdog" and nothing else
TEARDOWN_SIGNAL = signal.SIGALRM
#: ``events``: rclpy's C++ EventsExecutor (rclpy.experimental; ~10x less overhead per callback than
#: the Python SingleThreadedExecutor, measured in ``cpt bench --only graph``); ``single``: the
#: SingleThreadedExecutor, rclpy's long-standing default
EXECUTORS = ("events", "single")
#: a node started by hand (or on a vehicle, ``cpt launch --no-sim``) keeps rclpy's long-standing executor
DEFAULT_EXECUTOR = "single"
#: Hz of wall time a live view follows streams at (cpt_viz_node without a recording, the Foxglove
#: bridge; ``cpt_ros.node.spin_paced``): above a display's refresh, well below what a lockstep mission
#: at 25x real time publishes (250 Hz of odometry), every message of which it would pay for on a
#: shared CPU
VIEW_RATE_HZ = 30.0


_own = {"command_line": False}


def own_command_line(own: bool | None = None) -> bool:
    """Whether this process runs a command on its own command line (``cpt``'s console script says
    so: ``own_command_line(True)``), so ``cpt_ros.node.ros_session`` keeps its DDS participant to the
    process's end. Not so when a command runs inside another program (a test calling ``main(argv)``)."""
    if own is not None:
        _own["command_line"] = own
    return _own["command_line"]
