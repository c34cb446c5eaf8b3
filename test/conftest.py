"""Test session set-up: DDS on loopback in a domain of our own; shared references live in references.py."""

from __future__ import annotations

import os
import random

# Keep DDS traffic on this machine's loopback and away from other ROS users of the
# machine (another test run, a developer's node): a domain of our own per run.
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("ROS_DOMAIN_ID", str(random.SystemRandom().randint(1, 100)))
