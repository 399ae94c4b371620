"""Headless work: solve planning, offscreen clips, progress, the comparison report."""
