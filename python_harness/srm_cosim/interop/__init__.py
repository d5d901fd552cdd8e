"""Exchange with other tools: SSP 1.0 archives and the drive as one FMU."""
