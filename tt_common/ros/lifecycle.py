"""Managed (lifecycle) nodes: the base the localizer, perception and the planner share.

A :class:`ManagedNode` is an rclpy lifecycle node (``<node>/get_state``, ``<node>/change_state``,
``<node>/transition_event``) whose subclass splits its start into the ROS lifecycle's steps:

* ``configure()``: read the parameters, load the map, build the solver, create the endpoints (the
  slow parts). A bad parameter or file fails the transition with the reason logged (``configure
  failed: ...``, on ``/rosout`` too); what was created so far is released, the node stays
  unconfigured.
* activate: from here on the node's subscriptions and timers run (before, their callbacks are
  skipped: an inactive node takes no input, so it publishes nothing); then ``activate()``.
* deactivate: callbacks are skipped again; then ``deactivate()`` (the planner commands a stop).
* cleanup and shutdown: ``release()`` (threads), then every endpoint ``configure()`` created is
  destroyed; a new configure reads the parameters again.

With the ``autostart`` parameter (default true) :func:`tt_common.ros.node.run_node` configures and
activates the node itself, and a failed configure exits with status 2 and the reason, as a bad
parameter of a plain node does. The stacks start their managed nodes with ``autostart: false`` and
let the ``lifecycle_manager`` (:mod:`tt_common.ros.lifecycle_manager`) bring them up in order.
"""

from __future__ import annotations

from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn

from tt_common.errors import ConfigError
from tt_common.ros.node import LeanEndpoints, ParamError, declare

SUCCESS, FAILURE = TransitionCallbackReturn.SUCCESS, TransitionCallbackReturn.FAILURE


class ManagedNode(LeanEndpoints, LifecycleNode):
    """A lifecycle node with lean endpoints; subclasses implement :meth:`configure` (and, where they
    need them, :meth:`activate`, :meth:`deactivate`, :meth:`release`)."""

    def __init__(self, name: str, context=None):
        super().__init__(name, context=context)
        self.autostart = declare(self, "autostart", True, "configure and activate at start; false = stay "
                                 "unconfigured until a lifecycle manager (or `ros2 lifecycle set`) moves it",
                                 read_only=True)
        self.active = False
        """True between activate and deactivate: only then do the node's callbacks run."""
        self.failure = ""
        """Why the last configure failed (empty: it did not)."""
        self._owned: list = []
        self._configuring = False
        self.log_failures = True
        """Log a failed configure (run_node's autostart prints it as the process's one error line instead)."""

    # -- what a subclass implements -------------------------------------------------------------
    def configure(self) -> None:
        """Parameters, resources, endpoints; raise ParamError / ConfigError / ValueError to refuse."""
        raise NotImplementedError

    def activate(self) -> None:
        """Called once the callbacks run."""

    def deactivate(self) -> None:
        """Called once the callbacks are skipped."""

    def release(self) -> None:
        """Stop what configure started besides endpoints (threads); endpoints are destroyed after."""

    # -- endpoints created while configuring are owned: cleanup destroys them --------------------
    def _own(self, entity, destroy):
        """``entity``, remembered with its ``destroy`` method while configuring (rclpy.Node.__init__
        creates endpoints of its own before ours)."""
        if getattr(self, "_configuring", False):
            self._owned.append((destroy, entity))
        return entity

    def _gated(self, callback, always: bool):
        if always:
            return callback
        return lambda *args: callback(*args) if self.active else None

    def create_publisher(self, *args, **kwargs):
        return self._own(super().create_publisher(*args, **kwargs), self.destroy_publisher)

    def create_subscription(self, msg_type, topic, callback, qos_profile, *, always: bool = False, **kwargs):
        """As rclpy's, but the callback runs only while the node is active (``always``: in every state)."""
        return self._own(super().create_subscription(msg_type, topic, self._gated(callback, always), qos_profile,
                                                     **kwargs), self.destroy_subscription)

    def create_timer(self, period, callback, *args, always: bool = False, **kwargs):
        return self._own(super().create_timer(period, self._gated(callback, always), *args, **kwargs),
                         self.destroy_timer)

    def create_service(self, *args, **kwargs):
        return self._own(super().create_service(*args, **kwargs), self.destroy_service)

    def _destroy_owned(self) -> None:
        for destroy, entity in reversed(self._owned):
            destroy(entity)
        self._owned = []

    # -- the lifecycle transitions ----------------------------------------------------------------
    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._configuring = True
        try:
            self.configure()
        except (ParamError, ConfigError, ValueError) as exc:
            self.failure = str(exc)
            if self.log_failures:
                self.get_logger().error(f"configure failed: {exc}")
            self._release_all()
            return FAILURE
        except Exception as exc:  # a bug, not bad input: said with its type (rclpy would fail in silence)
            self.failure = f"{type(exc).__name__}: {exc}"
            if self.log_failures:
                self.get_logger().error(f"configure failed: {self.failure}")
            self._release_all()
            return FAILURE
        finally:
            self._configuring = False
        self.failure = ""
        return SUCCESS

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.active = True
        self.activate()
        self.get_logger().info("active")
        return super().on_activate(state)

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.active = False
        self.deactivate()
        self.get_logger().info("inactive")
        return super().on_deactivate(state)

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._release_all()
        return super().on_cleanup(state)

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        if self.active:
            self.active = False
            self.deactivate()
        self._release_all()
        return super().on_shutdown(state)

    def _release_all(self) -> None:
        try:
            self.release()
        finally:
            self._destroy_owned()

    def shutdown(self) -> None:
        """At process exit (:func:`tt_common.ros.node.run_node`): deactivate (the planner's stop
        command), then stop what configure started, even when the context is already gone (Ctrl-C)."""
        try:
            if self.active:
                self.active = False
                self.deactivate()
        except Exception:  # noqa: BLE001  publishing into a context that SIGINT shut down
            pass
        finally:
            self.release()
