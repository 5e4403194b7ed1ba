"""A client shaped like Nav2's ``nav2_simple_commander`` BasicNavigator (Jazzy), for the tests that drive
the stack as a Nav2 script would: wait for each node's ``get_state`` to say active, then ``goToPose``
/ ``followPath``, poll ``isTaskComplete`` and ``getFeedback``, ``cancelTask``, ``getResult``.

Written from BasicNavigator's documented behaviour (its method names and TaskResult values), not
copied: the planner's actions are served where Nav2's controller_server / bt_navigator would serve
them, ``navigate_to_pose`` and ``follow_path`` in the stack's namespace.
"""

from __future__ import annotations

import enum
import time

import rclpy
from action_msgs.msg import GoalStatus
from lifecycle_msgs.srv import GetState
from nav2_msgs.action import FollowPath, NavigateToPose
from rclpy.action import ActionClient
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor


class TaskResult(enum.IntEnum):
    """BasicNavigator's TaskResult."""
    UNKNOWN = 0
    SUCCEEDED = 1
    CANCELED = 2
    FAILED = 3


class Navigator:
    def __init__(self, domain: int, namespace: str = ""):
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.node = rclpy.create_node("basic_navigator", namespace=namespace, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.navigate = ActionClient(self.node, NavigateToPose, "navigate_to_pose")
        self.follow = ActionClient(self.node, FollowPath, "follow_path")
        self._handle = None
        self._result_future = None
        self._feedback = None
        self.status: int | None = None
        self.result = None

    def _spin_until(self, done, timeout: float) -> bool:
        end = time.monotonic() + timeout
        while not done() and time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.05)
        return done()

    def waitUntilNav2Active(self, nodes: tuple[str, ...], timeout: float = 300.0) -> None:  # noqa: N802
        """As BasicNavigator: ask each node's ``<node>/get_state`` until it reports active."""
        end = time.monotonic() + timeout
        for name in nodes:
            client = self.node.create_client(GetState, f"{name}/get_state")
            while True:
                if time.monotonic() > end:
                    raise TimeoutError(f"{name} not active within {timeout} s")
                if client.wait_for_service(timeout_sec=1.0):
                    future = client.call_async(GetState.Request())
                    self._spin_until(future.done, 5.0)
                    if future.done() and future.result().current_state.label == "active":
                        break
                time.sleep(0.5)
            self.node.destroy_client(client)

    def _send(self, client, goal) -> bool:
        if not client.wait_for_server(timeout_sec=30.0):
            return False
        future = client.send_goal_async(goal, feedback_callback=lambda m: setattr(self, "_feedback", m.feedback))
        if not self._spin_until(future.done, 30.0):
            return False
        self._handle = future.result()
        if not self._handle.accepted:
            self._handle = None
            return False
        self._feedback = self.status = self.result = None
        self._result_future = self._handle.get_result_async()
        return True

    def goToPose(self, pose) -> bool:  # noqa: N802
        """A NavigateToPose goal; False when it was rejected."""
        return self._send(self.navigate, NavigateToPose.Goal(pose=pose))

    def followPath(self, path, controller_id: str = "", goal_checker_id: str = "") -> bool:  # noqa: N802
        return self._send(self.follow, FollowPath.Goal(path=path, controller_id=controller_id,
                                                       goal_checker_id=goal_checker_id))

    def isTaskComplete(self) -> bool:  # noqa: N802
        if self._result_future is None:
            return True
        self.executor.spin_once(timeout_sec=0.1)
        if not self._result_future.done():
            return False
        wrapped = self._result_future.result()
        self.status, self.result = wrapped.status, wrapped.result
        return True

    def getFeedback(self):  # noqa: N802
        return self._feedback

    def cancelTask(self) -> None:  # noqa: N802
        if self._handle is not None and not (self._result_future and self._result_future.done()):
            future = self._handle.cancel_goal_async()
            self._spin_until(future.done, 10.0)

    def getResult(self) -> TaskResult:  # noqa: N802
        return {GoalStatus.STATUS_SUCCEEDED: TaskResult.SUCCEEDED, GoalStatus.STATUS_CANCELED: TaskResult.CANCELED,
                GoalStatus.STATUS_ABORTED: TaskResult.FAILED}.get(self.status, TaskResult.UNKNOWN)

    def close(self) -> None:
        self.navigate.destroy()
        self.follow.destroy()
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)
