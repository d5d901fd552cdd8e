"""The FMI layer: the only code that holds FMU instances and ctypes (fmpy underneath), and FMI units."""
