"""The ``lifecycle_manager`` node: brings the stack's managed nodes to active, in dependency order.

As Nav2's lifecycle_manager: ``node_names`` are configured one after the other, then activated in
the same order (the localizer before perception, both before the planner), through each node's
``<node>/change_state`` service; a node that is already active (started with ``autostart: true``) is
left as it is. A node whose lifecycle services do not appear within ``service_timeout`` or whose
transition fails ends the manager with exit status 2 and one line naming the node and its reason:
the node's own ``configure failed: ...`` line, read from ``/rosout``. The launch files end the launch
when the manager exits; tt-bringup ends the run. With ``autostart: false`` the manager does nothing
(the nodes stay unconfigured for ``ros2 lifecycle set`` or a manager of your own).

Node names are relative, so a manager in namespace ``/robot1`` manages ``/robot1/nmpc_planner``.
"""

from __future__ import annotations

import time
from typing import Sequence

from lifecycle_msgs.msg import State, Transition
from lifecycle_msgs.srv import ChangeState, GetState
from rcl_interfaces.msg import Log
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from tt_common.ros.node import LeanNode, ParamError, declare, run_node
from tt_common.stack import managed_names

ROSOUT_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
"""/rosout's own QoS (rcl keeps the last 1000 lines transient local): a late manager still reads them."""
STEPS = (("configure", Transition.TRANSITION_CONFIGURE, State.PRIMARY_STATE_UNCONFIGURED,
          State.PRIMARY_STATE_INACTIVE),
         ("activate", Transition.TRANSITION_ACTIVATE, State.PRIMARY_STATE_INACTIVE, State.PRIMARY_STATE_ACTIVE))
"""The transitions of a bring-up, each applied to every node in order: the state it starts from and
the one it ends in."""


class LifecycleManager(LeanNode):
    def __init__(self, args: Sequence[str] | None = None, context=None):
        super().__init__("lifecycle_manager", context=context)
        d = lambda *a, **k: declare(self, *a, **k, read_only=True)  # noqa: E731
        self.node_names = list(d("node_names", list(managed_names()), "the managed nodes, in dependency order "
                                 "(relative names: in the manager's namespace)"))
        if not self.node_names or not all(isinstance(n, str) and n for n in self.node_names):
            raise ParamError(f"parameter 'node_names': expected node names, got {self.node_names}")
        self.autostart = d("autostart", True, "bring the nodes to active at start; false = leave them as they are")
        self.service_timeout = d("service_timeout", 120.0, "the longest to wait for a node's lifecycle services "
                                 "(its process starting) [s]", low=0.1, high=3600.0)
        self.transition_timeout = d("transition_timeout", 60.0, "the longest one transition may take (the "
                                    "planner's configure builds its NLP) [s]", low=0.1, high=3600.0)
        self._errors: dict[str, str] = {}
        self.create_subscription(Log, "/rosout", self._on_log, ROSOUT_QOS)
        self._services_of = {n: (self.create_client(GetState, f"{n}/get_state"),
                             self.create_client(ChangeState, f"{n}/change_state")) for n in self.node_names}

    def _on_log(self, msg: Log) -> None:
        if msg.level >= Log.ERROR:
            self._errors[msg.name.rsplit(".", 1)[-1]] = msg.msg

    def _call(self, executor, client, request, timeout: float):
        future = client.call_async(request)
        executor.spin_until_future_complete(future, timeout_sec=timeout)
        if not future.done():
            client.remove_pending_request(future)
            return None
        return future.result()

    def _state(self, executor, name: str) -> int | None:
        """The node's state, asked again every 2 s until ``service_timeout``: the first replies of a
        service can be lost (the server's middleware drops a reply to a client it has not matched yet;
        seen under load with rmw_fastrtps), so a missing answer is not yet a missing node."""
        get, _ = self._services_of[name]
        deadline = time.monotonic() + self.service_timeout
        while time.monotonic() < deadline:
            if not get.service_is_ready():
                executor.spin_once(timeout_sec=0.1)
                continue
            reply = self._call(executor, get, GetState.Request(), min(2.0, max(0.1, deadline - time.monotonic())))
            if reply is not None:
                return reply.current_state.id
        return None

    def bring_up(self, executor) -> str:
        """Configure, then activate, every node in order; returns why it failed ('' when all are active)."""
        t0 = time.monotonic()
        for label, transition, start, end in STEPS:
            for name in self.node_names:
                state = self._state(executor, name)
                if state is None:
                    return (f"{name}: no lifecycle services ({name}/get_state) within {self.service_timeout:g} s: "
                            "is it running, and is it a managed node?")
                if state == State.PRIMARY_STATE_ACTIVE or (state == State.PRIMARY_STATE_INACTIVE and start
                                                           == State.PRIMARY_STATE_UNCONFIGURED):
                    continue
                if state != start:
                    return f"{name}: cannot {label} from lifecycle state {state}"
                reply = self._call(executor, self._services_of[name][1],
                                   ChangeState.Request(transition=Transition(id=transition)), self.transition_timeout)
                if reply is None and self._state(executor, name) == end:
                    reply = ChangeState.Response(success=True)       # done; its answer was lost
                if reply is None or not reply.success:
                    end = time.monotonic() + 1.0            # its error line may still be on its way
                    while name not in self._errors and time.monotonic() < end:
                        executor.spin_once(timeout_sec=0.05)
                    why = self._errors.get(name, "no reason logged" if reply is not None else
                                           f"no answer within {self.transition_timeout:g} s")
                    why = why.removeprefix(f"{label} failed: ")
                    return f"{name}: {label} failed: {why}"
                self.get_logger().info(f"{name}: {label}d")
        self.get_logger().info(f"active: {', '.join(self.node_names)} ({time.monotonic() - t0:.1f} s)")
        return ""


def _run(node: LifecycleManager, executor) -> int:
    executor.add_node(node)
    if node.autostart:
        why = node.bring_up(executor)
        if why:
            node.get_logger().error(why)     # on stderr and /rosout
            return 2
    executor.spin()
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    return run_node("lifecycle_manager", lambda args: LifecycleManager(args), argv, run=_run, executor="single")


if __name__ == "__main__":
    raise SystemExit(main())
