"""Figures of dockfit (matplotlib is imported only inside the plotting functions)."""
