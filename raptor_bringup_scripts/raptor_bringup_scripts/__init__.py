"""Shell scripts that start the Raptor graphs, MCAP recorder and replay, scenario runner and reports."""
