"""sensgrip.report: checks and reports computed from the lower layers, and their rendering."""
