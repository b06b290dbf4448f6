"""Analysis on the plant model: linear (python-control), harmonic distortion (periodic and co-simulated), the speed-accuracy table."""
