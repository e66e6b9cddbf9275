"""Via-points Movement Primitives (VMP): the engine."""
