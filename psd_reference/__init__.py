"""Linear(ised) 6-DOF aircraft and the pseudo-excitation method (numpy/scipy only)."""
