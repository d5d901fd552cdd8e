"""Figures and reports: the only subpackage that imports matplotlib."""
