"""The container (``ros2 run tiltrotor_ros container``, ``tiltrotor fly --layout container``):
the graph's nodes, the same rclpy ``Node`` classes with their own names, parameters, topics and
QoS, in one process on one executor.

Every topic stays a DDS topic, visible to ``ros2 topic echo/hz`` and to an outside recorder, so
the bag is the same as the process layout's; the middleware just delivers inside the process.
Which nodes: the ``nodes`` parameter of the node ``container`` (default all five). With the
plant inside, the container runs its flight, then waits for the recorder (inside too) to finish
and exits; without it, it serves until SIGINT. A failure in one node's callback names that node,
finalizes the bag and exits non-zero. Pick the process layout when one node's crash must not take
the others down (it is ``fly``'s default); pick the container for speed.
"""

from __future__ import annotations

from collections.abc import Callable

import rclpy
from rclpy.node import Node

from sim_node.node import SimNode

from ..nodes.common import EXIT_BAD_INPUT, EXIT_OK, NodeFailure, run_nodes, stop_once_on_sigterm
from ..nodes.controller import Controller
from ..nodes.free import FreeRunner
from ..nodes.gait_scheduler import GaitScheduler
from ..nodes.recorder import Recorder
from ..nodes.reference_generator import ReferenceGenerator

# Built in this order (the recorder first, so it is closed, and finalizes its bag, last).
NODE_CLASSES: dict[str, Callable[[], Node]] = {
    "recorder": Recorder,
    "controller": Controller,
    "gait_scheduler": GaitScheduler,
    "reference_generator": ReferenceGenerator,
    "sim_node": SimNode,
}
ALL = ",".join(NODE_CLASSES)


class Host(Node):
    """The container's own node (``container``): its parameter ``nodes`` names what it hosts."""

    def __init__(self) -> None:
        from rcl_interfaces.msg import ParameterDescriptor

        super().__init__("container")
        self.declare_parameter("nodes", ALL, ParameterDescriptor(
            description=f"comma-separated nodes to host (of: {ALL})", read_only=True))  # fmt: skip
        names = [n.strip() for n in str(self.get_parameter("nodes").value).split(",") if n.strip()]
        unknown = [n for n in names if n not in NODE_CLASSES]
        if unknown or not names:
            raise NodeFailure(f"parameter nodes: unknown {', '.join(unknown) or '(none)'}; choose from {ALL}",
                              EXIT_BAD_INPUT)  # fmt: skip
        self.hosted = [n for n in NODE_CLASSES if n in names]


def factories() -> dict[str, Callable[[], Node]]:
    """The host first (closed last), then its nodes in ``NODE_CLASSES`` order."""
    host = Host()
    return {"container": lambda: host, **{n: NODE_CLASSES[n] for n in host.hosted}}


def spin(nodes: list[Node]) -> int:
    """The plant's flight (its waits spin the shared executor), then the recorder's finish."""

    stop_once_on_sigterm()
    by_name = {n.get_name(): n for n in nodes}
    executor = nodes[0].executor
    plant, recorder = by_name.get("sim_node"), by_name.get("recorder")
    # A managed start: every node waits, unconfigured, for its manager (the shared executor
    # answers all of them meanwhile). What a node is (its timing, its loops) is made by its
    # configure, so the way to spin is chosen once they are all active (at once when they
    # autostarted). Reported: a managed free-running container flew its plant alone, on the
    # lockstep path (no node had its timing yet), and every command was lost.
    for n in nodes:
        if hasattr(n, "wait_active") and not n.wait_active():  # (the host is no managed node)
            return EXIT_OK
    if any(getattr(n, "timing", "lockstep") == "free" for n in nodes):
        return _spin_free(nodes, plant, recorder)
    code = EXIT_OK
    if plant is not None:
        code = plant.fly()
        plant.close()
        _seen_by(recorder)
        executor.remove_node(plant)
        plant.destroy_node()  # the plant is gone: the others notice, as across processes
        nodes.remove(plant)
    while rclpy.ok():
        if recorder is not None and recorder.done():
            break
        if recorder is None and plant is not None:
            break
        executor.spin_once(timeout_sec=0.1)
    return code


def _seen_by(recorder: Node | None) -> None:
    """Let the recorder see the plant on the graph before it goes: a flight shorter than the
    recorder's watch period would otherwise be taken for one whose plant never showed, and its
    bag finalized only after ``drain_s`` (reported: a 0.3 s container flight took 10 s more)."""
    if recorder is not None:
        recorder.watch.check()


def _spin_free(nodes: list[Node], plant: Node | None, recorder: Node | None) -> int:
    """Free-running: every hosted node's loops on the one executor (``nodes.free.FreeRunner``),
    the plant's flight first, then the others until the recorder has finished."""
    executor = nodes[0].executor
    loops = [n for n in nodes if hasattr(n, "loops") or hasattr(n, "free")]
    hosted = [getattr(n, "free", n) if n is plant else n for n in loops]
    runner = FreeRunner(executor, hosted)
    if plant is not None:
        plant.wait_for_peers()
        plant.free.announce()
        runner.run(until=lambda: plant.free.done)
        plant.close()
        _seen_by(recorder)
        executor.remove_node(plant)
        plant.destroy_node()  # the plant is gone: the others notice, as across processes
        nodes.remove(plant)
        runner.nodes = [n for n in hosted if n is not plant.free]
    runner.run(until=lambda: recorder.done() if recorder is not None else plant is not None)
    return EXIT_OK


def main(args: list[str] | None = None) -> int:
    return run_nodes(factories, spin, args, profile_name="container")


if __name__ == "__main__":
    raise SystemExit(main())
