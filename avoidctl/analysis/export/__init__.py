"""A frame log in another format (``avoidctl export``): ``frames`` reads it with its run's
clock, ``writers`` writes MCAP (the ROS 2 topics of ``records.ros2_topics``) or CSV. Uses
records only."""
