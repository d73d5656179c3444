"""The scenario model: the file, its keys, loading, resolving and running it."""
