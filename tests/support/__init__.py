"""Helpers shared by the suites (a real `vmp-studio serve` process)."""
