"""The hand, its fingertips and the grasp controller on ROS 2 topics, without a ROS install.

Optional extra ``ros2`` (Eclipse Cyclone DDS's Python binding): ROS 2's topic and type
names and CDR encoding spoken directly on DDS.
"""
