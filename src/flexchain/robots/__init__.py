"""flexchain.robots."""
