"""Test-wide settings: each pytest run gets its own ROS domain, discovery stays on loopback."""

import os
import random

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
# Separate concurrent test runs (and a stack a developer has running) from each other.
os.environ["ROS_DOMAIN_ID"] = str(random.Random(os.getpid()).randint(1, 100))
