"""The application layer: the command line, the Python API, the report, sweeps and design."""
