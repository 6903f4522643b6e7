"""flexchain.analysis."""
