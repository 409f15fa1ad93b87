"""Measures read off a simulation: energies, fragments, breakage."""
