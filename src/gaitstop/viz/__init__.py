"""Figures of a recovery (PNG files; headless)."""
