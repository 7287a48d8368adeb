"""Node plumbing shared by the suite's rclpy nodes: parameter binding with descriptors, QoS
profiles and wire subscriptions, the controller node base class (watchdog, time base, ~/state),
process start and exit.
"""
