"""Reduced dynamics of parallel robots (Eqs. 12.26-12.31)."""
