"""Co-simulation master: stepping FMUs on integer ticks and feeding their inputs."""
