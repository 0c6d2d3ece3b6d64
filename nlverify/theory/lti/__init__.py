"""Linear time-invariant systems: exact PBH and Kalman tests, separation principle (Eqs. (6)-(13))."""
