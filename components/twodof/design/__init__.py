"""Controller synthesis from the papers' specifications (python-control, scipy)."""
