"""cosim: gear-shaft-journal-bearing dynamics as FMI 2.0 co-simulation FMUs.

Layout:
    cosim.physics   pure numpy/scipy physics (bearing, shaft, gear, structure, newmark)
    cosim.monolithic  the one-process reference solver
    cosim.analysis  post-processing and plots
    cosim.cli       the ``cosim`` command line (a thin layer over the Python API)
"""

__version__ = "0.1.0"
