"""The node base every node of the package uses: lean endpoints, declared parameters, one ``main``."""

from __future__ import annotations

import os
import sys
from typing import Any, Callable, Sequence

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.node import Node

from tt_common.errors import ConfigError


class LeanEndpoints:
    """Publishers and subscriptions without QoS-event handlers unless asked for (a mixin of a Node).

    rclpy gives every publisher and subscription default handlers (incompatible QoS and type
    warnings); each is a waitable that the Python executor puts into every wait again. A node
    with 21 subscriptions spent 0.67 ms of CPU per message received with them and 0.37 ms
    without (scratch measurement, 3,700 messages). The endpoint on the other side, RViz or
    ``ros2 topic echo``, still warns of an incompatible QoS.
    """

    def create_publisher(self, *args, **kwargs):
        kwargs.setdefault("event_callbacks", PublisherEventCallbacks(use_default_callbacks=False))
        return super().create_publisher(*args, **kwargs)

    def create_subscription(self, *args, **kwargs):
        kwargs.setdefault("event_callbacks", SubscriptionEventCallbacks(use_default_callbacks=False))
        return super().create_subscription(*args, **kwargs)


class LeanNode(LeanEndpoints, Node):
    """A plain Node with :class:`LeanEndpoints`."""


EXECUTOR_ENV = "TT_EXECUTOR"
"""Environment variable naming the executor every node of the package spins in: ``events`` (the
default) or ``single``."""


def make_executor(kind: str | None = None):
    """A new executor: rclpy's C++ events executor (``events``) or its Python SingleThreadedExecutor
    (``single``); ``kind`` None reads :data:`EXECUTOR_ENV` (default ``events``).

    The events executor publishes and takes a message for a fifth to a third of the CPU time
    (``scripts/executor_check.py``); ``make bench-stack`` measures the full stack on each. It comes
    from ``rclpy.experimental`` and is used only as :func:`spin` uses it, from the main thread: in
    this rclpy its ``spin()`` keeps the CPU busy while idle, and ``spin_once`` from another thread
    aborts the process. A timer on a node's sim-time clock fires irregularly under it, so a node with
    one (waypoint_loader) asks for ``single``. Where ``rclpy.experimental`` is missing (an older
    rclpy), ``events`` falls back to ``single``.
    """
    from rclpy.executors import SingleThreadedExecutor

    kind = os.environ.get(EXECUTOR_ENV, "events") if kind is None else kind
    if kind not in ("events", "single"):
        raise ParamError(f"{EXECUTOR_ENV}: must be events or single, got {kind!r}")
    if kind == "events":
        try:
            from rclpy.experimental import EventsExecutor
        except ImportError:
            return SingleThreadedExecutor()
        return EventsExecutor()
    return SingleThreadedExecutor()


EXECUTOR_GLITCH = "Unable to convert call argument"
"""The start of a RuntimeError that rclpy's events executor (rclpy 7.1) raised out of ``spin_once``
once in a test run of the planner, from its own C++ -> Python call (pybind11), not from a callback."""
GLITCHES_IN_A_ROW = 5
""":func:`spin` logs and rides out up to this many of them in a row; more stop the node."""


class GuardedExecutor:
    """An executor whose ``spin_once`` rides out :data:`EXECUTOR_GLITCH` (every other attribute is the
    wrapped executor's).

    The glitch costs the callback the executor was about to run (a message or a timer tick, as a
    lost message would), not the node: it is logged through ``log`` and the call returns as a spin
    that found nothing, unless it repeats :data:`GLITCHES_IN_A_ROW` times in a row. Any other
    exception, and every exception a callback raises, still comes out. :func:`run_node` hands one to
    a node's own loop (the simulator's), :func:`spin` spins one."""

    def __init__(self, executor, log: Callable[[str], None] | None = None):
        self.executor, self.log, self.in_a_row = executor, log, 0

    def spin_once(self, timeout_sec: float | None = None) -> None:
        try:
            self.executor.spin_once(timeout_sec=timeout_sec)
            self.in_a_row = 0
        except RuntimeError as exc:
            self.in_a_row += 1
            if not str(exc).startswith(EXECUTOR_GLITCH) or self.in_a_row > GLITCHES_IN_A_ROW:
                raise
            if self.log is not None:
                self.log(f"executor: {str(exc).splitlines()[0][:120]}; a callback was lost, spinning on")

    def __getattr__(self, name: str):
        return getattr(self.executor, name)


