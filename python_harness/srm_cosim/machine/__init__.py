"""The machine: machine-data tables, the geometry read from an FMU, the machine catalogue, speed units."""
