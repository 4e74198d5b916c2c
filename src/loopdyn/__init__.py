"""loopdyn: dynamics of robots with kinematic loops, on Pinocchio (Angeles, ch. 12)."""
__version__ = "0.1.0"
