"""Recording of EH runs to rosbag2 MCAP bags, and offline analysis, recovery and replay (eh-bag)."""
