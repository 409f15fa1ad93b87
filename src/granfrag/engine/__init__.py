"""The DEM engine: state arrays, neighbour search, force kernels, integrator and the Simulation loop."""
