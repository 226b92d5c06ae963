"""ROS 2 driver for an ankle orthosis built on opensourceleg's actuator API, with the SAFE driver's safety
rules; a simulated actuator and load cell over orthosis_sim as its stand-in.

Cores (no rclpy): ``config``, ``osl_core`` (the actuator loop under safe_orthosis_driver's
SafetySupervisor), ``sim_device`` (opensourceleg ActuatorBase/LoadcellBase over orthosis_sim).
Node: ``osl_node`` (``osl_driver``).
"""
