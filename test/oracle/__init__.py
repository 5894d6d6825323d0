"""Reference oracles: the package's former Python marches, which the compiled march must match."""
