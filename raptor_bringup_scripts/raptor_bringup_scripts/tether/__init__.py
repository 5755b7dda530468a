"""The graph split over a tether.

The relay (delay, jitter, loss), network namespaces, the probe node.
"""
