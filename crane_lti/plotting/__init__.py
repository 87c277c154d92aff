"""Plots of the crane: configurations, modes, frequency responses, simulations.

Plots compute no physics: they draw results produced by the rest of the package.
"""

__all__: list[str] = []  # the plots are imported from their modules
