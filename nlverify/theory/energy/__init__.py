"""Energy-based Lyapunov certificates of EL loops: energy shaping, Kelly's strict PID function, the
nonlinear PIDs' and Tomei's Lyapunov functions.

- ``loop``: the closed loop's matrices and the quadratic-form helpers; ``templates``: V and its
  claimed V'; ``derivative``: V' along the loop and the identity checks
- ``energy_gas``: GAS of the energy templates (PD + gravity, Prop. 4)
- ``strict_las``: LAS of Kelly's function for one ε; ``strict_search``: ε and the region (Prop. 5)
- ``global_pid``: Kelly's normalized and Arimoto's saturated PID (ε*, GAS); ``adaptive_pd``: Tomei (γ*)
- ``propagation``: Prop. 4's dissipation propagation; ``constants``: sound and optimistic constants
"""
