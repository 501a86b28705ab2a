"""Figures. Every plot function takes an optional ``ax``, returns the Axes and never shows."""
