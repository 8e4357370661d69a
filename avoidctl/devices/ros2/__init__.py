"""ROS 2 over DDS without a ROS install: a Range topic as the distance source, and each
frame published on ROS 2 topics. The DDS parts (``cyclonedds``, the ``ros2`` extra) are
imported only when a run asks for ROS 2, so the rest of avoidctl never needs them."""
