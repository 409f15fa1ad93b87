"""Scenario texts shared by the tests (importable as ``scenarios``, see conftest.py)."""

#: The tests' material: E = 1 GPa, nu = 0.2, 2,500 kg/m^3.
MATERIAL = """[material]
young_modulus = 1e9
poisson_ratio = 0.2
density = 2500
"""
#: Elastic bonds that break easily (2, 6 and 3 N): MATERIAL's, as a [bond] table a test may extend.
WEAK_BONDS = """[bond]
stiffness = "elastic"
tensile_strength = 2.0
compressive_strength = 6.0
cohesion = 3.0
"""



def lattice_grains(count: int, radius: str, element_radius: str, diameter: str) -> str:
    """[grains], [packing] and [container]: ``count`` grains of ``radius`` [m] filled with
    elements of ``element_radius`` [m], in ordered layers in a cylinder of ``diameter`` [m]."""
    return f"""[grains]
count = {count}
radius = {radius}
element_radius = {element_radius}
[packing]
kind = "lattice"
[container]
diameter = {diameter}
"""


def lattice_of_fine_grains(count: int) -> str:
    """:func:`lattice_grains` of 57 elements (R = 2 mm, r = 0.4 mm) in a 13 mm cylinder."""
    return lattice_grains(count, "2e-3", "0.4e-3", "13e-3")


#: 4 grains of 13 elements (R/r = 3) with weak bonds (tension strain 0.5 % at failure) in ordered
#: layers in a 14 mm cylinder; a test adds its own title (first), [piston], [run] and [output].
TINY_BED = "\n" + MATERIAL + """[bond]
stiffness = "elastic"
tensile_strength = 12.0
compressive_strength = 36.0
cohesion = 18.0
""" + lattice_grains(4, "3e-3", "1e-3", "14e-3") + """[bed]
prepare = false    # the clusters as packed: these tests are about outputs, not beds
"""


def prepared_bed(count: int = 4, bed: str = "", duration: str = "1e-4", title: str | None = None,
                 packing: str = "", diameter: str = "14e-3") -> str:
    """TINY_BED with ``count`` grains, prepared as a bed (docs/physics.md section 5), with a 0.01 kg
    plate under a load rising to 50 N over 1 ms and ``duration`` [s] of run (as written in TOML).

    Friction is 0.5 between elements and with the walls: on frictionless walls a bottom layer with
    room to spread slides and spins for seconds before it jams, a slow test of nothing more.
    ``bed`` adds [bed] keys (one per line) to ``settle_speed = 5e-4``, ``packing`` [packing] keys
    to ``kind = "lattice"``; ``diameter`` is the cylinder's [m]."""
    text = (TINY_BED.replace("count = 4", f"count = {count}")
            .replace("diameter = 14e-3", f"diameter = {diameter}")
            .replace('kind = "lattice"', 'kind = "lattice"' + (f"\n{packing}" if packing else ""))
            .replace("prepare = false    # the clusters as packed: these tests are about outputs, not beds",
                     "settle_speed = 5e-4" + (f"\n{bed}" if bed else "")))
    head = f'title = "{title}"\n' if title else ""
    return head + text + f"""
[contact]
friction = 0.5
[container.bottom]
friction = 0.5
[container.cylinder]
friction = 0.5
[piston]
mass = 0.01
table = [[0.0, 0.0], [1e-3, 50.0]]
[run]
duration = {duration}
"""


def crushed_tiny_bed(speed: float = 20.0, seed: int = 5, output: str = "",
                     title: str | None = None, duration: str = "3e-4") -> str:
    """TINY_BED crushed for ``duration`` [s] (300 us; as written in TOML) by a 0.01 kg plate driven
    down at ``speed`` [m/s] (bonds break from about 150 us at 20 m/s), with ``output`` as the
    [output] table's keys (one per line)."""
    head = "" if title is None else f'title = "{title}"\n'
    return (head + TINY_BED + "[piston]\nmass = 0.01\ndrive = \"velocity\"\n"
            f"table = [[0.0, {speed!r}]]\n[run]\nduration = {duration}\nseed = {seed}\n"
            + (f"[output]\n{output}\n" if output else ""))


def breaking_bed(title: str, outputs: str = '["csv"]', damping_ratio: float = 0.0,
                 local_damping: float = 0.0, frame_interval: str | None = None) -> str:
    """8 grains of 57 elements (R/r = 5) with weak bonds in ordered layers in a 13 mm cylinder,
    unprepared, under a 0.01 kg plate whose force rises to 200 N in 0.1 ms: most bonds break within
    the 0.9 ms run.  ``outputs`` is the TOML list of output kinds, ``damping_ratio`` the bonds'
    dashpot, ``local_damping`` Cundall's, ``frame_interval`` [s] (as written in TOML) the frames'."""
    frames = f"\nframe_interval = {frame_interval}" if frame_interval else ""
    return f"""
title = "{title}"
{MATERIAL}{WEAK_BONDS}damping_ratio = {damping_ratio!r}
[contact]
restitution = 0.5
friction = 0.1
{lattice_of_fine_grains(8)}[container.bottom]
young_modulus = 200e9
[container.cylinder]
young_modulus = 200e9
friction = 0.2
[container.piston]
young_modulus = 200e9
[bed]
prepare = false    # the clusters as packed: the outputs, not the bed, are under test
[piston]
mass = 0.01
drive = "force"
table = [[0.0, 0.0], [1e-4, 200.0]]
[run]
duration = 9e-4
seed = 7
local_damping = {local_damping!r}
max_overlap = 1.0  # a bookkeeping test, not a test of contact validity
[output]
interval = 1e-5{frames}
outputs = {outputs}
"""
