"""srm-cosim: FMI 2.0 co-simulation of a switched reluctance motor drive (FMUs + Python harness)."""

__version__ = "0.1.0"