def spin(executor, log: Callable[[str], None] | None = None) -> None:
    """Spin ``executor`` on this (the main) thread until the context shuts down, through a
    :class:`GuardedExecutor` (logging to ``log``)."""
    import rclpy

    guarded = executor if isinstance(executor, GuardedExecutor) else GuardedExecutor(executor, log)
    while rclpy.ok():
        guarded.spin_once(timeout_sec=0.5)


class ParamError(ValueError):
    """A node parameter is missing, of the wrong type or out of range."""


def declare(node, name: str, default: Any, description: str, *, low: float | None = None,
            high: float | None = None, read_only: bool = False) -> Any:
    """Declare one parameter with a descriptor (range, read-only) and return its value.

    A value given in the params file outside the range or of the wrong type raises
    :class:`ParamError` naming the parameter, instead of rclpy's traceback.
    """
    desc = ParameterDescriptor(description=description, read_only=read_only)
    if low is not None and high is not None:
        if isinstance(default, bool):
            pass
        elif isinstance(default, int):
            desc.integer_range = [IntegerRange(from_value=int(low), to_value=int(high), step=0)]
        elif isinstance(default, float):
            desc.floating_point_range = [FloatingPointRange(from_value=float(low), to_value=float(high), step=0.0)]
    if node.has_parameter(name):     # declared by an earlier configure (a lifecycle node's): read it again
        from rclpy.exceptions import ParameterUninitializedException
        try:
            return node.get_parameter(name).value
        except ParameterUninitializedException:     # declared by type, never given a value
            return None
    try:
        value = node.declare_parameter(name, default, desc).value
    except Exception as exc:  # rclpy raises several exception types here; report them all the same way
        given = node.get_parameter_overrides().get(name) if hasattr(node, "get_parameter_overrides") else None
        detail = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ParamError(f"parameter {name!r}: {detail}" + (f" (given {given})" if given is not None else "")) from None
    return value


def run_node(prog: str, factory: Callable[[Sequence[str]], Any], argv: Sequence[str] | None = None,
             run: Callable[[Any, Any], None] | None = None, executor: str | None = None) -> int:
    """Common ``main`` of the nodes: init, build, spin, clean shutdown; bad config -> exit 2.

    ``run(node, executor)`` replaces adding the node to the executor and spinning it (the simulator
    runs its own loop); what it returns (None: 0) is the exit status. ``executor`` is a
    :func:`make_executor` kind. A managed node (:mod:`tt_common.ros.lifecycle`) with ``autostart``
    is configured and activated first; a failed configure exits 2 with its reason."""
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.lifecycle import TransitionCallbackReturn

    args = list(sys.argv if argv is None else argv)
    rclpy.init(args=args)
    node = None
    try:
        try:
            ex = make_executor(executor)
            node = factory(args)
        except (ParamError, ConfigError, ValueError) as exc:
            print(f"{prog}: error: {exc}", file=sys.stderr)
            return 2
        if getattr(node, "autostart", False) and hasattr(node, "trigger_configure"):   # a ManagedNode
            node.log_failures = False          # said once, below
            if node.trigger_configure() != TransitionCallbackReturn.SUCCESS:
                print(f"{prog}: error: {node.failure or 'configure failed'}", file=sys.stderr)
                return 2
            node.log_failures = True
            node.trigger_activate()
        if run is not None:     # the node's own loop spins a guarded executor, as spin does
            log = node.get_logger().error if hasattr(node, "get_logger") else None
            return int(run(node, GuardedExecutor(ex, log)) or 0)
        ex.add_node(node)
        spin(ex, node.get_logger().error)
        return 0
    except (KeyboardInterrupt, ExternalShutdownException):
        return 0
    except Exception as exc:
        if rclpy.ok():
            raise
        # SIGINT shut the context down while the executor was taking a message: rclpy then raises
        # from inside the take (a RuntimeError from pybind11, seen under load in CI). That is the
        # shutdown we were asked for, not a failure of the node.
        print(f"{prog}: {type(exc).__name__} from rclpy while shutting down, ignored: "
              f"{str(exc).splitlines()[0] if str(exc) else ''}", file=sys.stderr)
        return 0
    finally:
        if node is not None:
            try:
                node.shutdown() if hasattr(node, "shutdown") else None
                node.destroy_node()
            except Exception:  # the context may already be gone on Ctrl-C
                pass
        try:
            rclpy.try_shutdown()
        except Exception:  # rclpy's signal handler may be shutting the context down at the same moment
            pass
