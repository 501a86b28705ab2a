"""CLI commands (being built; see the issue tracker)."""
