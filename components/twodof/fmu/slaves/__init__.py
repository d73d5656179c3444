"""One thin slave script per FMU; each module name is unique across all twodof FMUs."""
