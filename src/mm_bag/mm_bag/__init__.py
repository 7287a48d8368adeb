"""Recording the suite's topics to rosbag2-compatible MCAP bags, reading them back (damaged files
included) and replaying them onto DDS.
"""
