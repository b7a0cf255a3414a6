"""Benchmarks behind `palmpick bench KIND`: measured side by side with the peers a user would pick."""
