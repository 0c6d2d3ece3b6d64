"""Feedback linearization (Theorem 1 and its multi-input form): Lie brackets, distributions, the linearizing output, coordinates and feedback, and the Lyapunov function of the linearized loop."""
