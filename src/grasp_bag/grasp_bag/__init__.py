"""MCAP bag tools of the grasping graph: record, play, info, plot and recover (``grasp_bag``).

Bags are ordinary rosbag2 bags (format version 9, storage ``mcap``, CDR messages with
``ros2msg`` schemas), so ``ros2 bag`` on a full ROS install and Foxglove open them.
"""
