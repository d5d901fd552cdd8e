"""The co-simulation master, split as libcosim splits it: connections, system structure, algorithm,
observer, the native stepping kernel's binding, isolation, the master and its results. No SRM names."""
