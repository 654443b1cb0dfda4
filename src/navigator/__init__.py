"""navigator: reactive VFH navigation after the Virginia Tech Navigator (IGVC 2000)."""

__version__ = "0.1.0"
