"""cpt_composed_node: several cpt nodes in one process on one executor (ROS 2 composition, for rclpy).

``cpt launch --composed`` starts this instead of one process per node. Each node is built by its own
executable's ``main`` (``cpt_ros.node.collect_nodes`` records what ``run_node`` would run), so a
composed node is the same object, with the same topics, QoS and parameters, as the one its console
script starts; only the process around it differs. Usage::

    cpt_composed_node NAME=EXECUTABLE [NAME=EXECUTABLE ...] --ros-args --params-file F [...] [-r A:=B ...]

``NAME`` is the node's ROS name (checked: the params files are keyed by it, ``/**/NAME``);
``--ros-args`` are the process's global arguments, applied to every node in it: one params file per
node, the graph's namespace and remaps. Rclpy has no intra-process transport, so messages between
the nodes still go through the middleware (Fast DDS delivers them within the one participant,
without the network); what composition saves is the processes: one executor's wake-up serves every
node a message reached, and the CPU no longer switches between eight interpreters each tick.
"""

from __future__ import annotations

import sys
from importlib.metadata import entry_points

#: how `cpt launch --composed` names the executable (console script) of this module
EXECUTABLE = "cpt_composed_node"


def _entry(executable: str):
    found = [ep for ep in entry_points(group="console_scripts") if ep.name == executable]
    if not found:
        raise SystemExit(f"{EXECUTABLE}: no console script {executable!r}; run `make setup`")
    return found[0].load()


def _named(factory, name: str):
    def build():
        node = factory()
        if node.get_name() != name:
            raise SystemExit(f"{EXECUTABLE}: {name!r} built a node named {node.get_name()!r}; its parameters "
                             f"are keyed by {name!r}")
        return node
    return build


def entries_for(specs: list[tuple[str, str]]):
    """``[(node name, executable)]`` -> the ``NodeEntry`` of each, from the executables' own ``main``."""
    from cpt_ros.node import NodeEntry, collect_nodes

    out = []
    for name, executable in specs:
        main = _entry(executable)
        with collect_nodes() as got:
            # the node's name goes along, as the launcher gives it a process of its own: the generic
            # layer node (cpt_layer_node) learns its layer from it; the others only record their node
            main([executable, "--ros-args", "-r", f"__node:={name}"])
        if len(got) != 1:
            raise SystemExit(f"{EXECUTABLE}: {executable} does not run one node through cpt_ros.node.run_node")
        e = got[0]
        out.append(NodeEntry(_named(e.factory, name), e.body, e.before_shutdown))
    return out


def parse(argv: list[str]) -> list[tuple[str, str]]:
    own = argv[1:argv.index("--ros-args")] if "--ros-args" in argv else argv[1:]
    pairs = []
    for word in own:
        name, sep, executable = word.partition("=")
        if not (sep and name and executable):
            raise SystemExit(f"{EXECUTABLE}: expected NAME=EXECUTABLE, got {word!r}")
        pairs.append((name, executable))
    if not pairs:
        raise SystemExit(f"usage: {EXECUTABLE} NAME=EXECUTABLE [...] --ros-args --params-file F [...]")
    return pairs


def main(argv: list[str] | None = None) -> int:
    own_command_line = argv is None  # the process is ours to end (cpt_ros.node.run_nodes)
    argv = list(sys.argv if argv is None else argv)
    try:
        entries = entries_for(parse(argv))
    except SystemExit as exc:
        if isinstance(exc.code, str):
            print(exc.code, file=sys.stderr)
            return 2
        raise
    from cpt_ros.node import run_nodes

    return run_nodes(entries, argv, end_process=own_command_line)


if __name__ == "__main__":
    sys.exit(main())
