"""Seeing a run: figures (PNG, headless), the meshcat scene, its offline page and video."""
