"""ROS 2 glue shared by the plant, observer and controller nodes.

What crosses a topic is defined here once: names (:mod:`.names`), QoS (:mod:`.qos`), the
messages and wire codecs (:mod:`.interface`, :mod:`.cdr`), the latched JSON documents
(:mod:`.documents`), the topic contract the docs' tables come from (:mod:`.topics`); and
what the nodes share: parameters built from the core schema (:mod:`.parameters`), the lifecycle (:mod:`.managed`), the sample clock
(:mod:`.sampling`), /diagnostics, the transport (:mod:`.discovery`) and the common
``main`` (:mod:`.node_main`).  No mathematics lives here.
"""
