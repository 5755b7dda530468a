"""Watching a running graph in Foxglove: the bridge core and the live_view node."""
