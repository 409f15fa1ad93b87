"""Scenario texts shared by the tests (importable as ``scenarios``, see conftest.py)."""

#: 4 grains of 13 elements (R/r = 3) with weak bonds (tension strain 0.5 % at failure) in ordered
#: layers in a 14 mm cylinder; a test adds its own title (first), [piston], [run] and [output].
TINY_BED = """
[material]
young_modulus = 1e9
poisson_ratio = 0.2
density = 2500
[bond]
stiffness = "elastic"
tensile_strength = 12.0
compressive_strength = 36.0
cohesion = 18.0
[grains]
count = 4
radius = 3e-3
element_radius = 1e-3
[packing]
kind = "lattice"
[container]
diameter = 14e-3
[bed]
prepare = false    # the clusters as packed: these tests are about outputs, not beds
"""
