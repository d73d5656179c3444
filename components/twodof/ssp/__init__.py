"""SSP 1.0: a scenario case exported as an SSP archive, and SSP archives imported."""
