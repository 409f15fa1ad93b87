"""The physical laws of granfrag, each a parameter record and a compiled scalar kernel.

Modules:
    materials    elastic constants and the effective (pair) moduli of Hertz theory
    restitution  the damping coefficient that gives a target coefficient of restitution
    contact      Hertz-Mindlin contact with Coulomb friction (docs/physics.md section 4)
"""
