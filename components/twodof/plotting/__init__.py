"""Plotting: the figures of a run, a sweep and a design, in one style."""
