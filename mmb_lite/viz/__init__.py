"""Figures (matplotlib, headless-safe)."""
