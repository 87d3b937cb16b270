"""Python entry points (filled in below)."""
