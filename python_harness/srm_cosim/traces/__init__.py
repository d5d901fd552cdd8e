"""Reference traces: comparison, its report, the reference cases and their store, verify."""
