"""flexchain.model."""
