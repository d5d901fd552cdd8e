"""The cost benchmarks of `make bench` (not shipped in the wheel)."""
