"""``python -m loopdyn`` runs the command line."""

from ._entry import entry_point

entry_point()
