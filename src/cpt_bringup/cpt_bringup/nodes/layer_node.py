"""cpt_layer_node: any registered layer as a node, ``cpt_layer_node --ros-args -p layer:=NAME``.

The node of every layer plugin (``cpt_mission.plugins``): the registry's record gives the core class
and its ``PARAMS``, and the node is the one every built-in layer's node is —
``cpt_ros.layer_node.ReportingLayerNode`` with the core's declared ``INPUTS`` and ``OUTPUTS`` — so it
has the same topics, QoS, lockstep gate, matched/ready reports and ROS parameters (``PARAMS()``'s
fields, bounds and units; the launcher's params file sets them from the scenario as for any layer).

The layer is the ``layer`` parameter on the command line; without it, the node's name
``cpt_NAME`` (``-r __node:=cpt_NAME``) names it, which is how the launcher and a composed process
(``cpt_bringup.composed``) start it: one name, the node's, as for every other node. Built-in
layers with a node of their own (decoders, extra topics) are refused: run their executables.
"""

from __future__ import annotations

import sys

from cpt_mission.plugins import EXECUTABLE, PluginError

__all__ = ["layer_of", "main"]

_PARAM_FLAGS = ("-p", "--param")
_REMAP_FLAGS = ("-r", "--remap")


def layer_of(argv: list[str]) -> str | None:
    """The layer a command line names: ``-p layer:=NAME``, else ``-r __node:=cpt_NAME``; None for neither."""
    ros = argv[argv.index("--ros-args") + 1:] if "--ros-args" in argv else []
    param = node = None
    for flag, arg in zip(ros, ros[1:], strict=False):
        if flag in _PARAM_FLAGS and arg.startswith("layer:="):
            param = arg[len("layer:="):]
        elif flag in _REMAP_FLAGS and arg.startswith("__node:=cpt_"):
            node = arg[len("__node:=cpt_"):]
    return param or node


def _record(argv: list[str]):
    """The registry's record of the command line's layer, or SystemExit with one line."""
    name = layer_of(argv)
    if not name:
        raise SystemExit(f"{EXECUTABLE}: which layer? run it as {EXECUTABLE} --ros-args -p layer:=NAME")
    try:
        from cpt_mission import layers as L
    except PluginError as exc:
        raise SystemExit(f"{EXECUTABLE}: {exc}") from None
    try:
        layer = L.by_name(name)
    except KeyError as exc:
        raise SystemExit(f"{EXECUTABLE}: {exc.args[0]}") from None
    if layer.executable != EXECUTABLE:
        raise SystemExit(f"{EXECUTABLE}: layer {name!r} has its own node: run {layer.executable}")
    return layer


def main(args=None) -> int:
    argv = list(sys.argv if args is None else args)
    try:
        layer = _record(argv)
    except SystemExit as exc:
        if args is not None:  # a composed process's lookup: it says the line itself
            raise
        print(exc.code, file=sys.stderr)
        return 2
    from cpt_behaviors.core.avoid_obstacle import SonarScan
    from cpt_ros.layer_node import ReportingLayerNode
    from cpt_ros.node import run_node

    def build():
        # a sonar scan reaches the core as the runner gives it (cpt_mission.mission: a SonarScan)
        node = ReportingLayerNode(layer.name, layer.core, layer.core.PARAMS(),
                                  decoders={"scan": lambda fields: SonarScan(*fields)})
        node.declare_parameter("layer", layer.name)  # for `ros2 param get`; read-only like every parameter
        return node

    return run_node(build, args)


if __name__ == "__main__":
    sys.exit(main())
