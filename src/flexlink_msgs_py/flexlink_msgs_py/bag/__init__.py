"""rosbag2 files: the recorder node, reading a bag into arrays, who sent what, recovering a
killed recorder's bag."""
