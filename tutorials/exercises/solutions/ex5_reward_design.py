"""Exercise 5 — solution: minimise L, i.e. maximise -L^2."""

UNITS = ["L", "1/L"]
CHOICE = (1, 0)
