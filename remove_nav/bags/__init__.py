"""
Bags, run logs and reports.

Reading rosbag2 files without ROS, recording and playing them through rclpy, the data model of
a run read from a bag, and the report drawn from it.
"""
