"""The device contract's conformance kit: ``pi2aan-device-check`` against any running driver node.

Core (no rclpy): ``conformance`` (each clause's measurement and verdict). Command: ``check_node``.
"""
