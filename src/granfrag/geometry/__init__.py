"""Geometry of grains: lattices of elements filling a sphere, and bonded grains added to a builder."""
from .grains import GrainSet, add_grains
from .lattice import LATTICES, random_rotation, random_rotations, sphere_lattice, touching_pairs

__all__ = ["GrainSet", "add_grains", "LATTICES", "random_rotation", "random_rotations",
           "sphere_lattice", "touching_pairs"]
