"""Results and units: the run's result, its files, metrics, quantities and ranges."""
