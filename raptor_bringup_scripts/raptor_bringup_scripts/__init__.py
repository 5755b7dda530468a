"""Shell scripts that start the Raptor graphs, MCAP recorder and replay, scenario runner, reports."""
