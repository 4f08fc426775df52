"""``furuta check``: versions of the stack, and one message across a real Fast DDS graph."""
from __future__ import annotations

import os
import time
from importlib import metadata


def _version(dist: str) -> str:
    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return "not installed"


CHECK_TIMEOUT_S = 10.0


def run_check(timeout_s: float = CHECK_TIMEOUT_S) -> int:
    """Print versions; publish and receive one message on a private domain. 0 when it works."""
    from control_nodes.interrupt import interrupt_at_safe_points
    from interfaces.ros_env import private_domain_id

    if not os.environ.get("ROS_DOMAIN_ID", "").strip():     # unset or empty: a private one
        os.environ["ROS_DOMAIN_ID"] = str(private_domain_id())
    try:
        import casadi
        import rclpy
        from rclpy.node import Node
        from std_msgs.msg import String
    except Exception as exc:  # a broken install: say what failed
        print(f"check: cannot import the ROS 2 / CasADi stack: {exc}")
        return 1
    print(f"rclpy        {_version('ros-rclpy')} (ros-jazzy-rclpy {_version('ros-jazzy-rclpy')})")
    print(f"pybullet     {_version('pybullet')}")
    print(f"casadi       {casadi.__version__}")
    print(f"numpy        {_version('numpy')}")
    print(f"discovery    ROS_AUTOMATIC_DISCOVERY_RANGE="
          f"{os.environ.get('ROS_AUTOMATIC_DISCOVERY_RANGE')}"
          f" ROS_DOMAIN_ID={os.environ.get('ROS_DOMAIN_ID')}")
    context = rclpy.Context()
    try:
        rclpy.init(context=context)
        print(f"rmw          {rclpy.get_rmw_implementation_identifier()}")
        received: list[str] = []
        talker = Node("furuta_check_talker", context=context)
        listener = Node("furuta_check_listener", context=context)
        pub = talker.create_publisher(String, "furuta_check", 10)
        listener.create_subscription(String, "furuta_check", lambda m: received.append(m.data), 10)
        executor = rclpy.executors.SingleThreadedExecutor(context=context)
        executor.add_node(talker)
        executor.add_node(listener)
        deadline = time.monotonic() + timeout_s
        with interrupt_at_safe_points() as check:      # a Ctrl-C acts between spins
            while not received and time.monotonic() < deadline:
                check()
                pub.publish(String(data="hello"))
                executor.spin_once(timeout_sec=0.05)
        ok = bool(received)
        print(f"graph        {'a message crossed Fast DDS' if ok else 'NO message within timeout'}")
        executor.shutdown()
        talker.destroy_node()
        listener.destroy_node()
        return 0 if ok else 1
    except Exception as exc:
        print(f"check: the graph cannot start: {exc}")
        return 1
    finally:
        if context.ok():
            rclpy.shutdown(context=context)
