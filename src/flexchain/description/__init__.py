"""flexchain.description."""
