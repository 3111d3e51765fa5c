"""Figures (PNG) and Markdown reports of runs and comparisons."""
