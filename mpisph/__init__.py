"""mpisph: MPI-distributed weakly compressible SPH for free-surface flow in long river channels."""
__version__ = "0.1.0"
