"""snap-behav: compare human wayfinding with the SNAP agent."""

__version__ = "0.1.0"
