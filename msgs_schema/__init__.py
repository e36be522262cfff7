"""The wire contract of the tilt-rotor graph: topics, types, QoS, frames, units, field meaning.

Imported by every node, the recorder, the in-process bag writer and the bag reader. ROS-free:
``contract`` names things; ``definitions`` holds the vendored ``.msg`` texts and type hashes of
the standard types used; ``cdr`` serializes them without ROS; ``messages`` maps core values to
and from message fields.
"""
