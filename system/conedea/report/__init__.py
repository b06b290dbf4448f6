"""Presentation: plots, WAV audio, progress, the paper's report."""
