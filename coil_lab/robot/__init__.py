"""The robot link: drive a real lidar robot car (the paper's §3.2) with any trained driver, or a virtual one.

* :mod:`~coil_lab.robot.protocol` — the RPLidar A1 serial protocol's byte layouts, and a
  resynchronising scan decoder that drops and counts corrupt packets.
* :mod:`~coil_lab.robot.lidar` — the lidar driver on pyserial's ``serial_for_url``.
* :mod:`~coil_lab.robot.cones` — a 360° scan → clusters → cone centres (circle fit with the
  known radius) → left / right.
* :mod:`~coil_lab.robot.link` — the loop: cones → the simulator's perception → driver →
  (v, ω) with the world's steering model → robot; watchdog, logging, recording and replay.
* :mod:`~coil_lab.robot.command` — the authenticated 64-byte (v, ω) frame, over UDP or serial.
* :mod:`~coil_lab.robot.config` — the sim-to-real scale, speed, cones, mount and limits.
* :mod:`~coil_lab.robot.emulator` and :mod:`~coil_lab.robot.virtual` — an RPLidar on a TCP
  socket and the pymunk world as a robot.
* :mod:`~coil_lab.robot.transfer` — the paper's Table 3 on the virtual robot.
* :mod:`~coil_lab.robot.ros2_bridge` — reference bridge to ROS 2 ``cmd_vel`` (rclpy optional).
"""
