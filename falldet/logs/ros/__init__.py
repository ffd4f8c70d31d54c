"""ROS 2 bags in and out: the topic map, finding bags, message decoding, frames, reading and writing."""
