"""Energy-based Lyapunov certificates of EL loops: energy shaping, Kelly's strict PID function, the nonlinear PIDs' and Tomei's Lyapunov functions."""
