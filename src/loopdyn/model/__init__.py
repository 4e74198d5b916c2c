"""Pinocchio models of the legs and the assembled parallel robot."""
