"""flexchain.io."""
