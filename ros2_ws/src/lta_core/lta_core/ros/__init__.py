"""The ROS edge every LTA node shares: message conversions, the node runtime and QoS, the tick
node and test helpers. The only part of lta_core that imports rclpy and the message packages."""
