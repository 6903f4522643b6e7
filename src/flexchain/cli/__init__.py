"""flexchain.cli."""
