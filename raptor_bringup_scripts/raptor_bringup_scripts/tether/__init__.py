"""The graph split over a tether: the relay (delay, jitter, loss), network namespaces, the probe node."""
