"""VMP Studio: the product around the engine (command line, benchmarks; studio to come)."""
