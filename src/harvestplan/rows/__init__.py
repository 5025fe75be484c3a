"""Along the orchard row: stop-and-go and continuous platform motion, planned by any planner (issue 16)."""
