"""The planner's Nav2 action interface: ``navigate_to_pose`` (nav2_msgs/action/NavigateToPose) and
``follow_path`` (nav2_msgs/action/FollowPath), served beside its topics.

The servers live on a node of their own (``<planner>_actions``) spun by a single-threaded executor on
a thread of its own: rclpy's events executor, which spins the planner, does not serve actions, and a
goal must be acknowledged at once whatever the control thread is solving. A goal becomes the
planner's mission through :meth:`NmpcPlannerNode.request_goal` / ``request_path`` (as a goal_pose or
a global_path would); the control thread tells how it ended (the ``nmpc/mission`` text), and a timer
here turns that into the action's result and publishes feedback meanwhile; a cancel is passed on
at once.

One goal runs at a time across both actions: a new one (or a goal_pose / global_path on the topics)
replaces it, and the replaced one is aborted, as Nav2's controller_server does. Results carry the
FollowPath error codes of Jazzy (NavigateToPose defines none but NONE).
"""

from __future__ import annotations

import threading

from builtin_interfaces.msg import Duration
from nav2_msgs.action import FollowPath, NavigateToPose
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.task import Future

from tt_common.ros.conversions import pose_stamped

INACTIVE = "the planner is not active (lifecycle state)"
FEEDBACK_PERIOD = 0.2
"""Feedback and result checks [wall s]."""
CODES = FollowPath.Result
ERROR_CODES = (
    ("rejected", CODES.INVALID_PATH),
    ("failed: no_route", CODES.INVALID_PATH),
    ("failed: stalled", CODES.FAILED_TO_MAKE_PROGRESS),
    ("failed: solver", CODES.NO_VALID_CONTROL),
    ("preempted", CODES.UNKNOWN),
)
"""The error code of a mission's end text (by its start); any other failure is UNKNOWN."""


def error_code(text: str) -> int:
    """The FollowPath error code of a mission that ended with ``text`` (not goal_reached / canceled)."""
    return next((code for prefix, code in ERROR_CODES if text.startswith(prefix)), CODES.UNKNOWN)


def _duration(seconds: float) -> Duration:
    seconds = max(0.0, float(seconds))
    return Duration(sec=int(seconds), nanosec=int((seconds % 1.0) * 1e9))


class _Run:
    """One accepted goal: its handle and how its mission ended (set by the control thread)."""

    def __init__(self, handle, kind: str):
        self.handle, self.kind = handle, kind
        self.ended: str | None = None
        self.done = Future()

    def end(self, text: str) -> None:
        if self.ended is None:
            self.ended = text


