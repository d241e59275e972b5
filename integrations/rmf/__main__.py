"""``python -m integrations.rmf -c fleet.yaml -n nav_graph.yaml``: run the fleet adapter (needs ROS 2 and Open-RMF)."""

import sys

from .ros import main

main(sys.argv)
