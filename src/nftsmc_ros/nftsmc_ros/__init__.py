"""ROS 2 glue shared by the plant, observer and controller nodes.

Everything that crosses a topic or a parameter service is defined here once:
topic names and message field mapping (:mod:`.interface`), parameters built
from the core schema (:mod:`.parameters`), and the common ``main``
(:mod:`.node_main`).  No mathematics lives here.
"""