class Nav2Actions:
    """The two action servers of ``planner`` (an :class:`NmpcPlannerNode`)."""

    def __init__(self, planner):
        self.planner = planner
        self.node = Node(f"{planner.get_name()}_actions", namespace=planner.get_namespace(),
                         context=planner.context)
        self._lock = threading.Lock()
        self._runs: list[_Run] = []
        """The goals accepted and not finished, the newest last (the others were replaced)."""
        self.accepted = 0
        self.servers = [
            ActionServer(self.node, NavigateToPose, "navigate_to_pose", self._execute,
                         goal_callback=self._check_pose, handle_accepted_callback=self._accepted("pose"),
                         cancel_callback=self._cancel),
            ActionServer(self.node, FollowPath, "follow_path", self._execute,
                         goal_callback=self._check_path, handle_accepted_callback=self._accepted("path"),
                         cancel_callback=self._cancel),
        ]
        self.node.create_timer(FEEDBACK_PERIOD, self._update)
        self.executor = SingleThreadedExecutor(context=planner.context)
        self.executor.add_node(self.node)
        self._thread = threading.Thread(target=self._spin, name="nav2_actions", daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        try:
            self.executor.spin()
        except Exception:   # noqa: BLE001  the context shut down under the spin at exit
            pass

    def shutdown(self) -> None:
        """Stop the spin and wait for it before the servers go (destroying them under a running wait
        crashes the process)."""
        try:
            self.executor.shutdown(timeout_sec=2.0)
        except Exception:   # noqa: BLE001  the context is already gone (Ctrl-C)
            pass
        self._thread.join(timeout=2.0)
        if self._thread.is_alive():
            return          # still inside rcl: the process exit takes it down
        for server in self.servers:
            server.destroy()
        self.node.destroy_node()

    # -- goals ----------------------------------------------------------------------------------
    def _check_pose(self, goal) -> GoalResponse:
        why = self.planner.goal_problem(goal.pose) if self.planner.active else INACTIVE
        if why:
            self.node.get_logger().warn(f"navigate_to_pose rejected: {why}")
            return GoalResponse.REJECT
        return GoalResponse.ACCEPT

    def _check_path(self, goal) -> GoalResponse:
        for name in ("controller_id", "goal_checker_id", "progress_checker_id"):
            value = getattr(goal, name)
            if value not in ("", "FollowPath", "nmpc"):
                self.node.get_logger().warn(f"follow_path rejected: {name} {value!r} (this server has "
                                            "one controller: '' or 'FollowPath')")
                return GoalResponse.REJECT
        why = self.planner.path_problem(goal.path) if self.planner.active else INACTIVE
        if why:
            self.node.get_logger().warn(f"follow_path rejected: {why}")
            return GoalResponse.REJECT
        return GoalResponse.ACCEPT

    def _accepted(self, kind: str):
        def start(handle) -> None:
            run = _Run(handle, kind)
            with self._lock:
                self._runs.append(run)
                self.accepted += 1
            goal = handle.request
            why = (self.planner.request_goal(goal.pose, run.end) if kind == "pose"
                   else self.planner.request_path(goal.path, run.end))
            if why:
                run.end(why)
            handle.execute()
        return start

    def _cancel(self, handle) -> CancelResponse:
        with self._lock:
            run = next((r for r in self._runs if r.handle is handle), None)
        if run is None or run.ended is not None:
            return CancelResponse.REJECT
        self.planner.cancel_mission()        # the vehicle is told to stop on the next tick
        return CancelResponse.ACCEPT

    async def _execute(self, handle):
        with self._lock:
            run = next(r for r in self._runs if r.handle is handle)
        action = NavigateToPose if run.kind == "pose" else FollowPath
        text = await run.done
        with self._lock:
            self._runs.remove(run)
        if text == "goal_reached":
            handle.succeed()
            return action.Result(error_code=CODES.NONE)
        if text == "canceled" and handle.is_cancel_requested:
            handle.canceled()
            return action.Result(error_code=CODES.NONE, error_msg="canceled")
        handle.abort()
        return action.Result(error_code=error_code(text), error_msg=text)

    # -- on the timer -----------------------------------------------------------------------------
    def _update(self) -> None:
        """Finish an ended goal, else publish its feedback."""
        with self._lock:
            runs = list(self._runs)
        for run in runs:
            if run.ended is not None:
                if not run.done.done():
                    run.done.set_result(run.ended)
                continue
            progress = self.planner.progress() if run is runs[-1] else None
            if progress is None:
                continue
            if run.kind == "pose":
                x, y, yaw = (float(v) for v in progress["state"][:3])
                fb = NavigateToPose.Feedback(
                    current_pose=pose_stamped(self.planner.map_frame, self.planner.last_t, x, y, yaw),
                    navigation_time=_duration(progress["elapsed"]),
                    estimated_time_remaining=_duration(progress["eta_s"]),
                    number_of_recoveries=int(min(progress["recoveries"], 32767)),
                    distance_remaining=float(progress["remaining"]))
            else:
                fb = FollowPath.Feedback(distance_to_goal=float(progress["remaining"]),
                                         speed=float(progress["speed"]))
            run.handle.publish_feedback(fb)
