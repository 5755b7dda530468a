"""Shell scripts of the Raptor graphs, MCAP recorder and replay, scenario runner, reports."""
