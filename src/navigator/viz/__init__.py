"""Figures and live views: the only modules that import matplotlib or rerun."""
