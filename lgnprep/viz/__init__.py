"""Pictures of results (PNG), drawn with matplotlib's Agg backend (no screen needed)."""
