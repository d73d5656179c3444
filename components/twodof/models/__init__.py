"""Pure-numpy plant and controller models embedded in the FMUs."""
