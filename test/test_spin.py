"""The nodes' spin loop (tt_common.ros.node.spin) against an executor that fails as rclpy's
events executor once did: a pybind11 conversion error out of spin_once."""

import pytest
import rclpy

from tt_common.ros.node import EXECUTOR_GLITCH, GLITCHES_IN_A_ROW, GuardedExecutor, LeanNode, run_node, spin


class _Executor:
    """Raises the given errors from spin_once one after another, then shuts rclpy down."""

    def __init__(self, errors):
        self.errors, self.calls = list(errors), 0

    def spin_once(self, timeout_sec=None):
        self.calls += 1
        if self.errors:
            error = self.errors.pop(0)
            if error is not None:
                raise error
            return
        rclpy.shutdown()


GLITCH = RuntimeError(EXECUTOR_GLITCH + " '0' to Python object (#define PYBIND11_DETAILED_ERROR_MESSAGES ...)")


@pytest.fixture
def rclpy_context():
    rclpy.init()
    yield
    if rclpy.ok():
        rclpy.shutdown()


def test_spin_logs_the_executor_s_conversion_glitch_and_goes_on(rclpy_context):
    logged = []
    executor = _Executor([GLITCH, None] + [GLITCH] * GLITCHES_IN_A_ROW + [None])
    spin(executor, logged.append)
    assert executor.calls == 2 + GLITCHES_IN_A_ROW + 2          # on to the shutdown
    assert len(logged) == 1 + GLITCHES_IN_A_ROW and all("a callback was lost" in m for m in logged)


def test_spin_stops_on_a_glitch_that_keeps_coming_and_on_any_other_error(rclpy_context):
    with pytest.raises(RuntimeError, match=EXECUTOR_GLITCH):
        spin(_Executor([GLITCH] * (GLITCHES_IN_A_ROW + 1)), lambda m: None)
    with pytest.raises(RuntimeError, match="a callback's own error"):
        spin(_Executor([RuntimeError("a callback's own error")]), lambda m: None)
    with pytest.raises(ValueError):
        spin(_Executor([ValueError("bad")]), lambda m: None)


def test_a_node_s_own_loop_rides_out_the_glitch_as_spin_does():
    """run_node hands a node's own loop (the simulator's) a guarded executor: the glitch that ended
    sim_bridge under launch in a CI run is logged and the loop goes on; another error still ends it."""
    seen = {}

    def run(node, executor):
        inner = _Executor([GLITCH, None, GLITCH])
        guarded = GuardedExecutor(inner, seen.setdefault("log", []).append)
        for _ in range(3):
            guarded.spin_once(timeout_sec=0.0)
        seen["calls"] = inner.calls
        seen["kind"] = type(executor)
        with pytest.raises(RuntimeError, match="other"):
            GuardedExecutor(_Executor([RuntimeError("other")])).spin_once(timeout_sec=0.0)
        return 3

    assert run_node("probe", lambda args: LeanNode("probe"), ["probe"], run=run) == 3
    assert seen["kind"] is GuardedExecutor
    assert seen["calls"] == 3 and len(seen["log"]) == 2
