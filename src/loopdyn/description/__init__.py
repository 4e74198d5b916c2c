"""Robot descriptions: files -> validated plain dataclasses (no Pinocchio here)."""
