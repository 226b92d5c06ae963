"""The emulated person follows /session/plan (optional rclpy side of the board emulator).

A real board knows nothing of the session; the person wearing the orthosis does: they walk in
the walking bouts and stand in the breaks. With ``follow_plan: true`` the emulator subscribes
`/session/plan` and its plant walks when the bout holding the current wall-clock time (ROS time
in a real-time session) says so, as orthosis_sim_node does in real-time mode.
"""

from __future__ import annotations

import threading

from gait_common.contract import PLAN_TOPIC

__all__ = ["PlanFollower"]


class PlanFollower:
    """rclpy node "board_emulator" in a background thread; ``walking_at`` is the emulator's hook."""

    def __init__(self, args: list[str]) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.signals import SignalHandlerOptions
        from std_msgs.msg import String

        from gait_common.messages import node_topic, topic_qos
        from gait_common.node_runtime import SHUTDOWN_ERRORS

        self._rclpy = rclpy
        self._shutdown_errors = SHUTDOWN_ERRORS
        self.context = rclpy.Context()
        rclpy.init(args=args, context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node("board_emulator", context=self.context)
        self.plan = None
        self.bad_plans = 0
        self.node.create_subscription(String, node_topic(PLAN_TOPIC), self._on_plan, topic_qos(PLAN_TOPIC))
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self._spin, name="board_emulator-plan", daemon=True)
        self.thread.start()

    def _spin(self) -> None:
        try:
            while self.context.ok():
                self.executor.spin_once(timeout_sec=0.1)
        except self._shutdown_errors:  # context shut down under us
            pass

    def _on_plan(self, msg) -> None:
        from gait_common.plan import Plan

        try:
            self.plan = Plan.from_json(msg.data)
            self.node.get_logger().info(
                f"following /session/plan: {len(self.plan.bouts)} bouts, profile {self.plan.profile}"
            )
        except ValueError as exc:
            self.bad_plans += 1
            self.node.get_logger().warning(str(exc))

    def walking_at(self, t_s: float) -> bool | None:
        """Walking per the bout holding t_s; standing outside the plan; None before any plan."""
        plan = self.plan
        if plan is None:
            return None
        bout = plan.bout_at(t_s)
        return bout is not None and bout.walking

    def close(self) -> None:
        try:
            self._rclpy.try_shutdown(context=self.context)
        except self._shutdown_errors:  # shut down already
            pass
        self.thread.join(timeout=2.0)
