"""Reference bridge: authenticated (v, ω) UDP frames → ROS 2 ``cmd_vel`` (``geometry_msgs/Twist``).

Run it on the robot's computer (``python main.py robot-bridge --topic cmd_vel``):
each accepted frame is published as ``linear.x = v``, ``angular.z = ω``;
forged, unsigned, replayed or out-of-limit frames are refused (counted, never
published); with no accepted frame for ``timeout_s`` (0.5 s, as the virtual
robot) it publishes a zero Twist every 0.1 s until frames resume; an ESTOP
frame (``robot-estop``) latches zero until the bridge restarts; a flood of
refused frames publishes zero at once (:attr:`CommandReceiver.flooded`). ``rclpy`` is imported only when
the bridge runs, so nothing else needs ROS 2; without it the bridge says so
in one line.
"""

from __future__ import annotations

import time

from coil_lab.robot.command import DEFAULT_ROBOT_TIMEOUT_S, CommandReceiver


class BridgeError(RuntimeError):
    pass


def make_ros_publisher(topic: str, node_name: str = "coil_lab_bridge"):
    """(publish(v, omega), shutdown()) backed by rclpy; raises :class:`BridgeError` without ROS 2."""
    try:
        import rclpy  # noqa: PLC0415 - optional: may be missing
        from geometry_msgs.msg import Twist  # noqa: PLC0415 - optional: may be missing
    except ImportError:
        raise BridgeError("ROS 2 (rclpy, geometry_msgs) is not importable here: source your ROS 2 setup "
                          "(e.g. /opt/ros/<distro>/setup.bash) before running the bridge") from None
    rclpy.init()
    node = rclpy.create_node(node_name)
    pub = node.create_publisher(Twist, topic, 10)

    def publish(v: float, omega: float) -> None:
        msg = Twist()
        msg.linear.x = float(v)
        msg.angular.z = float(omega)
        pub.publish(msg)

    def shutdown() -> None:
        publish(0.0, 0.0)
        node.destroy_node()
        rclpy.shutdown()

    return publish, shutdown


def run_bridge(receiver: CommandReceiver, publish, timeout_s: float = DEFAULT_ROBOT_TIMEOUT_S,
               duration: float = float("inf"),
               stop_event=None) -> dict:
    """Forward accepted commands to ``publish(v, omega)``; publish zero when they stop coming."""
    start = time.monotonic()
    last_ok = -float("inf")
    last_zero = -float("inf")
    published = zeros = 0
    while time.monotonic() - start < duration and not (stop_event is not None and stop_event.is_set()):
        cmd = receiver.poll()
        now = time.monotonic()
        if receiver.flooded:  # a flood of refused frames: stand still now, not at the timeout
            if now - last_zero >= 0.1 or (cmd is not None and not cmd.stop):
                publish(0.0, 0.0)
                zeros += 1
                last_zero = now
            if cmd is not None:
                last_ok = now
        elif cmd is not None:
            last_ok = now
            if cmd.stop or receiver.estopped:
                publish(0.0, 0.0)
                zeros += 1
            else:
                publish(cmd.v, cmd.omega)
                published += 1
        elif now - last_ok > timeout_s and now - last_zero >= 0.1:
            publish(0.0, 0.0)
            zeros += 1
            last_zero = now
        time.sleep(0.002)
    publish(0.0, 0.0)
    return {"published": published, "zeros": zeros, "accepted": receiver.verifier.accepted,
            "refused": dict(receiver.verifier.refused), "estopped": receiver.estopped, "floods": receiver.floods}
